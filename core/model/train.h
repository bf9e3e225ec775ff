#pragma once
// Training the PanoMan model from a dataset (paper §4.2-4.4, DESIGN.md §1 and §4):
//   1. shape PCA of the population's rest shapes (Eq. 2), about the template so alpha = 0 is it;
//   2. per group (body, face, hand) and kind (RL, RA): the samples' RL / RA against their own
//      identity's rest shape (Eq. 1), and sparse localized components of them (core/model/sploc.h)
//      with adaptive supports measured by geodesics on the template;
//   3. the MLP correction R(beta_body) -> (R_L, R_A) on the body subset's residuals, with its
//      output compressed to a PCA basis of those residuals (ModelMlp);
//   4. the theta -> beta MLP (core/model/theta_mlp.h, paper Fig. 9) on every sample's theta label
//      (theta.npy) and the robust fit of its beta, when the dataset has the labels.
//
// The components decompose the data itself, not its deviation from a mean: the rest pose has
// RL = RA = 0, so storing zero means makes beta = 0 the rest pose exactly (no beta_neutral), and a
// group's components stay zero where its subset never moves (a body component never touches the
// fingers, a face component never the knees) — what lets the groups be combined (§4.4).

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/geometry/topology.h"
#include "core/io/dataset.h"
#include "core/model/model.h"
#include "core/model/sploc.h"
#include "core/rig/skeleton.h"

namespace panoman {

/// Decomposition settings of one group.
struct GroupTrainOptions {
  int components = 50;         ///< K_g, for both RL and RA
  double minSupport_m = 0.02;  ///< adaptive support radius range (SplocOptions)
  double maxSupport_m = 0.3;
  /// Frames given to the decomposition (evenly spaced over the subset); 0: all. The weights of
  /// every sample are fitted afterwards by least squares.
  int maxFrames = 0;
};

struct TrainOptions {
  /// groups[g] in ModelGroup order; the paper's counts are 250 / 100 / 50. The face's supports
  /// reach 25 cm: MakeHuman's jaw and mouth units move the whole lower face (with 12 cm the
  /// held-out unit types came out at 3.09 mm, with 25 cm at 2.84 mm; docs/measurements.md).
  std::array<GroupTrainOptions, kModelGroups> groups = {
      GroupTrainOptions{250, 0.05, 0.6, 1500}, GroupTrainOptions{100, 0.01, 0.25, 1500},
      GroupTrainOptions{50, 0.01, 0.08, 1500}};
  /// The face components' supports end this far (m) below the template's neck joint: edges with
  /// an end lower are never in a face component, so a face beta cannot bend the body (issue 18's
  /// locality: the body more than 5 cm below the neck stays rigid). < 0: no limit.
  double faceSupportBelowNeck_m = 0.045;
  int splocIterations = 10;
  double sparsity = 0.01;
  int mlpHidden = 1500;       ///< H; 0 trains no MLP
  /// P, coefficients of the compressed head (an uncentred PCA basis of the body residuals), >= 1.
  int mlpCoefficients = 256;
  int mlpEpochs = 400;            ///< at most; the best epoch on the validation split is kept
  int mlpBatch = 64;
  double mlpLearningRate = 1e-3;  ///< Adam, decayed by cosine to 5 % over the epochs
  double mlpWeightDecay = 1e-4;   ///< decoupled (AdamW)
  double mlpValidation = 0.1;     ///< fraction of body samples held out for early stopping
  /// Residual targets are clipped at mlpClip times the robust fit's Huber thresholds (crease
  /// edges no component can make would otherwise dominate the loss); 0: no clipping.
  double mlpClip = 2.0;
  /// Also train on the body samples mirrored through x = 0 (left and right swapped), when the
  /// template is mirror symmetric: twice the poses for the MLP at no synthesis cost.
  bool mlpMirror = true;
  /// The MLP's loss. false: the squared error of the head's coefficients, which is the squared
  /// error of RL and RA (the basis is orthonormal). true: the mean squared vertex displacement
  /// the coefficients' error causes through g, linearised at the mean shape's rest pose (a P by P
  /// metric, from 2 P evaluations of g), plus mlpVertexRidge times its mean diagonal, so that
  /// directions g barely shows are still learned a little. Errors that bend a limb at a joint
  /// move every vertex beyond it; errors along a crease move few: the RL / RA loss weighs them
  /// alike, the vertex loss by what they do to the mesh.
  bool mlpVertexLoss = true;
  double mlpVertexRidge = 0.01;
  /// With the vertex loss, the head is chosen in the vertex metric: a PCA basis of mlpHeadPool
  /// RL / RA directions first, then within it the P directions that carry the most vertex
  /// displacement (PCA of the residuals' coefficients in the metric). <= P: the head is the
  /// plain RL / RA PCA basis. Costs 2 mlpHeadPool evaluations of g instead of 2 P.
  int mlpHeadPool = 512;
  /// The theta -> beta MLP (ThetaMlp): the widths of its two hidden ReLU layers (the paper's 400
  /// and 600); empty or holding a 0: no theta MLP.
  std::vector<int> thetaMlpHidden = {400, 600};
  int thetaMlpEpochs = 60;  ///< at most; the best epoch on the validation split is kept
  int thetaMlpBatch = 64;
  double thetaMlpLearningRate = 1e-3;  ///< Adam, decayed by cosine to 5 % over the epochs
  double thetaMlpWeightDecay = 0.1;    ///< decoupled (AdamW); 1e-4 gave 4 % more validation MSE
  double thetaMlpValidation = 0.1;     ///< fraction of each subset held out for early stopping
  /// Also train on the training samples mirrored through x = 0 (joints, expressions and mesh
  /// left and right swapped), when the template is mirror symmetric and theta has the face rig's
  /// expressions (in expressionNames() order). It lowers the validation MSE by about 14 % on the
  /// built-in data but doubles the beta fits, over the time budget: off by default.
  bool thetaMlpMirror = false;
  /// Shape components kept in all (the 10 of the sliders and up to 40 more for projection and
  /// fitting), at most kModelMaxShapeComponents and the number of identities - 1.
  int shapeComponents = kModelMaxShapeComponents;
  /// Where MakeHuman's assets are (assetsDir/makehuman), for the semantic shape map of a model
  /// of the template; empty: defaultAssetsDir(). Models of other meshes get no semantic map.
  std::string assetsDir;
  std::uint64_t seed = 1;
  int threads = 2;
  /// Called as work advances: stage, items done, items in the stage.
  std::function<void(const std::string&, int, int)> progress;
};

/// What one decomposition did.
struct DecompositionReport {
  std::string group, kind;
  int samples = 0, frames = 0, components = 0;
  std::int64_t nonzeros = 0;
  double seconds = 0, secondsPerIteration = 0;
  int iterations = 0;
  /// ||X - W C||_F / ||X||_F over all samples of the subset with least-squares weights.
  double relativeResidual = 0;
  double meanSupport_m = 0;  ///< mean adaptive support radius
};

struct MlpReport {
  int hidden = 0, coefficients = 0, inputs = 0, outputs = 0;
  int epochs = 0, bestEpoch = 0;
  int trainSamples = 0, validationSamples = 0;
  /// Mean squared residual (2 #E entries summed) on the validation split: of the components
  /// alone, after the basis projection of the true residual (the head's floor), and with the MLP.
  double validationResidual = 0, validationProjected = 0, validationWithMlp = 0;
  /// The same in the linearised vertex metric (mean squared vertex displacement, m^2): of the
  /// head's share of the true residual, and of the MLP's error in it.
  double validationVertexHead = 0, validationVertexWithMlp = 0;
  /// The RL / RA pool the head was chosen from (0: none, the head is the RL / RA PCA basis),
  /// and the pool's share of the validation residual in the vertex metric (m^2).
  int headPool = 0;
  double validationVertexPool = 0;
  bool vertexLoss = false;  ///< which loss trained it (TrainOptions::mlpVertexLoss)
  double metricSeconds = 0;  ///< computing the vertex metric
  double seconds = 0;
};

/// Validation figures of the theta MLP on one subset (or all): mean squared error of beta per
/// entry (over the samples and the sum K_g entries), of the MLP and of two baselines.
struct ThetaMlpFigures {
  int samples = 0;
  double mse = 0;      ///< the MLP's prediction
  double mseMean = 0;  ///< predicting the training samples' mean beta
  double mseZero = 0;  ///< predicting beta = 0 (the rest pose)
};

/// Validation body samples the theta MLP's report measures in vertex distances.
inline constexpr int kThetaMlpVertexSamples = 20;

/// Mean vertex distance (mm, after rigid alignment) between the model evaluated at the theta
/// MLP's beta and at the sample's fitted beta (same alpha, MLP correction included), over the
/// first kThetaMlpVertexSamples validation body samples; the largest distance; and the mean
/// distance when the training samples' mean beta is predicted instead.
struct ThetaMlpVertexFigures {
  int samples = 0;
  double meanMm = 0, maxMm = 0, meanMmMeanBeta = 0;
};

struct ThetaMlpReport {
  bool trained = false;
  std::string note;  ///< why no theta MLP was trained; empty when one was
  std::vector<int> hidden;
  int inputs = 0, outputs = 0;
  int epochs = 0, bestEpoch = 0;
  /// Training columns: the training samples, plus their mirror images (mirroredSamples of them).
  int trainSamples = 0, mirroredSamples = 0, validationSamples = 0;
  ThetaMlpFigures validation;                                    ///< all validation samples
  std::array<ThetaMlpFigures, kModelGroups> validationBySubset;  ///< body, face, hand
  ThetaMlpVertexFigures validationBodyVertices;
  double fitSeconds = 0;  ///< RL / RA and the robust beta fit of every sample
  double seconds = 0;     ///< in all
};

struct TrainReport {
  std::vector<double> shapeExplainedVariance;
  std::vector<DecompositionReport> decompositions;  ///< 6, group-major, rl then ra
  MlpReport mlp;
  ThetaMlpReport thetaMlp;
  double rlaSeconds = 0, shapeSeconds = 0, seconds = 0;
};

/// Trains a model on `data` (loadDataset against `topo`), whose meshes share the template's
/// topology. `templateV` is the template (the shape PCA's centre and where geodesics are
/// measured), `skeleton` the joints, parents and regressor stored in the model. Throws Error
/// naming the dataset when it cannot train the asked model (e.g. fewer frames than components).
PanoManModel trainModel(const Dataset& data, const Topology& topo, const Points& templateV,
                        const Skeleton& skeleton, const TrainOptions& options,
                        TrainReport* report = nullptr);

/// Orthonormal basis (min(P, rows, cols) rows) of the leading left singular vectors of R
/// (d by N): the MLP head's basis of the residuals. Exact for few columns, otherwise by a
/// randomised subspace iteration seeded by `seed`.
Eigen::MatrixXf residualBasis(const Eigen::Ref<const Eigen::MatrixXf>& R, int P,
                              std::uint64_t seed);

/// A head chosen in a metric: residuals r ~ basis^T z with z = analysis r.
struct MetricHead {
  Eigen::MatrixXf basis;     ///< P by d
  Eigen::MatrixXf analysis;  ///< P by d; analysis basis^T = I
  Eigen::MatrixXd metric;    ///< P by P: the pool's metric in z's coordinates
};

/// The P-dimensional head that best approximates the residuals in a metric, within a pool:
/// `pool` (P0 by d, orthonormal rows), the residuals' coefficients on it `coefficients` (P0 by
/// N) and the metric on them `metric` (P0 by P0, positive semi-definite). With U^T U = metric
/// plus ridge times its mean diagonal, the head keeps the P leading principal directions W of
/// U c over the N columns: z = W^T U c and c ~ U^-1 W z (the truncated eigendecomposition,
/// optimal in the ridged metric). Throws Error when the ridged metric is not positive definite.
MetricHead metricHead(const Eigen::MatrixXf& pool,
                      const Eigen::Ref<const Eigen::MatrixXf>& coefficients,
                      const Eigen::MatrixXd& metric, double ridge, int P);

/// Replaces the MLP correction of `model` by one trained on `data`'s body subset with `options`
/// (its shape basis and components stay): for trying correction settings without decomposing
/// again. Throws Error as trainModel.
void retrainCorrection(PanoManModel& model, const Dataset& data, const Topology& topo,
                       const TrainOptions& options, TrainReport* report = nullptr);

/// Replaces the face components of `model` (both kinds) by ones decomposed from `data`'s face
/// subset with `options` (the face group's count, radii, frames; faceSupportBelowNeck_m), the
/// body and hand components, shape space and MLP correction staying: for face experiments
/// without a full build. The theta -> beta MLP, whose face outputs no longer mean the same
/// components, is removed. Throws Error as trainModel.
void retrainFace(PanoManModel& model, const Dataset& data, const Topology& topo,
                 const Skeleton& skeleton, const TrainOptions& options,
                 TrainReport* report = nullptr);

/// Replaces the theta -> beta MLP of `model` by one trained on every subset of `data` with
/// `options` (everything else stays): the robust beta fit of each sample against the model's
/// components is the target, alpha of its identity's rest and its theta label the input. Throws
/// Error naming the dataset if its mesh is not the model's, a subset has no theta.npy, the theta
/// columns do not fit the model's joints, or options.thetaMlpHidden asks for no MLP.
void retrainThetaMlp(PanoManModel& model, const Dataset& data, const Topology& topo,
                     const TrainOptions& options, TrainReport* report = nullptr);

/// The checks of retrainThetaMlp, without training (fast: counts and shapes only).
void checkThetaMlpTrainable(const PanoManModel& model, const Dataset& data, const Topology& topo,
                            const TrainOptions& options);

/// Throws Error naming data.dir if `options` asks for what `data` cannot give (a group with fewer
/// samples than components, too few body samples to validate the MLP, bad option values).
void checkTrainable(const Dataset& data, const TrainOptions& options);

/// `count` sample indices evenly spaced over [0, n), ascending: row i is floor(i n / count); all
/// n indices when count <= 0 or count >= n. How a group's decomposition frames are chosen.
std::vector<int> evenlySpaced(int n, int count);

/// RL and RA (rows.size() by #E) of the samples `rows` (indices in [0, s.samples)) of a subset
/// against their own identity's rest shape (Eq. 1), on `threads` threads, reporting
/// progress("<subset> rla", done, rows.size()) if given. The chosen samples' vertices are copied
/// first (rows.size() #V 3 floats).
void subsetRla(const DatasetSubset& s, const Topology& topo, const std::vector<int>& rows,
               int threads, const std::function<void(const std::string&, int, int)>& progress,
               Eigen::MatrixXd& RL, Eigen::MatrixXd& RA);

/// The SPLOC settings trainModel uses for `group` (a ModelGroup): that group's support radii
/// and component count, and the options' iterations, sparsity and threads; no progress callback.
SplocOptions groupSplocOptions(const TrainOptions& options, int group);

/// Options sized for the --quick dataset (tests): small counts, few iterations, a small MLP.
TrainOptions quickTrainOptions();

/// JSON of a report (for build-model's summary and meta files); "theta_mlp" holds
/// ThetaMlpReport, with "validation" and "validation_by_subset" {"samples", "mse", "mse_mean",
/// "mse_zero"} (ThetaMlpFigures) and "validation_body_vertices" {"samples", "mean_mm", "max_mm",
/// "mean_mm_mean_beta"} (ThetaMlpVertexFigures).
nlohmann::json toJson(const TrainReport& report);

}  // namespace panoman
