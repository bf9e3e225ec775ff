#pragma once
// The trained PanoMan model and its evaluation (paper Eq. 3-5).
//
//   rest(alpha)   = shape_mean + sum_i alpha_i S_i                                  (Eq. 2)
//   RL(beta)      = sum_g (mean_rl_g + M_rl_g beta_rl_g) + R_L(beta_body_rl, beta_body_ra)
//   RA(beta)      = sum_g (mean_ra_g + M_ra_g beta_ra_g) + R_A(beta_body_rl, beta_body_ra)
//   V(alpha,beta) = g(RL, RA, rest(alpha))                              (Eq. 3-5, Appendix A)
//
// g is core/geometry/reconstruct.h's Reconstructor. The groups g are body, face and hand; each kind
// (RL, RA) has its own sparse localized components per group. R = (R_L, R_A) is the MLP
// correction of the body's components (one hidden ReLU layer with a compressed output head).
// Optionally the model also holds the paper's second MLP, theta -> beta (core/model/theta_mlp.h),
// which gives a fit its starting weights from a skeleton pose and expression weights.
//
// The neutral pose. The three groups' means add up, so the rest shape is reproduced only when
//     sum_g (mean_k_g + M_k_g beta_neutral_k_g) + R_k(beta_neutral_body) = 0   for k = rl, ra.
// A trainer either stores the data means and, as beta_neutral, the weights that cancel them, or
// stores means that cancel by themselves with beta_neutral = 0 (the default when the file has
// none). neutralParams() returns alpha = 0 and beta = beta_neutral; evaluating them gives the
// mean shape exactly when the equation above holds (the loader does not enforce it).
//
// The model file is a NumPy .npz (core/io/npz.h), see saveModel for its arrays. Values are stored
// as float32 and computed in double.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <cstdint>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/reconstruct.h"
#include "core/geometry/topology.h"
#include "core/io/npz.h"
#include "core/model/theta_mlp.h"

namespace panoman {

/// Format version this code writes and the only one it reads. Version 2: the bodies of
/// MakeHuman's people (their joints, skin weights and shapes), the extra shape components and
/// the semantic shape map; version-1 files are refused with how to rebuild.
inline constexpr std::int32_t kModelFormatVersion = 2;
/// Number of shape components the sliders drive (alpha has at most this many entries).
inline constexpr int kModelShapeComponents = 10;
/// Most shape components a file keeps in all (the 10 of alpha and shape_basis_more).
inline constexpr int kModelMaxShapeComponents = 50;

/// The two kinds of edge quantities: relative length change RL and dihedral change RA (Eq. 1).
enum ModelKind : int { kKindRl = 0, kKindRa = 1 };
/// The three groups of components.
enum ModelGroup : int { kGroupBody = 0, kGroupFace = 1, kGroupHand = 2 };
inline constexpr int kModelKinds = 2;
inline constexpr int kModelGroups = 3;
/// File-name parts: kModelKindNames[k] is "rl" / "ra", kModelGroupNames[g] "body" / "face" /
/// "hand"; arrays are named "{kind}_{group}_...".
inline constexpr const char* kModelKindNames[kModelKinds] = {"rl", "ra"};
inline constexpr const char* kModelGroupNames[kModelGroups] = {"body", "face", "hand"};

/// Sparse localized components of one kind and group.
struct ModelComponents {
  /// #E mean (RL unitless, RA rad), edge order of Topology.
  Eigen::VectorXd mean;
  /// #E by K_g components, compressed column storage; column j is component j. Explicit zeros
  /// are kept as stored.
  Eigen::SparseMatrix<double> comp;
  int numComponents() const { return static_cast<int>(comp.cols()); }
};

/// Before g, RL is limited to at least kModelMinRl (every edge keeps a fifth of its rest length):
/// a blend of components far outside the training poses can ask for an edge of length <= 0,
/// which no mesh has and which would make g's connection maps meaningless.
inline constexpr double kModelMinRl = -0.8;

/// Inputs of the MLP are clamped to [-kMlpInputLimit, kMlpInputLimit]: the trainer scales every
/// component so its weights span [-1, 1] over the training data, and a ReLU network extrapolates
/// without bound beyond what it was trained on.
inline constexpr double kMlpInputLimit = 1.0;

/// The MLP correction R(beta_body_rl, beta_body_ra) -> (R_L, R_A), one hidden layer of H ReLU
/// units and a compressed output head:
///   x = clamp(concat(beta_body_rl, beta_body_ra), -kMlpInputLimit, kMlpInputLimit)
///                                               (2 K_body; K_body = body components per kind)
///   h = max(0, w1 x + b1)                       (H)
///   c = w2 h + b2                               (P coefficients)
///   r = basis_mean + basis^T c                  (2 #E: R_L = r[0, #E), R_A = r[#E, 2 #E))
/// A full output head (H -> 2 #E) is the special case P = 2 #E with basis = identity and
/// basis_mean = 0; it is not stored in any other way. H = 0 means no MLP: then P = 0 and
/// basis_mean = 0, so R = 0 (the loader checks this).
struct ModelMlp {
  Eigen::MatrixXd w1;         ///< H by 2 K_body
  Eigen::VectorXd b1;         ///< H
  Eigen::MatrixXd w2;         ///< P by H
  Eigen::VectorXd b2;         ///< P
  Eigen::MatrixXd basis;      ///< P by 2 #E residual basis (rows: RL part, then RA part)
  Eigen::VectorXd basisMean;  ///< 2 #E
  int numHidden() const { return static_cast<int>(w1.rows()); }
  int numInputs() const { return static_cast<int>(w1.cols()); }
  int numCoefficients() const { return static_cast<int>(w2.rows()); }
};

/// A loaded model. Treat as immutable once loaded: ModelEvaluator keeps a reference to it.
struct PanoManModel {
  std::int32_t formatVersion = kModelFormatVersion;
  Triangles faces;                                               ///< #F by 3 vertex indices
  Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges;  ///< #E by 2, Topology's order
  Points shapeMean;                                              ///< #V by 3 mean rest shape (m)
  /// 10 by 3 #V: row i is S_i flattened (x0, y0, z0, x1, ...), scaled by its standard deviation
  /// (m), so alpha ~ N(0, I) — as ShapePca::basis.
  Eigen::MatrixXd shapeBasis;
  /// The shape components after the first 10 (K_more by 3 #V, the same layout and scaling,
  /// K_more <= 40), for projecting and fitting shapes with the whole shape space; 0 rows: none.
  Eigen::MatrixXd shapeBasisMore;
  /// The semantic shape map (core/model/shape_semantic.h): 10 by kSemanticFeatures, alpha =
  /// semanticMap * semanticFeatures(...); 0 rows: none.
  Eigen::MatrixXd semanticMap;
  /// components[kind][group], kind in ModelKind, group in ModelGroup.
  std::array<std::array<ModelComponents, kModelGroups>, kModelKinds> components;
  ModelMlp mlp;                         ///< the correction R
  ThetaMlp thetaMlp;                    ///< theta -> beta (core/model/theta_mlp.h); empty: none
  /// The body training poses (N by 3 #J: local axis-angle, joint-major, as the dataset's theta
  /// labels), the pose prior fitting draws on for joints no target sees (core/solve/pose_prior.h);
  /// empty: none.
  Eigen::MatrixXd posePriorTheta;
  std::vector<std::string> jointNames;  ///< #J joint names (UTF-8), unique, non-empty
  std::vector<int> jointParents;        ///< #J: -1 for joint 0, parents[j] in [0, j) otherwise
  /// #J by #V joint regressor (CSC): joints = regressor * V.
  Eigen::SparseMatrix<double> jointRegressor;
  /// Optional betaNeutral[kind][group] (K_g each) — the beta of the rest pose; absent: zero.
  std::optional<std::array<std::array<Eigen::VectorXd, kModelGroups>, kModelKinds>> betaNeutral;
  std::string trainingData;  ///< free text: what the model was trained on
  std::string date;          ///< creation date, e.g. ISO 8601 "2026-12-12T08:30:00Z"

  int numVertices() const { return static_cast<int>(shapeMean.rows()); }
  int numFaces() const { return static_cast<int>(faces.rows()); }
  int numEdges() const { return static_cast<int>(edges.rows()); }
  int numJoints() const { return static_cast<int>(jointNames.size()); }
  /// K_g of `group` (the same for both kinds; the loader checks this).
  int numComponents(int kind, int group) const { return components[kind][group].numComponents(); }
};

/// Writes `model` to the .npz file `path` (atomically, core/io/npz.h writeNpz) with the arrays
///   format_version                 int32 scalar (kModelFormatVersion)
///   faces                          int32 #F x 3
///   edges                          int32 #E x 2 (Topology(faces).edges())
///   shape_mean                     float32 #V x 3
///   shape_basis                    float32 10 x #V x 3
///   shape_basis_more               float32 K_more x #V x 3  (only when shapeBasisMore is set)
///   shape_semantic_map             float32 10 x kSemanticFeatures  (only when semanticMap is set)
///   {k}_{g}_mean                   float32 #E            k in rl, ra; g in body, face, hand
///   {k}_{g}_comp_data              float32 nnz           CSC of the #E x K_g components
///   {k}_{g}_comp_indices           int32 nnz             row indices
///   {k}_{g}_comp_indptr            int32 K_g + 1         column starts
///   {k}_{g}_comp_shape             int32 [#E, K_g]
///   {k}_{g}_beta_neutral           float32 K_g           (only when model.betaNeutral is set)
///   joint_names                    Unicode #J
///   joint_parents                  int32 #J
///   joint_regressor_data/indices/indptr/shape   CSC of the #J x #V regressor, as above
///   mlp_w1 (H x 2K_body), mlp_b1 (H), mlp_w2 (P x H), mlp_b2 (P), mlp_basis (P x 2#E),
///   mlp_basis_mean (2#E)           float32
///   theta_mlp_expressions          int32 scalar #X       the theta -> beta MLP (ThetaMlp): all
///   theta_mlp_input_offset         float32 D             nine arrays when model.thetaMlp is
///   theta_mlp_input_scale          float32 D, all > 0    not empty, none otherwise; with
///   theta_mlp_w1, theta_mlp_b1     float32 H1 x D, H1    D = 10 + 3 (#J - 1) + #X and
///   theta_mlp_w2, theta_mlp_b2     float32 H2 x H1, H2   S = sum of K_g over both kinds and
///   theta_mlp_w3, theta_mlp_b3     float32 S x H2, S     all groups, rl_body first
///   pose_prior_theta               float32 N x 3 #J      (only when model.posePriorTheta is set)
///   info_training_data, info_date  Unicode scalars
/// Doubles are rounded to float32. The archive is validated exactly as loadModel does before
/// anything is written, so a model that could not be loaded back is never written.
/// Throws panoman::Error naming `path` and the array at fault.
void saveModel(const std::string& path, const PanoManModel& model);

/// Reads a model written by saveModel (or by NumPy with the same arrays).
/// Checks every array: present (the theta_mlp_* ones all or none), dtype, shape consistent with
/// #V (shape_mean), #F, #E, K_g, #J, H and P (and the theta MLP's with #J, #X and sum K_g),
/// values finite, the theta MLP's input scales > 0, CSC structure (indptr starts at 0, never
/// decreases, ends at nnz; indices in range and strictly increasing within a column), faces in
/// range and forming a closed, connected mesh that uses every vertex, edges equal to
/// Topology(faces).edges(), joint names unique and non-empty, parents a tree in order,
/// format_version supported.
/// Throws panoman::Error with one line naming `path` and the array, also for a damaged or
/// truncated file.
PanoManModel loadModel(const std::string& path);

/// Builds and checks a model from arrays already read (what loadModel does after readNpz), with
/// the same checks and messages; `file` names the source in them.
PanoManModel modelFromArchive(const NpzArchive& archive, const std::string& file);

/// Parameters of one evaluation.
struct ModelParams {
  /// Up to 10 shape coefficients (missing ones are 0), N(0, 1) each.
  Eigen::VectorXd alpha;
  /// beta[kind][group]: exactly K_g component weights each.
  Eigen::VectorXd beta[kModelKinds][kModelGroups];
};

/// Removes the MLP correction of `model` (H = 0, P = 0, basis_mean 0), leaving R = 0.
void clearMlp(PanoManModel& model);

/// alpha = 0 and beta = model.betaNeutral (zero vectors of the right sizes when absent).
ModelParams neutralParams(const PanoManModel& model);

/// The MLP correction (ModelMlp) for input x = concat(beta_body_rl, beta_body_ra), in double
/// throughout (the reference; evaluation multiplies the output head in float32, as it is stored,
/// which differs by rounding only).
///   returns 2 #E (R_L then R_A); zeros of length basisMean.size() when H = 0.
/// Throws Error if x.size() != 2 K_body.
Eigen::VectorXd mlpCorrection(const ModelMlp& mlp, const Eigen::VectorXd& x);

/// Rest shape of alpha: shape_mean + sum_i alpha_i S_i (#V by 3, m). Throws Error if alpha has
/// more than 10 entries.
Points modelRestShape(const PanoManModel& model, const Eigen::VectorXd& alpha);

/// The RL and RA (#E each) that evaluation hands to g for `params` (Eq. 3-4): the blend of every
/// group, the MLP correction, RL limited to kModelMinRl. Throws Error as evaluateModel.
Rla modelRla(const PanoManModel& model, const ModelParams& params);
/// One-shot evaluation (Eq. 3-5): builds the topology and a Reconstructor, returns #V by 3
/// positions (m), placed like the rest shape at face 0. Throws Error on wrong parameter sizes or
/// non-finite parameters. For many calls use ModelEvaluator.
Points evaluateModel(const PanoManModel& model, const ModelParams& params);

/// Wall-clock parts (ms) of the last ModelEvaluator::evaluate.
struct ModelTimings {
  double rest_ms = 0;   ///< rest shape and Reconstructor::setRest (0 when alpha did not change)
  double blend_ms = 0;  ///< sum_g mean_g + M_g beta_g for both kinds
  double mlp_ms = 0;    ///< the MLP correction
  double g_ms = 0;      ///< the reconstruction g
  double total_ms = 0;
  bool restRebuilt = false;  ///< whether this call rebuilt the rest shape
  ReconstructTimings g;      ///< the Reconstructor's own parts of this call
};

/// The options of g for model evaluation: the frame solve stops at a gradient of 1e-4 rather
/// than g's default 1e-9. Blended components are never exactly realisable, so g iterates; on 10
/// projected held-out composite poses the looser stop moves vertices by 0.4 micrometres on
/// average and 7 at most (against a 1e-10 solve), with 2.5 frame iterations per pose where 1e-5
/// takes 3.3 — a thousandth of the model's own error for a quarter of g's time. Two threads: the
/// evaluator is the interactive path (sliders, drags, fits); callers that already run one
/// evaluator per core should set threads to 1.
ReconstructorOptions modelReconstructorOptions();

/// modelReconstructorOptions with the frame solve warm-started from the previous call
/// (ReconstructorOptions::warmStart): for evaluators that follow one edit through nearby
/// parameters (the editor's worker, a dragged slider, an animation). The result then depends on
/// the call history within the frame tolerance, so fits and training keep the cold options.
ReconstructorOptions interactiveReconstructorOptions();

/// Frame-solve steps of a draft evaluation (draftReconstructorOptions).
inline constexpr int kDraftFrameIterations = 2;

/// interactiveReconstructorOptions with the frame solve capped at kDraftFrameIterations
/// nonlinear-CG steps: for the meshes shown while a control moves (the editor's sliders and
/// joints), each replaced by a full-tolerance evaluation when the control is released. Warm
/// started, the frames are already near the minimiser, so the cap trims the last step or two;
/// `panoman bench` reports the time (eval_draft_ms) and the draft's largest vertex distance from
/// the converged mesh over a slider sweep (eval_draft_max_mm).
ReconstructorOptions draftReconstructorOptions();

/// Cached evaluation for many calls on one model: the topology, one Reconstructor (its rest
/// replaced with setRest only when alpha changes), and scratch buffers, so that the blend and
/// the MLP allocate nothing. Gives the same result as evaluateModel (up to rounding).
class ModelEvaluator {
 public:
  /// `model` must outlive the evaluator and must not change while it is in use.
  explicit ModelEvaluator(const PanoManModel& model,
                          const ReconstructorOptions& options = modelReconstructorOptions());
  /// A temporary model would dangle.
  explicit ModelEvaluator(PanoManModel&&, const ReconstructorOptions& = {}) = delete;

  /// Positions (#V by 3, m) for `params`; the reference stays valid until the next call.
  /// Throws Error as evaluateModel does.
  const Points& evaluate(const ModelParams& params);

  /// RL and RA (#E each) for `params` as evaluate hands them to g (blend, MLP correction, RL
  /// limited to kModelMinRl), without g; the reference stays valid until the next call. Sets
  /// lastRl, lastRa and lastCorrection; blend_ms and mlp_ms of lastTimings.
  const Rla& blend(const ModelParams& params);
  /// The MLP correction (2 #E: R_L then R_A; zero without an MLP) of the last blend or evaluate.
  const Eigen::VectorXd& lastCorrection() const { return mlpOut_; }
  const ModelTimings& lastTimings() const { return timings_; }
  /// How many times the rest shape was (re)built, the first evaluation included.
  int restBuilds() const { return restBuilds_; }
  /// RL and RA (#E) of the last evaluation, as given to g (RL limited to kModelMinRl).
  const Eigen::VectorXd& lastRl() const { return rl_; }
  const Eigen::VectorXd& lastRa() const { return ra_; }
  const Topology& topology() const { return topo_; }

 private:
  /// body(lo, hi, part) over [0, n) in two parts, on g's two threads once g exists
  /// (Reconstructor::forRange), one after the other before.
  void splitLoop(int n, const std::function<void(int lo, int hi, int part)>& body);

  const PanoManModel& model_;
  ReconstructorOptions options_;
  Topology topo_;
  std::optional<Reconstructor> recon_;
  Eigen::VectorXd alpha_;  ///< alpha of the current rest (padded to 10)
  Points rest_;
  Eigen::VectorXd rl_, ra_, mlpIn_, mlpHidden_, mlpCoeff_, mlpOut_;
  Eigen::MatrixXf mlpHead_;  ///< the MLP's basis in float32, as stored in the file
  Eigen::VectorXf mlpCoeffF_, mlpOutF_;
  Points out_;
  ModelTimings timings_;
  Rla last_;
  int restBuilds_ = 0;
  // Incremental updates (a dragged slider changes one weight): the blend before the MLP per
  // kind, the MLP's clamped input and hidden pre-activation, with the weights they were made
  // from. `incremental_` counts updates since the last full product (drift is bounded by
  // redoing the full product every kFullEvery updates).
  Eigen::VectorXd blendSum_[kModelKinds];
  ModelParams blendBeta_;
  Eigen::VectorXd mlpInPrev_, mlpPre_;
  bool haveBlend_ = false, haveMlp_ = false;
  int blendUpdates_ = 0, mlpUpdates_ = 0;
  void blendInto(const ModelParams& params);
  void mlpCoefficientsInto();
};

/// Counts of a model, what `panoman info` prints.
struct ModelInfo {
  std::string path;  ///< the file the model came from
  std::int32_t formatVersion = 0;
  int vertices = 0, faces = 0, edges = 0, joints = 0;
  int shapeComponents = 0;                                ///< rows of the shape basis
  int components[kModelKinds][kModelGroups] = {};         ///< K_g per kind and group
  std::int64_t nonzeros[kModelKinds][kModelGroups] = {};  ///< stored entries of each M
  std::int64_t nonzerosPerGroup[kModelGroups] = {};       ///< both kinds together
  std::int64_t nonzerosTotal = 0;                         ///< all six matrices
  double nonzerosPerEdge = 0;                             ///< nonzerosTotal / #E
  int mlpInputs = 0, mlpHidden = 0, mlpCoefficients = 0, mlpOutputs = 0;  ///< 2K_body, H, P, 2#E
  /// The theta MLP: D, {H1, H2} (empty when there is none), sum K_g, #X.
  int thetaMlpInputs = 0, thetaMlpOutputs = 0, thetaMlpExpressions = 0;
  int posePriorPoses = 0;  ///< rows of pose_prior_theta (0: no pose prior)
  std::vector<int> thetaMlpHidden;
  bool hasBetaNeutral = false;
  std::string trainingData, date;
};

/// Counts of `model`; `path` is only copied into the result.
ModelInfo describeModel(const PanoManModel& model, const std::string& path);

/// {"path", "format_version", "vertices", "faces", "edges", "joints", "shape_components",
///  "components": {"rl": {"body": K, ...}, "ra": {...}}, "nonzeros": {"rl": {...}, "ra": {...}},
///  "nonzeros_per_group": {"body": n, ...}, "nonzeros_total", "nonzeros_per_edge",
///  "mlp": {"inputs", "hidden", "coefficients", "outputs"},
///  "theta_mlp": {"inputs", "hidden": [H1, H2], "outputs", "expressions"} (zeros and [] when the
///  model has none), "beta_neutral" (bool),
///  "training_data", "date"}
nlohmann::json toJson(const ModelInfo& info);

}  // namespace panoman
