#pragma once
// IK handles (issue 19, item 3): drag a hand, a foot, the head or the pelvis and the chain above
// it follows, while the rest of the body stays where it is and pinned feet stay on the ground.
//
// The unknowns are the artist's own: the angles (degrees, core/rig/joint_angles.h) of the
// handle's chain, within the joints' limits, and for the pelvis the root's translation. Each
// drag step solves
//   min  sum_goals |p_g(x) - target_g|^2 + mu |x - x0|^2,   lower <= x <= upper,
// where p_g is a goal joint's position by forward kinematics (core/rig/skinning.h posedJoints),
// the goals are the handle's joint at the dragged target and every pinned foot's ankle and toes
// at where they were, and x0 the angles before the step: the prior picks, among the many
// rotations of a redundant chain (a shoulder and an elbow for three coordinates of a wrist), the
// smallest change, so a drag moves the arm continuously from where it was. Positions are in
// millimetres, angles in degrees, so mu weighs a degree against a millimetre. The problem is
// small (at most 21 unknowns), solved by Ceres' bounded Levenberg-Marquardt with central
// numerical derivatives of the forward kinematics. A limb is not convex in its angles: from a
// straight arm, the solver can swing the shoulder the wrong way and lock the elbow at its limit.
// So a hand or a foot starts from the elbow's or knee's flexion at which the shoulder-to-wrist
// (hip-to-ankle) distance is the target's (a one-dimensional search over the hinge's range),
// which leaves the shoulder or hip only to point the limb: the two-bone IK of animation tools.
//
// The result is joint angles, as the joint sliders set them: the mesh is posed from them by the
// joint poser (core/solve/joint_pose.h), the draft while the handle moves, the refined pose once
// it is dropped. Fitting the mesh to `{"joint": ...}` targets (core/solve/fit.h) is the other
// route; handles are the interactive one.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/rig/joint_angles.h"
#include "core/rig/skinning.h"

namespace panoman {

/// One handle: the joint it holds and the joints whose angles follow it.
struct IkHandle {
  std::string name;        ///< "hand_l", "hand_r", "foot_l", "foot_r", "head", "pelvis"
  int joint = -1;          ///< the joint the handle holds (wrist, ankle, head, the root)
  std::vector<int> chain;  ///< the joints whose angles the solve turns, root side first
  bool moveRoot = false;   ///< the root's translation follows too (the pelvis)
  /// The chain's last joint is a hinge (elbow, knee) whose flexion sets the reach: the solve
  /// starts from the flexion at which the chain's root-to-handle distance is the target's.
  bool hinge = false;
};

/// The handles of `joints`' skeleton (the project's joint names, assets/skeleton.json): hands
/// (shoulder, elbow), feet (hip, knee), head (spine, neck) and pelvis (the root's translation);
/// a handle whose joints the skeleton lacks is left out.
std::vector<IkHandle> ikHandles(const Joints& joints);
/// The handle called `name` in `handles`, or nullptr.
const IkHandle* findIkHandle(const std::vector<IkHandle>& handles, const std::string& name);

/// Where a drag starts from.
struct IkHandlePose {
  std::map<std::string, Eigen::Vector3d> degrees;             ///< by joint name (absent: rest)
  Eigen::Vector3d rootTranslation = Eigen::Vector3d::Zero();  ///< m
};

struct IkHandleOptions {
  /// Ankles held where they are (with their toes, so the foot keeps its orientation); their
  /// legs (hip, knee, ankle) join the chain. A pin on the dragged foot itself is ignored.
  std::vector<int> pinnedAnkles;
  double prior = 0.05;  ///< mu: mm of goal error a degree of change is worth, squared (header)
  int iterations = 30;  ///< Levenberg-Marquardt steps at most
};

struct IkHandleResult {
  IkHandlePose pose;      ///< the start's angles with the chain's (and the pins' legs') replaced
  Points joints;          ///< #J by 3 posed joints of `pose` (m)
  double error_m = 0;     ///< the handle's joint from its target
  double pinError_m = 0;  ///< the largest move of a pinned ankle or toe
  int iterations = 0;
};

/// Moves `handle`'s joint towards `target` (m, in the posed skeleton's frame, as posedJoints puts
/// it) from `start`, as the header says. Angles stay within `axes`' limits; targets out of reach
/// are met as closely as the limits allow. Throws Error if `axes` or a joint index does not fit
/// `joints`, or a value is not finite.
IkHandleResult solveIkHandle(const Joints& joints, const std::vector<JointAxes>& axes,
                             const IkHandlePose& start, const IkHandle& handle,
                             const Eigen::Vector3d& target, const IkHandleOptions& options = {});

}  // namespace panoman
