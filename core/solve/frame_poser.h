#pragma once
// The frame posing the motion export and the rig's correctives use: a skeleton pose to PanoMan's
// mesh of one identity. A small interface, so that retargeting, resampling and the glTF writer
// do not depend on how a frame is posed.

#include <Eigen/Core>
#include <memory>
#include <string>

#include "core/model/model.h"
#include "core/rig/template_rig.h"
#include "core/solve/joint_pose.h"
#include "core/solve/rig_export.h"

namespace panoman {

struct FramePoser {
  std::string name;  ///< what poses the frames, for reports
  PoseMesher mesh;   ///< #V by 3 mesh of the identity at a pose
  /// What the fold relaxation did to the last mesh (JointPoseResult::folds); null when the
  /// poser does not relax folds (skinning).
  std::shared_ptr<FoldRelaxReport> lastRelax;
  Points operator()(const SkeletonPose& pose) const { return mesh(pose); }
};

/// PanoMan's mesh of shape `alpha` at a pose, posed by joints (JointPoser, core/solve/
/// joint_pose.h, refined: theta -> beta by the robust fit to the rig-posed body, then g), placed
/// on the posed skeleton, as `options` say (their refine is ignored: always refined). Not
/// thread-safe.
///   rig  the template rig (its artist weights); `model` and `rig` must outlive the poser
FramePoser makeFramePoser(const PanoManModel& model, const Eigen::VectorXd& alpha,
                          const TemplateRig& rig, const JointPoseOptions& options = {});

/// The rig's own skinning (dual quaternions with twist distribution, core/rig/skinning.h) of
/// `rest`: a stand-in for tests of what takes a poser.
FramePoser skinningPoser(const SkinningRig& rig, const Points& rest);

}  // namespace panoman
