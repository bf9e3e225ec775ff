#pragma once
// Real faces (issue 18): how a model reproduces MakeHuman's sculpted expression units and face
// pose units (core/rig/face_units.h) on the template, and whether its face components stay on
// the head.
//
// Reproduction: each unit's RL / RA on the template (Eq. 1) is projected by least squares on the
// face components (each kind on its own, as the decomposition was made), the model is evaluated
// with those face weights only (g, Eq. 3-5), and the result is aligned rigidly to the unit on
// the vertices it does not move (displacement <= kFaceMovedVertex_m: g keeps face 0 fixed, so
// the whole body may sit elsewhere). The error is the mean vertex distance over the moved
// vertices; the unit's own displacement is the mean over the same vertices.
//
// Locality: each face component at weight 1 (the largest weight of the training data: SPLOC
// scales each component so), the model aligned rigidly to the neutral on the vertices more than
// kFaceLocalityBelowNeck_m below the neck joint; the largest distance any of them moves. The
// same for each unit's projected face beta. A lone RL or RA component is no mesh's RL / RA, and
// g's least squares spreads what no mesh can do over the whole mesh (bending the body a little
// at the neck); a unit's projection is nearly realisable and stays local.

#include <Eigen/QR>
#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/io/makehuman_assets.h"
#include "core/model/model.h"
#include "core/rig/face_units.h"
#include "core/rig/template_rig.h"

namespace panoman {

inline constexpr double kFaceMovedVertex_m = 0.5e-3;
inline constexpr double kFaceLocalityBelowNeck_m = 0.05;
inline constexpr double kFaceLocalityLimit_m = 0.5e-3;

/// One unit as the model reproduces it.
struct FaceUnitError {
  std::string name;  ///< the unit type / pose unit name
  std::string set;   ///< "african" / "asian" for an expression unit; "pose" for a pose unit
  bool heldOut = false;
  int moved = 0;              ///< vertices moving more than kFaceMovedVertex_m
  double displacementMm = 0;  ///< the unit's mean displacement over them
  double errorMm = 0;         ///< the model's mean distance over them
};

/// Means over a list of units: errorMm, and relative = sum of errors / sum of displacements.
struct FaceUnitSummary {
  int units = 0;
  double meanMm = 0, displacementMm = 0, relative = 0;
};

struct RealExpressionReport {
  std::vector<FaceUnitError> units;      ///< the 48 expression units
  std::vector<FaceUnitError> poseUnits;  ///< the pose units that move the template's skin
  FaceUnitSummary given;                 ///< all expression units
  FaceUnitSummary heldOut;               ///< the held-out ones (units and pose units)
  FaceUnitSummary seen;                  ///< expression units not held out
  FaceUnitSummary poses;                 ///< all pose units
  std::vector<std::string> heldOutNames;
  double localityMaxMm = 0;   ///< largest move of a vertex far below the neck, any face component
  std::string localityWorst;  ///< the component, e.g. "beta.face.ra.3"
  int localityOver = 0;       ///< face components moving one by more than kFaceLocalityLimit_m
  /// The same move for each unit's projected face beta (the betas real expressions take).
  double localityUnitsMaxMm = 0;
  double seconds = 0;
};

/// Face beta of a unit: the least-squares projection of `target`'s RL / RA (against the
/// model's rest at alpha = 0) on the face components; other betas at the neutral.
ModelParams projectFace(const PanoManModel& model, const Topology& topo, const Points& target);

/// projectFace for many targets (the expression presets, the contact sheet): the normal
/// equations of each kind, M^T M of the #E x K face components, are formed and factorised once
/// (as splocWeights does per call), so a target costs its RL / RA and one M^T x.
/// Keeps references to `model` and `topo`.
class FaceProjector {
 public:
  FaceProjector(const PanoManModel& model, const Topology& topo);
  ModelParams project(const Points& target) const;

 private:
  const PanoManModel& model_;
  const Topology& topo_;
  std::array<std::optional<Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>>, kModelKinds>
      normal_;
};

/// Rigidly aligns A to B on the flagged vertices; returns the aligned A.
Points alignedOn(const Points& A, const Points& B, const std::vector<char>& on);

/// Evaluates `model` (of the template) on MakeHuman's face units. `heldOut`: unit names whose
/// figures are also summarised apart (with their left / right partners). `quick`: one set of
/// expression units and no pose units (tests).
RealExpressionReport evaluateRealExpressions(const PanoManModel& model, const TemplateRig& rig,
                                             const MakeHumanAssets& mh,
                                             const std::vector<std::string>& heldOut = {},
                                             bool quick = false);

/// Displacements (#V by 3, m, on the template) of every unit as evaluateRealExpressions uses
/// them: the 48 expression units then the pose units, with their names and sets.
struct FaceUnitTargets {
  std::vector<std::string> names, sets;
  std::vector<Points> targets;  ///< the template with the unit applied
};
///   templateV  the template's vertices (MakeHuman's default human: the pose units turn about
///              its bones)
FaceUnitTargets faceUnitTargets(const Points& templateV, const MakeHumanAssets& mh);

/// eval --json's keys: real_expression_mean_mm, real_expression_relative (given units),
/// real_expression_held_out_mean_mm / _relative (when units were held out), face_pose_unit_mean_mm,
/// face_locality_max_mm, and everything under "real_expressions".
nlohmann::json toJson(const RealExpressionReport& report);

}  // namespace panoman
