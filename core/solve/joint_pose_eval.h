#pragma once
// How well posing by joints (core/solve/joint_pose.h) realises the asked rotations, the joint
// posing figures of `panoman eval`: held-out body poses given as joint rotations (the pose
// sampler, core/rig/pose_sampler.h, with a seed stream of its own, toned where the skin cannot
// take them as the synthesis tones its poses, core/rig/plausible_pose.h) on identities drawn
// from the model's shape space (alpha ~ N(0, I) clamped to 2.5, as the held-out evaluation
// draws them). For each pose, the draft (theta MLP) and the refined mesh are measured against
//   joints    where the rotations put the skeleton's joints (forward kinematics): the posed
//             mesh's regressed joints, as the poser places the mesh (mean and max over joints);
//   vertices  the rig's own posed mesh (skinMesh of the identity's rest), after rigid alignment.

#include <cstdint>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "core/base/solver_choice.h"
#include "core/model/model.h"
#include "core/rig/template_rig.h"
#include "core/solve/joint_pose.h"

namespace panoman {

struct JointPosingOptions {
  bool quick = false;  ///< 3 poses on 2 identities (tests); else 40 poses on 8 identities
  std::uint64_t seed = 7;
  /// How the refined poses are made (its `refine` is not read: they are refined).
  JointPoseOptions refine;
  std::function<void(const std::string&, int, int)> progress;
};

/// Errors (mm) of one way to beta.
struct JointPosingErrors {
  double jointMeanMm = 0, jointMaxMm = 0, vertexMeanMm = 0, vertexMaxMm = 0;
  std::string jointMaxName;  ///< the joint of jointMaxMm
  double secondsPerPose = 0;
};

struct JointPosingReport {
  int poses = 0, identities = 0;
  JointPosingErrors refined;
  JointPosingErrors draft;  ///< all zero when the model has no theta MLP (hasDraft false)
  bool hasDraft = false;
  /// Regressed joints of the identity's rest mesh against the asked joints: what posing
  /// nothing would score.
  double restJointMeanMm = 0;
  /// Regressed joints of the rig's own posed mesh against the asked joints (mean, max): what
  /// the joint regressor itself allows. Bending squeezes the ring of vertices an elbow's or a
  /// knee's regressor averages, so a perfect copy of the rig's mesh scores this, not zero.
  double rigJointMeanMm = 0, rigJointMaxMm = 0;
  std::string rigJointMaxName;
  /// Mirroring (core/solve/pose_mirror.h) on the same poses. theta: the mirrored rotations
  /// posed, against the refined mesh reflected (mean, after rigid alignment); beta: the refined
  /// beta mirrored by BetaMirror, the same comparison; twice: the beta mirrored twice against
  /// the refined mesh (max vertex distance; the theta route gives the same rotations back).
  double mirrorThetaMeanMm = 0, mirrorBetaMeanMm = 0, mirrorTwiceMaxMm = 0;
  double seconds = 0;
};

/// Throws Error as JointPoser does for a model that is not on the template rig.
JointPosingReport evaluateJointPosing(const PanoManModel& model, const TemplateRig& rig,
                                      const JointPosingOptions& options = {});

/// {"joint_pose_joint_mm", "joint_pose_joint_max_mm", "joint_pose_vertex_mm",
///  "joint_pose_joint_max_name", "joint_pose_vertex_max_mm", "joint_pose_s",
///  "joint_pose_draft_joint_mm", "joint_pose_draft_joint_max_mm", "joint_pose_draft_vertex_mm",
///  "joint_pose_draft_s" (the draft's null without a theta MLP), "joint_pose_rest_joint_mm",
///  "joint_pose_rig_joint_mm", "joint_pose_rig_joint_max_mm", "joint_pose_rig_joint_max_name",
///  "joint_pose_poses", "mirror_theta_mm", "mirror_beta_mm", "mirror_twice_max_mm"}.
nlohmann::json toJson(const JointPosingReport& report);

}  // namespace panoman
