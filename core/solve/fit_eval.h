#pragma once
// Fitting held-out poses from the 127 Totalcapture feature points (issue 5; paper §6.2 and
// Table 1): `panoman eval --fit`. The samples are evaluateHeldOut's (core/model/model_eval.h):
// composite poses (a body pose, an expression and a gesture at once), frames of the CMU clip
// 01_03.bvh and body poses of people made by the identity generator. For each, the targets are
// the feature points measured on the true mesh (joints by the model's regressor, surface points
// as they are); the fit sees nothing else. Errors are distances in the targets' frame, no
// alignment: feature points of the fit against their targets, and every vertex against the
// true mesh.
//
// The twist comparison fits the template with its left forearm twisted by 150 degrees (the
// twist-distributing rig) from its feature points, and compares the smallest forearm cross-
// section of the fit with that of plain linear blend skinning on the same rig posed by the
// fit's own IK.
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>
#include "core/model/model_eval.h"
#include "core/solve/fit.h"

namespace panoman {

struct FitSubsetErrors {
  std::string name;
  int fits = 0;
  double featureMeanMm = 0, featureMaxMm = 0;
  double featureRegionMeanMm[kModelGroups] = {};  ///< body, face, hand feature points
  double vertexMeanMm = 0, vertexMaxMm = 0;
  double vertexFaceMeanMm = 0, vertexHandMeanMm = 0;  ///< over the face / hand regions
  /// Per body part (kFitParts): the part's share of vertexMeanMm (the parts' errors summed over
  /// their vertices and divided by all vertices, so the shares add up to the mean) and the
  /// mean over the part's own vertices.
  std::vector<double> partShareMm, partMeanMm;
  std::vector<double> vertexMeanPerFitMm;  ///< each fit's mean vertex error, in fit order
  double secondsMean = 0, secondsMax = 0;
  std::vector<double> stageSecondsMean;  ///< ik, g, face, body, hand
  std::vector<double> stageIterationsMean;
};

/// Body parts of the per-part vertex errors: every vertex belongs to the part of the joint with
/// its largest skinning weight.
inline constexpr const char* kFitParts[] = {"head", "torso", "upper_arms", "forearms", "hands",
                                            "thighs", "shins", "feet"};
inline constexpr int kFitPartCount = 8;

/// The part (index into kFitParts) of a joint, by the rig's joint names.
int fitPartOfJoint(const std::string& jointName);

struct FitEvalReport {
  std::vector<FitSubsetErrors> subsets;
  FitSubsetErrors all;  ///< every fit together
  int featurePoints = 0;
  double twist150AreaRatio = 0, twist150AreaRatioLbs = 0;
  double seconds = 0;
};

/// Fits `fitsPerSubset` held-out samples of each subset (quick: 1). Throws Error as
/// evaluateHeldOut.
FitEvalReport evaluateFits(const PanoManModel& model, const TemplateRig& rig,
                           const HeldOutOptions& options, const FitOptions& fit,
                           int fitsPerSubset = 8);

/// {"fit_feature_mean_mm", "fit_feature_max_mm", "fit_feature_body/face/hand_mean_mm",
///  "fit_vertex_mean_mm", "fit_vertex_max_mm", "fit_vertex_face/hand_mean_mm",
///  "fit_seconds_mean", "fit_seconds_max", "fit_stage_seconds_mean": {"ik", ...},
///  "fit_twist150_area_ratio", "fit_twist150_area_ratio_lbs", "fit_feature_points",
///  "fit_vertex_parts": {part: {"share_mm", "mean_mm"}}, "fit_subsets": [...]}
nlohmann::json toJson(const FitEvalReport& report);

}  // namespace panoman
