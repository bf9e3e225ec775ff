#include "core/solve/frame_poser.h"

namespace panoman {

FramePoser skinningPoser(const SkinningRig& rig, const Points& rest) {
  return {"skinning", [rig, rest](const SkeletonPose& pose) { return skinMesh(rig, rest, pose); }};
}

FramePoser makeFramePoser(const PanoManModel& model, const Eigen::VectorXd& alpha,
                          const TemplateRig& rig) {
  // Until joint posing (core/solve/joint_pose.h) is in: the rig's skinning of the identity.
  const Points rest = modelRestShape(model, alpha);
  const Points joints = model.jointRegressor * rest;
  return skinningPoser(rigForIdentity(rig, rest, joints), rest);
}

}  // namespace panoman
