#include "core/train.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "core/beta_fit.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/rla.h"
#include "core/shape_pca.h"
#include "core/skeleton.h"
#include "core/sploc.h"

// Single-precision matrix product of the system BLAS (OpenBLAS on Debian, multithreaded), for
// the MLP training and the residual PCA, whose products dominate the training time.
extern "C" void sgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const float* alpha, const float* a, const int* lda,
                       const float* b, const int* ldb, const float* beta, float* c,
                       const int* ldc);

namespace panoman {

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::MatrixXf;
using Eigen::VectorXd;
using Eigen::VectorXf;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// C = alpha op(A) op(B) + beta C on column-major matrices; C must have its final size.
void gemm(bool ta, bool tb, float alpha, const MatrixXf& A, const MatrixXf& B, float beta,
          MatrixXf& C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const int k = static_cast<int>(ta ? A.rows() : A.cols());
  const int lda = static_cast<int>(std::max<Index>(1, A.rows()));
  const int ldb = static_cast<int>(std::max<Index>(1, B.rows()));
  const int ldc = static_cast<int>(std::max<Index>(1, C.rows()));
  if (m == 0 || n == 0) return;
  const char a = ta ? 'T' : 'N', b = tb ? 'T' : 'N';
  sgemm_(&a, &b, &m, &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc);
}

/// X -= W C^T for sparse C (E by K), touching only C's non-zeros.
void subtractComponents(MatrixXd& X, const MatrixXd& W, const Eigen::SparseMatrix<double>& C) {
  for (int k = 0; k < C.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, k); it; ++it)
      X.col(it.row()) -= it.value() * W.col(k);
}

std::string isoDateNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

/// Orthonormal basis (P rows) of the principal directions of the columns of R (d by N, already
/// centred), through the N by N Gram matrix.
MatrixXf residualBasis(const MatrixXf& R, int P) {
  const Index N = R.cols();
  MatrixXf G(N, N);
  gemm(true, false, 1.0f, R, R, 0.0f, G);
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(G.cast<double>());
  const Index p = std::min<Index>(P, N);
  MatrixXf U(N, p);
  for (Index i = 0; i < p; ++i) U.col(i) = eig.eigenvectors().col(N - 1 - i).cast<float>();
  MatrixXf B(p, R.rows());  // B = U^T R^T, rows then normalised
  MatrixXf Bt(R.rows(), p);
  gemm(false, false, 1.0f, R, U, 0.0f, Bt);
  B = Bt.transpose();
  for (Index i = 0; i < p; ++i) {
    const float n = B.row(i).norm();
    if (n > 0) B.row(i) /= n;
  }
  return B;
}

/// Adam state of one parameter array.
struct AdamSlot {
  MatrixXf m, v;
  void init(Index r, Index c) {
    m = MatrixXf::Zero(r, c);
    v = MatrixXf::Zero(r, c);
  }
  void step(MatrixXf& w, const MatrixXf& g, float lr, float decay, int t) {
    constexpr float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g.cwiseProduct(g);
    const float c1 = 1 - std::pow(b1, static_cast<float>(t));
    const float c2 = 1 - std::pow(b2, static_cast<float>(t));
    w.array() -= lr * ((m.array() / c1) / ((v.array() / c2).sqrt() + eps) + decay * w.array());
  }
};

/// One hidden ReLU layer, trained in float with Adam on (inputs, targets) columns.
struct Mlp {
  MatrixXf w1, b1, w2, b2;  // b as one-column matrices

  void forward(const MatrixXf& X, MatrixXf& Z1, MatrixXf& A1, MatrixXf& Y) const {
    Z1.resize(w1.rows(), X.cols());
    gemm(false, false, 1.0f, w1, X, 0.0f, Z1);
    Z1.colwise() += b1.col(0);
    A1 = Z1.cwiseMax(0.0f);
    Y.resize(w2.rows(), X.cols());
    gemm(false, false, 1.0f, w2, A1, 0.0f, Y);
    Y.colwise() += b2.col(0);
  }
};

/// Mean over columns of the squared error of the MLP on (X, T).
double meanSquaredError(const Mlp& net, const MatrixXf& X, const MatrixXf& T) {
  if (X.cols() == 0) return 0;
  MatrixXf Z1, A1, Y;
  double sum = 0;
  constexpr Index kChunk = 512;
  for (Index c = 0; c < X.cols(); c += kChunk) {
    const Index len = std::min(kChunk, X.cols() - c);
    net.forward(X.middleCols(c, len), Z1, A1, Y);
    sum += (Y - T.middleCols(c, len)).squaredNorm();
  }
  return sum / static_cast<double>(X.cols());
}

struct MlpFit {
  Mlp net;
  int epochs = 0, bestEpoch = 0;
  double bestValidation = 0;
};

/// Trains on (X, T) columns, keeps the epoch with the lowest validation error.
MlpFit trainMlp(const MatrixXf& X, const MatrixXf& T, const MatrixXf& Xv, const MatrixXf& Tv,
                const TrainOptions& o) {
  std::mt19937_64 rng(o.seed * 7919 + 17);
  const Index D = X.rows(), P = T.rows(), H = o.mlpHidden, N = X.cols();
  MlpFit fit;
  Mlp& net = fit.net;
  std::normal_distribution<float> normal(0.0f, 1.0f);
  net.w1 = MatrixXf(H, D).unaryExpr([&](float) {
    return normal(rng) * std::sqrt(2.0f / static_cast<float>(D));
  });
  net.b1 = MatrixXf::Zero(H, 1);
  net.w2 = MatrixXf(P, H).unaryExpr([&](float) {
    return normal(rng) * 0.5f * std::sqrt(1.0f / static_cast<float>(H));
  });
  net.b2 = MatrixXf::Zero(P, 1);
  AdamSlot s1, sb1, s2, sb2;
  s1.init(H, D);
  sb1.init(H, 1);
  s2.init(P, H);
  sb2.init(P, 1);

  Mlp best = net;
  fit.bestValidation = meanSquaredError(net, Xv, Tv);
  std::vector<Index> order(static_cast<std::size_t>(N));
  std::iota(order.begin(), order.end(), 0);
  const Index B = std::max(1, o.mlpBatch);
  MatrixXf Xb, Tb, Z1, A1, Y, dY, dW2(P, H), dA1(H, B), dW1(H, D);
  int t = 0;
  for (int epoch = 0; epoch < o.mlpEpochs; ++epoch) {
    const double phase = static_cast<double>(epoch) / std::max(1, o.mlpEpochs);
    const auto lr = static_cast<float>(o.mlpLearningRate *
                                       (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * phase))));
    std::shuffle(order.begin(), order.end(), rng);
    for (Index start = 0; start < N; start += B) {
      const Index len = std::min(B, N - start);
      Xb.resize(D, len);
      Tb.resize(P, len);
      for (Index j = 0; j < len; ++j) {
        Xb.col(j) = X.col(order[static_cast<std::size_t>(start + j)]);
        Tb.col(j) = T.col(order[static_cast<std::size_t>(start + j)]);
      }
      net.forward(Xb, Z1, A1, Y);
      dY = (2.0f / static_cast<float>(len)) * (Y - Tb);
      dW2.resize(P, H);
      gemm(false, true, 1.0f, dY, A1, 0.0f, dW2);
      const MatrixXf db2 = dY.rowwise().sum();
      dA1.resize(H, len);
      gemm(true, false, 1.0f, net.w2, dY, 0.0f, dA1);
      dA1.array() *= (Z1.array() > 0.0f).cast<float>();
      dW1.resize(H, D);
      gemm(false, true, 1.0f, dA1, Xb, 0.0f, dW1);
      const MatrixXf db1 = dA1.rowwise().sum();
      ++t;
      const auto wd = static_cast<float>(o.mlpWeightDecay);
      s1.step(net.w1, dW1, lr, wd, t);
      sb1.step(net.b1, db1, lr, 0.0f, t);
      s2.step(net.w2, dW2, lr, wd, t);
      sb2.step(net.b2, db2, lr, 0.0f, t);
    }
    fit.epochs = epoch + 1;
    const double v = meanSquaredError(net, Xv, Tv);
    if (v < fit.bestValidation) {
      fit.bestValidation = v;
      fit.bestEpoch = epoch + 1;
      best = net;
    }
    if (o.progress) o.progress("mlp", epoch + 1, o.mlpEpochs);
  }
  net = best;
  return fit;
}

/// RL and RA (samples by #E) of every sample of a subset against its identity's rest shape.
/// The mesh mirrored through x = 0 with left and right swapped: vertex v takes the reflected
/// position of its partner map[v], so the triangles stay the same and keep their orientation.
Points mirrored(const Points& V, const std::vector<int>& map) {
  Points M(V.rows(), 3);
  for (Index v = 0; v < V.rows(); ++v) {
    M.row(v) = V.row(map[static_cast<std::size_t>(v)]);
    M(v, 0) = -M(v, 0);
  }
  return M;
}

/// RL and RA of a subset's samples against their identity's rest, written into rows
/// [first, first + samples) of RL and RA (already sized); with a mirror map, of the mirrored
/// samples against the mirrored rest.
void subsetRlaInto(const DatasetSubset& s, const Topology& topo, int nv, const TrainOptions& o,
                   const std::vector<int>& mirror, Index first, MatrixXd& RL, MatrixXd& RA) {
  const std::string stage = s.name + (mirror.empty() ? " rla" : " mirrored");
  parallelFor(s.samples, o.threads, stage, o.progress, [&](int i) {
    const Rla r = mirror.empty()
                      ? computeRla(topo, s.restOf(i, nv), s.sample(i, nv))
                      : computeRla(topo, mirrored(s.restOf(i, nv), mirror),
                                   mirrored(s.sample(i, nv), mirror));
    RL.row(first + i) = r.rl.transpose();
    RA.row(first + i) = r.ra.transpose();
  });
}

void subsetRla(const DatasetSubset& s, const Topology& topo, int nv, const TrainOptions& o,
               MatrixXd& RL, MatrixXd& RA) {
  const Index E = topo.numEdges();
  RL.resize(s.samples, E);
  RA.resize(s.samples, E);
  subsetRlaInto(s, topo, nv, o, {}, 0, RL, RA);
}

/// The body subset's RL / RA for the MLP: the samples, then (when the template is mirror
/// symmetric and options.mlpMirror is set) the same samples mirrored, a second set of valid poses
/// for free. Returns the number of original samples.
int bodyRlaForMlp(const DatasetSubset& s, const Topology& topo, const Points& templateV,
                  const TrainOptions& o, MatrixXd (&X)[kModelKinds]) {
  std::vector<int> map;
  if (o.mlpMirror) {
    try {
      map = mirrorMap(templateV);
    } catch (const Error&) {
      map.clear();  // not symmetric: no mirrored samples
    }
  }
  const Index rows = static_cast<Index>(s.samples) * (map.empty() ? 1 : 2);
  for (auto& x : X) x.resize(rows, topo.numEdges());
  subsetRlaInto(s, topo, topo.numVertices(), o, {}, 0, X[kKindRl], X[kKindRa]);
  if (!map.empty())
    subsetRlaInto(s, topo, topo.numVertices(), o, map, s.samples, X[kKindRl], X[kKindRa]);
  return s.samples;
}

/// Trains the MLP correction of `m` (components already in place) on the body subset's RL / RA
/// (samples by #E each); bodyRla is released on the way.
void trainCorrection(PanoManModel& m, MatrixXd (&bodyRla)[kModelKinds], int originals,
                     const TrainOptions& o, MlpReport& mr) {
  // The MLP correction on the body residuals. Each body sample's beta is fitted as evaluation
  // and posing fit it (robust fit on all groups' components, core/beta_fit.h); its residual is
  // what the components miss, clipped to the Huber thresholds so that creases no component can
  // represent do not dominate the loss. The output head is an uncentred PCA basis of the
  // residuals, and the last bias is shifted so that R(0) = 0: the rest pose stays exact.
  m.mlp.basisMean = VectorXd::Zero(2 * static_cast<Index>(m.numEdges()));
  if (o.mlpHidden > 0) {
    const auto t = Clock::now();
    const int N = originals;
    const bool withMirror = bodyRla[kKindRl].rows() == 2 * static_cast<Index>(N);
    const Index E = m.numEdges();
    const Index K = m.numComponents(kKindRl, kGroupBody);
    const BetaFitter fitRl(m, kKindRl), fitRa(m, kKindRa);
    const double inf = std::numeric_limits<double>::infinity();
    const double clipRl = o.mlpClip > 0 ? o.mlpClip * kHuberRl : inf;
    const double clipRa = o.mlpClip > 0 ? o.mlpClip * kHuberRa : inf;
    std::vector<int> order(static_cast<std::size_t>(N));
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng(o.seed);
    std::shuffle(order.begin(), order.end(), rng);
    const int nVal = static_cast<int>(std::lround(o.mlpValidation * N));
    const int nTrain = N - nVal;
    // Columns: training samples, their mirror images (never those of validation samples),
    // rest-pose samples (x = 0, residual 0), then the validation samples.
    const int nMirror = withMirror ? nTrain : 0;
    const int nRest = std::max(1, (nTrain + nMirror) / 30);
    const int cols = nTrain + nMirror + nRest + nVal;
    MatrixXf Xin = MatrixXf::Zero(2 * K, cols), R = MatrixXf::Zero(2 * E, cols);
    parallelFor(N + nMirror, o.threads, "mlp data", o.progress, [&](int j) {
      // j < nTrain: training sample j; then validation; then the mirrored training samples.
      const bool mirror = j >= N;
      const int k = mirror ? j - N : j;
      const int i = order[static_cast<std::size_t>(k)] + (mirror ? N : 0);
      const int col = mirror ? nTrain + k : (k < nTrain ? k : k + nMirror + nRest);
      ModelParams p = neutralParams(m);
      const VectorXd rl = bodyRla[kKindRl].row(i).transpose();
      const VectorXd ra = bodyRla[kKindRa].row(i).transpose();
      fitRl.fit(rl, p, true);
      fitRa.fit(ra, p, true);
      Xin.col(col).head(K) = p.beta[kKindRl][kGroupBody].cast<float>();
      Xin.col(col).tail(K) = p.beta[kKindRa][kGroupBody].cast<float>();
      R.col(col).head(E) = (rl - fitRl.blend(p)).cwiseMax(-clipRl).cwiseMin(clipRl).cast<float>();
      R.col(col).tail(E) = (ra - fitRa.blend(p)).cwiseMax(-clipRa).cwiseMin(clipRa).cast<float>();
    });
    for (auto& x : bodyRla) x.resize(0, 0);
    Xin = Xin.cwiseMax(static_cast<float>(-kMlpInputLimit))
              .cwiseMin(static_cast<float>(kMlpInputLimit));
    const int fitCols = nTrain + nMirror + nRest;
    if (o.progress) o.progress("mlp basis", 0, 1);
    const MatrixXf basis = residualBasis(R.leftCols(fitCols), o.mlpCoefficients);
    if (o.progress) o.progress("mlp basis", 1, 1);
    const Index P = basis.rows();
    MatrixXf C(P, cols);
    gemm(false, false, 1.0f, basis, R, 0.0f, C);
    // Validation floors: the residual alone, and what is left after projecting on the basis.
    double resid = 0, floor = 0;
    for (Index j = fitCols; j < cols; ++j) {
      resid += R.col(j).squaredNorm();
      floor += R.col(j).squaredNorm() - C.col(j).squaredNorm();
    }
    R.resize(0, 0);
    // Targets scaled to unit RMS for the optimiser; the scale goes back into the last layer.
    const double rms = std::sqrt(C.leftCols(fitCols).squaredNorm() /
                                 static_cast<double>(std::max<Index>(1, P * fitCols)));
    const float scale = rms > 0 ? static_cast<float>(rms) : 1.0f;
    const MatrixXf T = C / scale;
    const MlpFit fit = trainMlp(Xin.leftCols(fitCols), T.leftCols(fitCols), Xin.rightCols(nVal),
                                T.rightCols(nVal), o);
    ModelMlp& mlp = m.mlp;
    mlp.w1 = fit.net.w1.cast<double>();
    mlp.b1 = fit.net.b1.col(0).cast<double>();
    mlp.w2 = (scale * fit.net.w2).cast<double>();
    mlp.b2 = (scale * fit.net.b2.col(0)).cast<double>();
    mlp.basis = basis.cast<double>();
    // R(0) = 0 exactly: remove the coefficients the network gives at x = 0.
    mlp.b2 = -mlp.w2 * mlp.b1.cwiseMax(0.0);

    mr.hidden = o.mlpHidden;
    mr.coefficients = static_cast<int>(P);
    mr.inputs = static_cast<int>(2 * K);
    mr.outputs = static_cast<int>(2 * E);
    mr.epochs = fit.epochs;
    mr.bestEpoch = fit.bestEpoch;
    mr.trainSamples = fitCols;
    mr.validationSamples = nVal;
    const double nv_ = std::max(1, nVal);
    mr.validationResidual = resid / nv_;
    mr.validationProjected = std::max(0.0, floor) / nv_;
    mr.validationWithMlp = mr.validationProjected + fit.bestValidation * scale * scale;
    mr.seconds = secondsSince(t);
  } else {
    clearMlp(m);
  }

}

}  // namespace

TrainOptions quickTrainOptions() {
  TrainOptions o;
  o.groups = {GroupTrainOptions{12, 0.05, 0.6, 0}, GroupTrainOptions{8, 0.01, 0.12, 0},
              GroupTrainOptions{8, 0.01, 0.08, 0}};
  o.splocIterations = 3;
  o.mlpHidden = 32;
  o.mlpCoefficients = 8;
  o.mlpEpochs = 20;
  o.mlpBatch = 8;
  return o;
}

void checkTrainable(const Dataset& data, const TrainOptions& o) {
  for (int g = 0; g < kModelGroups; ++g) {
    const auto& go = o.groups[static_cast<std::size_t>(g)];
    const auto& s = data.subsets[static_cast<std::size_t>(g)];
    if (go.components < 1)
      throw Error(data.dir + ": " + s.name + " needs at least 1 component");
    const int frames = go.maxFrames > 0 ? std::min(go.maxFrames, s.samples) : s.samples;
    if (frames < go.components)
      throw Error(data.dir + "/" + s.name + ": " + std::to_string(s.samples) +
                  " samples are too few for " + std::to_string(go.components) +
                  " components (need at least as many frames as components)");
    if (!(go.minSupport_m > 0 && go.maxSupport_m >= go.minSupport_m))
      throw Error(data.dir + ": " + s.name + " support radii must satisfy 0 < min <= max");
  }
  if (o.mlpHidden < 0 || o.mlpEpochs < 0 || o.mlpBatch < 1 || !(o.mlpLearningRate > 0))
    throw Error("training: MLP options out of range");
  if (o.mlpHidden > 0) {
    if (o.mlpCoefficients < 1) throw Error("training: the MLP needs at least 1 coefficient");
    const int body = data.subsets[0].samples;
    const int val = static_cast<int>(std::lround(o.mlpValidation * body));
    if (val < 1 || body - val < 2)
      throw Error(data.dir + "/body: " + std::to_string(body) +
                  " samples are too few to train and validate the MLP");
  }
  if (data.identities < 2) throw Error(data.dir + "/shape: the shape PCA needs 2 identities");
}

PanoManModel trainModel(const Dataset& data, const Topology& topo, const Points& templateV,
                        const Skeleton& skeleton, const TrainOptions& o, TrainReport* report) {
  const auto start = Clock::now();
  checkTrainable(data, o);
  if (templateV.rows() != topo.numVertices() || data.numVertices != topo.numVertices())
    throw Error(data.dir + ": the dataset, template and topology differ in vertex count");
  TrainReport rep;
  const int nv = topo.numVertices();
  const Index E = topo.numEdges();

  PanoManModel m;
  m.faces = topo.faces();
  m.edges = topo.edges();

  // Shape PCA (Eq. 2) about the template.
  {
    const auto t = Clock::now();
    std::vector<Points> shapes;
    for (int i = 0; i < data.identities; ++i) shapes.push_back(data.identityRest(i));
    const int k = std::min(kModelShapeComponents, data.identities - 1);
    const ShapePca pca = computeShapePcaAbout(shapes, templateV, k);
    m.shapeMean = templateV;
    m.shapeBasis = MatrixXd::Zero(kModelShapeComponents, 3 * nv);
    m.shapeBasis.topRows(k) = pca.basis;
    for (int i = 0; i < k; ++i) rep.shapeExplainedVariance.push_back(pca.explainedVariance[i]);
    rep.shapeSeconds = secondsSince(t);
  }

  const EdgeGeodesicDistance distance(topo, templateV);
  MatrixXd bodyRla[kModelKinds];
  for (int g = 0; g < kModelGroups; ++g) {
    const auto& go = o.groups[static_cast<std::size_t>(g)];
    const DatasetSubset& s = data.subsets[static_cast<std::size_t>(g)];
    MatrixXd X[kModelKinds];
    {
      const auto t = Clock::now();
      subsetRla(s, topo, nv, o, X[kKindRl], X[kKindRa]);
      rep.rlaSeconds += secondsSince(t);
    }
    for (int k = 0; k < kModelKinds; ++k) {
      const std::string stage = std::string(kModelGroupNames[g]) + " " + kModelKindNames[k];
      const std::vector<int> rows = evenlySpaced(s.samples, go.maxFrames);
      MatrixXd Xs(static_cast<Index>(rows.size()), E);
      for (std::size_t r = 0; r < rows.size(); ++r) Xs.row(static_cast<Index>(r)) = X[k].row(rows[r]);
      SplocOptions so = groupSplocOptions(o, g);
      if (o.progress)
        so.progress = [&](int it, double) { o.progress(stage, it + 1, o.splocIterations); };
      if (o.progress) o.progress(stage, 0, o.splocIterations);
      SplocResult res = computeSplocs(Xs, distance, so);
      Xs.resize(0, 0);

      const double norm = X[k].norm();
      const MatrixXd W = splocWeights(res.components, X[k]);
      MatrixXd& R = X[k];  // becomes the residual
      subtractComponents(R, W, res.components);

      DecompositionReport d;
      d.group = kModelGroupNames[g];
      d.kind = kModelKindNames[k];
      d.samples = s.samples;
      d.frames = static_cast<int>(rows.size());
      d.components = go.components;
      d.nonzeros = res.components.nonZeros();
      d.seconds = res.seconds;
      d.secondsPerIteration = res.secondsPerIteration;
      d.iterations = o.splocIterations;
      d.relativeResidual = norm > 0 ? R.norm() / norm : 0.0;
      d.meanSupport_m = std::accumulate(res.support_m.begin(), res.support_m.end(), 0.0) /
                        static_cast<double>(res.support_m.size());
      rep.decompositions.push_back(d);

      ModelComponents& mc = m.components[static_cast<std::size_t>(k)][static_cast<std::size_t>(g)];
      mc.mean = VectorXd::Zero(E);
      mc.comp = std::move(res.components);

    }
  }

  int originals = 0;
  if (o.mlpHidden > 0) {
    const auto t = Clock::now();
    originals = bodyRlaForMlp(data.subsets[kGroupBody], topo, templateV, o, bodyRla);
    rep.rlaSeconds += secondsSince(t);
  }
  trainCorrection(m, bodyRla, originals, o, rep.mlp);

  m.jointNames = skeleton.names;
  m.jointParents = skeleton.parents;
  m.jointRegressor = Eigen::SparseMatrix<double>(skeleton.regressor);
  m.jointRegressor.makeCompressed();
  {
    std::string counts;
    for (int g = 0; g < kModelGroups; ++g)
      counts += std::string(g ? ", " : "") + std::to_string(data.subsets[static_cast<std::size_t>(g)].samples) +
                " " + kModelGroupNames[g];
    m.trainingData = data.dir + ": " + std::to_string(data.identities) + " identities; " + counts +
                     " samples";
  }
  m.date = isoDateNow();
  rep.seconds = secondsSince(start);
  if (report) *report = std::move(rep);
  return m;
}

void retrainCorrection(PanoManModel& m, const Dataset& data, const Topology& topo,
                       const TrainOptions& o, TrainReport* report) {
  const auto start = Clock::now();
  TrainOptions check = o;
  for (auto& g : check.groups) g.components = 1;  // the model's components stay
  checkTrainable(data, check);
  if (m.numVertices() != topo.numVertices() || m.numEdges() != topo.numEdges())
    throw Error(data.dir + ": the model's mesh differs from the dataset's topology");
  TrainReport rep;
  MatrixXd bodyRla[kModelKinds];
  const int originals = bodyRlaForMlp(data.subsets[kGroupBody], topo, m.shapeMean, o, bodyRla);
  rep.rlaSeconds = secondsSince(start);
  trainCorrection(m, bodyRla, originals, o, rep.mlp);
  m.date = isoDateNow();
  rep.seconds = secondsSince(start);
  if (report) *report = std::move(rep);
}

nlohmann::json toJson(const TrainReport& r) {
  nlohmann::json d = nlohmann::json::array();
  for (const auto& x : r.decompositions)
    d.push_back({{"group", x.group},
                 {"kind", x.kind},
                 {"samples", x.samples},
                 {"frames", x.frames},
                 {"components", x.components},
                 {"nonzeros", x.nonzeros},
                 {"seconds", x.seconds},
                 {"seconds_per_iteration", x.secondsPerIteration},
                 {"iterations", x.iterations},
                 {"relative_residual", x.relativeResidual},
                 {"mean_support_m", x.meanSupport_m}});
  const MlpReport& m = r.mlp;
  return {{"shape_explained_variance", r.shapeExplainedVariance},
          {"decompositions", d},
          {"mlp",
           {{"hidden", m.hidden},
            {"coefficients", m.coefficients},
            {"inputs", m.inputs},
            {"outputs", m.outputs},
            {"epochs", m.epochs},
            {"best_epoch", m.bestEpoch},
            {"train_samples", m.trainSamples},
            {"validation_samples", m.validationSamples},
            {"validation_residual", m.validationResidual},
            {"validation_projected", m.validationProjected},
            {"validation_with_mlp", m.validationWithMlp},
            {"seconds", m.seconds}}},
          {"rla_seconds", r.rlaSeconds},
          {"shape_seconds", r.shapeSeconds},
          {"seconds", r.seconds}};
}

std::vector<int> evenlySpaced(int n, int count) {
  std::vector<int> rows;
  if (count <= 0 || count >= n) {
    rows.resize(static_cast<std::size_t>(n));
    std::iota(rows.begin(), rows.end(), 0);
    return rows;
  }
  for (int i = 0; i < count; ++i)
    rows.push_back(static_cast<int>((static_cast<std::int64_t>(i) * n) / count));
  return rows;
}

void subsetRla(const DatasetSubset& s, const Topology& topo, const std::vector<int>& rows,
               int threads, const std::function<void(const std::string&, int, int)>& progress,
               MatrixXd& RL, MatrixXd& RA) {
  // The chosen samples as a subset of their own: their vertices copied, the rest shapes kept.
  const std::size_t per = static_cast<std::size_t>(topo.numVertices()) * 3;
  DatasetSubset chosen;
  chosen.name = s.name;
  chosen.samples = static_cast<int>(rows.size());
  chosen.identities = s.identities;
  chosen.rest = s.rest;
  chosen.vertices.reserve(rows.size() * per);
  for (const int row : rows) {
    const auto first =
        s.vertices.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(row) * per);
    chosen.vertices.insert(chosen.vertices.end(), first, first + static_cast<std::ptrdiff_t>(per));
    chosen.identity.push_back(s.identity[static_cast<std::size_t>(row)]);
  }
  TrainOptions o;
  o.threads = threads;
  o.progress = progress;
  subsetRla(chosen, topo, topo.numVertices(), o, RL, RA);
}

SplocOptions groupSplocOptions(const TrainOptions& o, int group) {
  const GroupTrainOptions& go = o.groups[static_cast<std::size_t>(group)];
  SplocOptions so;
  so.components = go.components;
  so.iterations = o.splocIterations;
  so.sparsity = o.sparsity;
  so.minSupport_m = go.minSupport_m;
  so.maxSupport_m = go.maxSupport_m;
  so.threads = o.threads;
  return so;
}

}  // namespace panoman
