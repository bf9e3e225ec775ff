#pragma once
// Inverse kinematics on the model's skeleton: the first stage of fitting (paper §5.3 and
// Table 1, "IK"). From target positions of joints (through the model's joint regressor) and of
// vertices, it estimates the joint rotations theta, the root translation and the shape alpha.
//
// The skeleton's rest joints are the regressor applied to the rest shape B_S(alpha), so they
// move with alpha. A vertex target rides rigidly with the bone nearest to it on the rest shape
// (the segment from a joint to its child, or the joint itself for a leaf) — enough to orient a
// head from face points or a fingertip's last phalanx from its tip.
//
// The own solve (IkOptions::solver = Solver::Own) alternates (a) Levenberg-Marquardt on the root translation and every joint's
// rotation (increments about the posed joint, in world axes), with a weak prior pulling each
// local rotation towards the rest so joints no target reaches stay put and an under-determined
// chain (the spine between pelvis and neck) shares the bend evenly, and (b) with the rotations
// fixed, the posed targets are linear in alpha and the translation, solved in closed form with
// the prior alpha ~ N(0, I).
//
// The default, Solver::Ceres, minimises the same energy by Ceres in one problem
// over the translation, every joint's rest-relative axis-angle rotation and alpha at once:
// automatic derivatives through forward kinematics (ceres/rotation.h), alpha within
// +-kIkAlphaLimit and each joint's rotation within its limits as bounds of the parameters. It
// fits the held-out poses better at about the same time per fit (docs/measurements.md, "Ceres
// against the own solvers").
#include <Eigen/Core>
#include <vector>
#include "core/base/solver_choice.h"
#include "core/model/model.h"
#include "core/rig/skinning.h"

namespace panoman {

/// alpha stays within +-kIkAlphaLimit standard deviations (the training population spans 2.5):
/// targets no body can reach must not be met by an impossible shape.
inline constexpr double kIkAlphaLimit = 3.0;

/// The Ceres solve's default joint limit: every component of a joint's rest-relative axis-angle
/// rotation (world axes) within +-kIkJointLimit_rad. About pi: keeps the axis-angle in its
/// principal range; the sampled poses' largest single turns (knee 2.0, shoulder 1.7 rad) lie
/// inside it.
inline constexpr double kIkJointLimit_rad = 3.0;

/// One target: exactly one of joint (index into model.jointNames) or vertex is >= 0.
struct IkTarget {
  int joint = -1;
  int vertex = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m
  double weight = 1.0;
};

struct IkOptions {
  int rounds = 4;             ///< alternations of rotations and shape
  int iterations = 25;        ///< Levenberg-Marquardt steps per round
  double rotationPrior = 1e-4;  ///< weight (m^2 per rad^2) of |theta_j|^2 for every joint
  double shapePrior = 1e-4;     ///< weight (m^2) of |alpha|^2
  bool fitShape = true;         ///< false: alpha stays at the given start
  Eigen::VectorXd alpha;        ///< start (empty: zero)
  Solver solver = Solver::Ceres;  ///< one Ceres problem, or the own alternation above
  /// Ceres only (the own solver has no limits): per joint, the bound of each component of its
  /// axis-angle rotation (rad, >= 0); empty: kIkJointLimit_rad for every joint. The root's
  /// rotation (the body's orientation) is never bounded.
  std::vector<Eigen::Vector3d> jointLimits_rad;
};

struct IkResult {
  Eigen::VectorXd alpha;     ///< 10
  SkeletonPose pose;         ///< local rotations (rest-relative, world axes) and root translation
  Eigen::VectorXd theta;     ///< 3 #J axis-angle of pose.local, joint-major (the dataset's layout)
  Joints joints;             ///< the skeleton of rest shape alpha
  double rmsError_m = 0;     ///< over the targets, unweighted
  int iterations = 0;        ///< accepted LM steps over all rounds (Ceres: successful steps)
  double seconds = 0;
};

/// Throws Error when there is no target, an index is out of range or a value is not finite.
IkResult solveIk(const PanoManModel& model, const std::vector<IkTarget>& targets,
                 const IkOptions& options = {});

/// Positions of the targets' points for a result (joints posed by forward kinematics, vertices
/// carried by their bones): what solveIk fits to the targets.
Points ikPositions(const PanoManModel& model, const IkResult& result,
                   const std::vector<IkTarget>& targets);

/// Where the targets leave parts of the body unobserved: the vertices of every joint whose
/// rotation no target sees (no vertex target riding its bone or a bone below it, no joint
/// target below it; the face rig's joints aside), up to `perJoint` per joint spread by
/// farthest-point sampling on the mean shape, as vertex targets at the positions `result`
/// carries them to. With the 127 feature points these are the feet: the body joints end at the
/// ankles. IK leaves such joints at the rest rotation its prior pulls them to; the fit holds
/// the parts there weakly, where the guidance mesh would otherwise put them anywhere.
/// The joints whose rotation no target sees (no vertex target riding its bone or a bone below
/// it, no joint target below it), the face rig's joints aside, in increasing order.
std::vector<int> unobservedJoints(const PanoManModel& model, const std::vector<IkTarget>& targets);

std::vector<IkTarget> unobservedPartTargets(const PanoManModel& model, const IkResult& result,
                                            const std::vector<IkTarget>& targets, int perJoint);

}  // namespace panoman
