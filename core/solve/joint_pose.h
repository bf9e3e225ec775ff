#pragma once
// Posing the model by its joints (forward kinematics), as an artist does: rotations of the
// skeleton's joints (core/rig/joint_angles.h gives them from angles in degrees) -> beta -> V.
//
// This is PanoMan, not skinning: the mesh is g(alpha, beta) (Eq. 3-5). Two ways to beta:
//   draft    beta = the model's theta -> beta MLP (the paper's second MLP, Fig. 9) at alpha and
//            the pose; one network evaluation, for live feedback while a joint is dragged.
//   refined  the identity's rest shape B_S(alpha) (Eq. 2) is skinned at the pose with the
//            template's artist weights (skinMesh, core/rig/skinning.h: the rig that made the
//            training poses), its RL / RA against the rest (Eq. 1) are fitted by the robust beta
//            fit (Huber, core/model/beta_fit.h: creases the components cannot represent do not
//            pull the rest of the body), and g reconstructs the mesh. The beta then realises the
//            asked rotations as closely as the components can.
// Either way the mesh is placed rigidly (rotation and translation, no scale) so that its
// regressed joints best meet where the rotations put the skeleton's joints: the global
// orientation and the root translation are the root's, which RL / RA do not see.
//
// The refined mesh then meets the joints. g integrates RL / RA from a fixed triangle outwards,
// so small errors of the fitted beta add up along a limb: a hand can land centimetres from its
// wrist joint. A last stage (JointStage) moves the placed g(alpha, beta) so that its regressed
// joints meet the rig-posed body's regressed joints. Not the skeleton's joints themselves: no
// mesh bent as the rig bends it meets those, because bending squeezes the inside of the ring of
// vertices an elbow's or a knee's regressor averages (the rig's own posed mesh puts a bent
// elbow's regressed joint centimetres from the skeleton's, docs/measurements.md); a stage that
// chased the skeleton's joints bent the arm further than asked to drag that average along.
//   Bones  the smallest chain of bone rotations (one per joint, about the joint, composed from
//          the root down as forward kinematics composes them, plus the root's translation) that
//          takes the regressed joints onto their targets, the bones' motions blended by the
//          artist weights: a linear least-squares problem in 3 + 3 #J unknowns, solved and
//          applied exactly a few times over. The motions are g's drift (a few degrees), so the
//          blend adds no skinning artefact: the shape, creases and twist stay g's.
//   Shell  the energy of the paper's fit (§5, Eq. 6 with the point constraints of Eq. 11),
//              E(V) = E_S + E_B + lambda sum_j |r_j . V - J_j|^2,
//          over the vertices, beta held, by damped Gauss-Newton (core/solve/shell_solver.h): each
//          joint's regressor row r_j pulled to its target J_j while the mesh keeps beta's
//          lengths and angles. Exact, but each step factors a matrix that the joints' dense
//          regressor rows fill: seconds per pose (docs/measurements.md), for comparison.
// With a joint stage the mesh is no longer g(alpha, beta) exactly, but g's mesh moved onto the
// joints. Last, where a refined mesh still folds (a crease pressed past 90 degrees: no fold is
// what the presets and the animation promise), the skin there is smoothed until it does not
// (relaxFolds, core/rig/fold_free.h): a few vertices moved by millimetres.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/base/solver_choice.h"
#include "core/model/model.h"
#include "core/rig/fold_free.h"
#include "core/rig/joint_angles.h"
#include "core/rig/skinning.h"
#include "core/rig/template_rig.h"

namespace panoman {

/// How a refined pose is moved onto the asked joints (header).
enum class JointStage { None, Bones, Shell };

struct JointPoseOptions {
  /// false: the draft only (the theta MLP). A model without a theta MLP is always refined.
  bool refine = true;
  /// Solver of the robust beta fit (BetaFitter::fit).
  Solver betaSolver = Solver::Own;
  /// The joint stage of a refined pose (header).
  JointStage jointStage = JointStage::Bones;
  /// Its iterations: blend passes (Bones) or Gauss-Newton steps (Shell); 0: none.
  int jointIterations = 3;
  /// lambda of the Shell stage's constraints (1 / m^2, as FitOptions::lambda).
  double jointWeight = 1e5;
  /// The Bones stage's ridge on its rotations (m^2 / rad^2, header: eps).
  double bonesRidge = 0.1;
  /// How far (m) a joint stage's target may stay from the skeleton's joint: the rig-posed
  /// body's regressed joint, moved towards the skeleton's joint until it is at most this far
  /// from it. A bent elbow's or knee's regressed joint lies up to 4 cm from the skeleton's even
  /// on the rig's own body (header); every other joint keeps the rig body's target. 0: the rig
  /// body's regressed joints as they are.
  double targetReach_m = 0;
  /// A refined pose's last step: where the mesh still folds (an edge whose two triangles face
  /// apart where they did not at rest: a crease such as the groin or the armpit pressed past 90
  /// degrees), the skin is smoothed until it does not (core/rig/fold_free.h relaxFolds).
  bool relaxFolds = true;
};

struct JointPoseResult {
  Points V;            ///< #V by 3, g(alpha, beta) placed on the posed skeleton (m)
  ModelParams params;  ///< alpha and beta of V
  Points joints;       ///< #J by 3: where the rotations put the skeleton's joints (m)
  Points rigV;         ///< #V by 3 rig-posed mesh the refined beta was fitted to; empty for
                       ///< a draft
  bool refined = false;
  int jointIterations = 0;  ///< passes (Bones) or accepted Gauss-Newton steps (Shell)
  FoldRelaxReport folds;    ///< what the fold relaxation found and did (refined poses)
  double seconds = 0;
};

/// Poses one identity (shape alpha) by its joints, many times: the rest shape, its skeleton,
/// its rig and a ModelEvaluator are kept between calls. Not thread-safe; one per thread.
class JointPoser {
 public:
  /// `model` and `rig` must outlive the poser; the model's joints must be the rig's (the same
  /// names in the same order, the template's vertex count), else Error. alpha: <= 10 entries.
  JointPoser(const PanoManModel& model, const TemplateRig& rig,
             const Eigen::VectorXd& alpha = Eigen::VectorXd());
  ~JointPoser();
  JointPoser(const JointPoser&) = delete;
  JointPoser& operator=(const JointPoser&) = delete;

  /// Changes the identity (rebuilds the rest shape, the skeleton and the rig when alpha changed).
  void setAlpha(const Eigen::VectorXd& alpha);
  const Eigen::VectorXd& alpha() const;
  /// The identity's rest shape B_S(alpha) (#V by 3) and its skeleton (rest joints regressed from
  /// it by the model's joint regressor).
  const Points& rest() const;
  const Joints& joints() const;
  /// The joints' frames and limits on this identity's skeleton (core/rig/joint_angles.h).
  const std::vector<JointAxes>& axes() const;
  /// The identity's rig (the template's artist weights on its skeleton).
  const SkinningRig& skin() const;

  /// `pose` (#J local rotations, rest-relative, rest-world axes, and the root translation) ->
  /// mesh, as options say. Throws Error if pose.local does not have #J entries or is not finite.
  JointPoseResult pose(const SkeletonPose& pose, const JointPoseOptions& options = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot JointPoser(model, rig, alpha).pose(pose, options).
JointPoseResult poseFromJoints(const PanoManModel& model, const TemplateRig& rig,
                               const Eigen::VectorXd& alpha, const SkeletonPose& pose,
                               const JointPoseOptions& options = {});

/// theta of `pose` as the theta MLP takes it (thetaMlpThetaSize: the #J x 3 axis-angle,
/// joint-major, then #X expression weights, here zero).
Eigen::VectorXd thetaOfPose(const PanoManModel& model, const SkeletonPose& pose);

/// V moved by the rigid motion (no scale) that best takes its regressed joints (the model's
/// regressor) onto `joints` (#J by 3), in the least-squares sense (Umeyama / Kabsch).
Points placeOnJoints(const PanoManModel& model, const Points& V, const Points& joints);

}  // namespace panoman
