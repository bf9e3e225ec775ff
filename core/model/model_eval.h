#pragma once
// Held-out evaluation of a trained model (issue 4; paper §6.1): samples the training never saw —
// new identities drawn with another seed, body poses, expressions, gestures, the CMU clip
// 01_03.bvh (never read by synthesis) and composite samples (a body pose, an expression and a
// gesture at once, as in the paper's motion composition) — made by the same rig as the training
// data. For each, the sample's RL / RA against its identity's rest (Eq. 1) are projected on the
// model's components by least squares (beta), the identity's rest on the shape basis (alpha), and
// the model is evaluated with and without the MLP correction; errors are vertex distances after
// rigid alignment (the model places the mesh at face 0, the rig anywhere).
//
// Identities: the pose figures use people drawn from the model's own shape space (so they measure
// the pose model), and the body figure is repeated on MakeHuman people the training never drew
// (every second with local variation), whose rest shapes the 10 shape components only
// approximate. evaluateRealShapes measures shapes and joints on MakeHuman people too.
//
// The twist test poses the template's left forearm twisted by 90 and 150 degrees with the
// twist-distributing rig, evaluates the model on its projection, and compares the smallest
// forearm cross-section area (relative to rest) with plain linear blend skinning on the same rig.

#include <cstdint>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/model/beta_fit.h"
#include "core/io/makehuman_assets.h"
#include "core/model/model.h"
#include "core/rig/face_rig.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/template_rig.h"

namespace panoman {

struct HeldOutOptions {
  bool quick = false;  ///< a few samples per subset (tests)
  std::uint64_t seed = 7;
  int threads = 2;
  std::string bvhDir = "/usr/share/assimp/models/BVH";
  std::string assetsDir;  ///< empty: defaultAssetsDir()
  Solver betaSolver = Solver::Own;  ///< of the robust beta fits (BetaFitter::fit)
  std::function<void(const std::string&, int, int)> progress;
};

/// Errors (mm) of one held-out subset.
struct SubsetErrors {
  std::string name;
  int samples = 0;
  double meanMm = 0, maxMm = 0;                          ///< with the MLP, all vertices
  double meanMmComponentsOnly = 0, maxMmComponentsOnly = 0;
  /// Mean over the subset's own region (face: the head the face rig moves; hand: the vertices
  /// skinned mostly to the hands), with the MLP; equal to meanMm for body, motion and composite.
  double regionMeanMm = 0;
};

struct TwistResult {
  double degrees = 0;
  double areaRatio = 0;     ///< PanoMan: min over forearm sections of posed / rest area
  double areaRatioLbs = 0;  ///< the same for linear blend skinning
  double areaRatioRig = 0;  ///< the twist-distributing rig that made the target
};

/// Real bodies: MakeHuman people the training never drew (another stream of the macro
/// parameters), their shapes and joints.
struct RealShapeFigures {
  int people = 0;        ///< macro bodies
  int localPeople = 0;   ///< macro bodies with local variation
  double shapeMeanMm = 0;       ///< macro bodies projected on the 10 slider components
  double shapeLocalMeanMm = 0;  ///< bodies with local variation, on the whole shape space
  double shapeLocalMeanMm10 = 0;  ///< the same on the 10 slider components
  int shapeComponents = 0;        ///< of the whole shape space
  /// Regressed joints (the model's regressor on the body) against MakeHuman's (the centroids of
  /// the joint cubes, mhJointPairs()), over the macro bodies.
  double jointMeanMm = 0, jointMaxMm = 0, fingerJointMeanMm = 0;
  std::string worstJoint;
  /// Height asked against height reached (cm) by the semantic controls, worst case over ages
  /// 10-90, both genders and the heights MakeHuman's modifier reaches there; < 0: no map.
  double semanticHeightMaxErrorCm = -1;
};

struct HeldOutReport {
  RealShapeFigures real;
  /// Pose figures on identities drawn from the model's shape space.
  SubsetErrors body, face, hand, motion, composite;
  /// The body poses again on held-out MakeHuman people (shape fit included).
  SubsetErrors bodyGenerator;
  std::vector<TwistResult> twist;  ///< 90 and 150 degrees
  double nonzerosPerEdge = 0;
  double seconds = 0;
};

/// One held-out sample: the posed mesh and the index of its identity in HeldOutData::people.
struct HeldOutSample {
  Points V;
  int identity = 0;
};

struct HeldOutIdentity {
  Points rest;
  SkinningRig skin;
  std::vector<JointFrame> frames;
  FaceRig face;
};

/// The held-out samples evaluateHeldOut measures, for other evaluations (fitting) to use the
/// same data: people[0, modelSpaceIdentities) are drawn from the model's shape space, the rest
/// are MakeHuman people (bodyGenerator's).
struct HeldOutData {
  std::vector<HeldOutIdentity> people;
  int modelSpaceIdentities = 0;
  std::vector<HeldOutSample> body, bodyGenerator, face, hand, motion, composite;
  std::vector<char> faceRegion, handRegion;  ///< template vertices of the face and hand regions
};

/// Makes the held-out data (deterministic for options.seed). Throws Error as evaluateHeldOut.
HeldOutData makeHeldOutData(const PanoManModel& model, const TemplateRig& rig,
                            const HeldOutOptions& options);

/// Evaluates `model` on held-out data made with `rig` (the template's, buildTemplateRig). Throws
/// Error if the model's topology is not the template's or an input file is missing.
HeldOutReport evaluateHeldOut(const PanoManModel& model, const TemplateRig& rig,
                              const HeldOutOptions& options);

/// The JSON of `panoman eval --json`: body_mean_mm, body_mean_mm_components_only, body_max_mm,
/// body_generator_identities_mean_mm, face_mean_mm, hand_mean_mm (region means), heldout_motion_mean_mm, composite_mean_mm,
/// twist90/150_area_ratio(_lbs), nnz_per_edge, and every subset in full under "subsets".
nlohmann::json toJson(const HeldOutReport& report);

/// Smallest ratio of posed to rest cross-section area over planes across the forearm from
/// `elbow` to `wrist` (at 5, 10, 15, 20, 30, ..., 80 % of its length: from just past the elbow, where a linear blend
/// collapses): the twist test's measure.
double forearmAreaRatio(const Points& rest, const Points& posed, const Triangles& F,
                        const Eigen::Vector3d& elbow, const Eigen::Vector3d& wrist);
/// The same for a forearm that moved (a bent elbow): the rest mesh's planes cross it between
/// its rest joints, the posed mesh's between its posed joints.
double forearmAreaRatio(const Points& rest, const Points& posed, const Triangles& F,
                        const Eigen::Vector3d& restElbow, const Eigen::Vector3d& restWrist,
                        const Eigen::Vector3d& elbow, const Eigen::Vector3d& wrist);

/// The model without its MLP correction (H = 0), for the components-alone figures.
PanoManModel withoutMlp(const PanoManModel& model);

/// Least-squares alpha (10) of a rest shape in the model's shape basis.
Eigen::VectorXd fitAlpha(const PanoManModel& model, const Points& rest);

/// The rest shape's least-squares projection on the whole shape space (shapeBasis and
/// shapeBasisMore), #V by 3.
Points projectOnShapeSpace(const PanoManModel& model, const Points& rest);

/// The real-body figures (RealShapeFigures) on MakeHuman's assets `mh`.
RealShapeFigures evaluateRealShapes(const PanoManModel& model, const TemplateRig& rig,
                                    const MakeHumanAssets& mh, const HeldOutOptions& options);

/// Mean and max distance (m) between corresponding vertices of A and B after the rigid motion
/// (rotation and translation, no scale) of A that best fits B; `region` (vertex flags) limits
/// the mean when not empty.
struct AlignedError {
  double mean = 0, max = 0, regionMean = 0;
};
AlignedError rigidAlignedError(const Points& A, const Points& B,
                               const std::vector<char>& region = {});

}  // namespace panoman
