#include "core/solve/frame_poser.h"

#include <memory>

#include "core/solve/joint_pose.h"

namespace panoman {

FramePoser skinningPoser(const SkinningRig& rig, const Points& rest) {
  return {"skinning", [rig, rest](const SkeletonPose& pose) { return skinMesh(rig, rest, pose); },
          nullptr};
}

FramePoser makeFramePoser(const PanoManModel& model, const Eigen::VectorXd& alpha,
                          const TemplateRig& rig, const JointPoseOptions& options) {
  // One JointPoser for the whole clip: the identity's rest, rig and evaluator are kept between
  // frames. Refined posing: the rig-posed body's RL / RA fitted by beta, then g (joint_pose.h).
  auto poser = std::make_shared<JointPoser>(model, rig, alpha);
  JointPoseOptions refined = options;
  refined.refine = true;
  auto last = std::make_shared<FoldRelaxReport>();
  return {"poseFromJoints (refined)",
          [poser, refined, last](const SkeletonPose& pose) {
            JointPoseResult r = poser->pose(pose, refined);
            *last = r.folds;
            return std::move(r.V);
          },
          last};
}

}  // namespace panoman
