#include "core/model/train.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <tuple>

#include "core/base/error.h"
#include "core/base/parallel.h"
#include "core/geometry/reconstruct.h"
#include "core/geometry/rla.h"
#include "core/io/makehuman_assets.h"
#include "core/model/beta_fit.h"
#include "core/model/model_eval.h"
#include "core/model/shape_pca.h"
#include "core/model/shape_semantic.h"
#include "core/model/sploc.h"
#include "core/model/theta_mlp.h"
#include "core/rig/face_rig.h"
#include "core/rig/face_units.h"
#include "core/rig/skeleton.h"
#include "core/rig/template_rig.h"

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
/// A and B may be column blocks of larger matrices (no copy).
using ConstMatRef = Eigen::Ref<const MatrixXf>;
void gemm(bool ta, bool tb, float alpha, const ConstMatRef& A, const ConstMatRef& B, float beta,
          MatrixXf& C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const int k = static_cast<int>(ta ? A.rows() : A.cols());
  const int lda = static_cast<int>(std::max<Index>(1, A.outerStride()));
  const int ldb = static_cast<int>(std::max<Index>(1, B.outerStride()));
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

/// Orthonormalises the columns of Y in place: Cholesky QR in double, twice (stable while the
/// columns are far from dependent, as they are between the products of a subspace iteration);
/// Householder QR when the Gram matrix is singular.
void orthonormalise(MatrixXf& Y) {
  for (int pass = 0; pass < 2; ++pass) {
    const MatrixXd Yd = Y.cast<double>();
    const MatrixXd G = Yd.transpose() * Yd;
    const Eigen::LLT<MatrixXd> llt(G);
    if (llt.info() != Eigen::Success) {
      const Eigen::HouseholderQR<MatrixXd> qr(Yd);
      Y = (qr.householderQ() * MatrixXd::Identity(Y.rows(), Y.cols())).cast<float>();
      return;
    }
    // Y = Q L^T, so Q = Y L^-T.
    Y = llt.matrixL().solve(Yd.transpose()).transpose().cast<float>();
  }
}

}  // namespace

/// Orthonormal basis (P rows) of the principal directions of the columns of R (d by N, already
/// centred): the leading left singular vectors. For few columns through the N by N Gram
/// matrix; otherwise by a randomised subspace iteration (Halko, Martinsson & Tropp 2011,
/// Alg. 4.4: P + 32 random directions, three power iterations), which needs eight products with
/// R instead of the Gram matrix and its full eigendecomposition (minutes for 6000 columns).
MatrixXf residualBasis(const Eigen::Ref<const MatrixXf>& R, int P, std::uint64_t seed) {
  const Index N = R.cols(), d = R.rows();
  const Index p = std::min<Index>({P, N, d});
  constexpr Index kOversample = 32;
  constexpr int kPowerIterations = 3;
  const Index k = p + kOversample;
  MatrixXf B(p, d);
  if (N <= 2 * k || d <= 2 * k) {
    MatrixXf G(N, N);
    gemm(true, false, 1.0f, R, R, 0.0f, G);
    const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(G.cast<double>());
    MatrixXf U(N, p);
    for (Index i = 0; i < p; ++i) U.col(i) = eig.eigenvectors().col(N - 1 - i).cast<float>();
    MatrixXf Bt(d, p);  // B = U^T R^T, rows then normalised
    gemm(false, false, 1.0f, R, U, 0.0f, Bt);
    B = Bt.transpose();
  } else {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    const MatrixXf omega = MatrixXf(N, k).unaryExpr([&](float) { return normal(rng); });
    MatrixXf Y(d, k), Z(N, k);
    gemm(false, false, 1.0f, R, omega, 0.0f, Y);
    orthonormalise(Y);
    for (int q = 0; q < kPowerIterations; ++q) {
      gemm(true, false, 1.0f, R, Y, 0.0f, Z);
      orthonormalise(Z);
      gemm(false, false, 1.0f, R, Z, 0.0f, Y);
      orthonormalise(Y);
    }
    // R ~ Y (Y^T R): the leading left singular vectors of Y^T R (k by N), through its k by k
    // Gram matrix, mapped back by Y.
    gemm(true, false, 1.0f, R, Y, 0.0f, Z);  // Z = R^T Y = (Y^T R)^T
    const MatrixXd Zd = Z.cast<double>();
    const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(Zd.transpose() * Zd);
    MatrixXf W(k, p);
    for (Index i = 0; i < p; ++i) W.col(i) = eig.eigenvectors().col(k - 1 - i).cast<float>();
    MatrixXf Bt(d, p);
    gemm(false, false, 1.0f, Y, W, 0.0f, Bt);
    B = Bt.transpose();
  }
  for (Index i = 0; i < p; ++i) {
    const float n = B.row(i).norm();
    if (n > 0) B.row(i) /= n;
  }
  return B;
}

MetricHead metricHead(const MatrixXf& pool, const Eigen::Ref<const MatrixXf>& coefficients,
                      const MatrixXd& metric,
                      double ridge, int P) {
  const Index P0 = pool.rows();
  MatrixXd Mr = metric;
  Mr.diagonal().array() += ridge * metric.diagonal().mean();
  const Eigen::LLT<MatrixXd> llt(Mr);
  if (llt.info() != Eigen::Success)
    throw Error("training: the MLP's vertex metric is not positive definite");
  const MatrixXd U = llt.matrixU();
  const MatrixXd Y = U * coefficients.cast<double>();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(Y * Y.transpose());
  const Index keep = std::min<Index>(std::max(P, 0), P0);
  const MatrixXd W = eig.eigenvectors().rightCols(keep).rowwise().reverse();  // leading first
  const MatrixXd T = U.triangularView<Eigen::Upper>().solve(W);                // c = T z
  const MatrixXd G = U.transpose() * W;                                        // z = G^T c
  MetricHead h;
  h.basis.resize(keep, pool.cols());
  h.analysis.resize(keep, pool.cols());
  gemm(true, false, 1.0f, T.cast<float>(), pool, 0.0f, h.basis);
  gemm(true, false, 1.0f, G.cast<float>(), pool, 0.0f, h.analysis);
  h.metric = T.transpose() * metric * T;
  return h;
}

namespace {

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

/// ReLU layers and a linear output layer, trained in float with Adam on (inputs, targets)
/// columns: layer l maps its input by w[l] (out by in) and b[l] (out by 1, a one-column matrix);
/// every layer but the last is followed by a ReLU.
struct Mlp {
  std::vector<MatrixXf> w, b;

  /// Z[l] and A[l]: pre-activations and activations of hidden layer l; Y: the output.
  void forward(const MatrixXf& X, std::vector<MatrixXf>& Z, std::vector<MatrixXf>& A,
               MatrixXf& Y) const {
    const std::size_t hidden = w.size() - 1;
    Z.resize(hidden);
    A.resize(hidden);
    const MatrixXf* in = &X;
    for (std::size_t l = 0; l < hidden; ++l) {
      Z[l].resize(w[l].rows(), X.cols());
      gemm(false, false, 1.0f, w[l], *in, 0.0f, Z[l]);
      Z[l].colwise() += b[l].col(0);
      A[l] = Z[l].cwiseMax(0.0f);
      in = &A[l];
    }
    Y.resize(w[hidden].rows(), X.cols());
    gemm(false, false, 1.0f, w[hidden], *in, 0.0f, Y);
    Y.colwise() += b[hidden].col(0);
  }
};

/// Mean over columns of the squared error of the MLP on (X, T).
double meanSquaredError(const Mlp& net, const MatrixXf& X, const MatrixXf& T) {
  if (X.cols() == 0) return 0;
  std::vector<MatrixXf> Z, A;
  MatrixXf Y;
  double sum = 0;
  constexpr Index kChunk = 512;
  for (Index c = 0; c < X.cols(); c += kChunk) {
    const Index len = std::min(kChunk, X.cols() - c);
    net.forward(X.middleCols(c, len), Z, A, Y);
    sum += (Y - T.middleCols(c, len)).squaredNorm();
  }
  return sum / static_cast<double>(X.cols());
}

/// How trainMlp trains.
struct MlpSettings {
  std::vector<int> hidden;  ///< widths of the hidden layers
  int epochs = 0;           ///< at most; the best epoch on the validation columns is kept
  int batch = 64;
  double learningRate = 1e-3;  ///< Adam, decayed by cosine to 5 % over the epochs
  double weightDecay = 1e-4;   ///< decoupled (AdamW), on the weights, not the biases
  std::uint64_t seed = 1;
  std::string stage;  ///< progress stage of the epochs
  std::function<void(const std::string&, int, int)> progress;
};

struct MlpFit {
  Mlp net;
  int epochs = 0, bestEpoch = 0;
  double bestValidation = 0;
};

/// Trains on (X, T0) columns, keeps the epoch with the lowest validation error on (Xv, Tv0).
/// Hidden layers start from He initialisation, the output layer at half its scale. The optimiser
/// sees the targets scaled to unit RMS over T0; the returned net's last layer undoes that, and
/// bestValidation (mean over columns of the summed squared error) is in the targets' units.
MlpFit trainMlp(const MatrixXf& X, const MatrixXf& T0, const MatrixXf& Xv, const MatrixXf& Tv0,
                const MlpSettings& o) {
  const double rms =
      std::sqrt(T0.squaredNorm() / static_cast<double>(std::max<Index>(1, T0.size())));
  const float scale = rms > 0 ? static_cast<float>(rms) : 1.0f;
  const MatrixXf T = T0 / scale, Tv = Tv0 / scale;
  std::mt19937_64 rng(o.seed);
  const Index N = X.cols();
  const std::size_t L = o.hidden.size() + 1;
  MlpFit fit;
  Mlp& net = fit.net;
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<AdamSlot> sw(L), sb(L);
  for (std::size_t l = 0; l < L; ++l) {
    const Index in = l == 0 ? X.rows() : o.hidden[l - 1];
    const Index out = l + 1 < L ? o.hidden[l] : T.rows();
    const float s = l + 1 < L ? std::sqrt(2.0f / static_cast<float>(in))
                              : 0.5f * std::sqrt(1.0f / static_cast<float>(in));
    net.w.push_back(MatrixXf(out, in).unaryExpr([&](float) { return normal(rng) * s; }));
    net.b.push_back(MatrixXf::Zero(out, 1));
    sw[l].init(out, in);
    sb[l].init(out, 1);
  }

  Mlp best = net;
  fit.bestValidation = meanSquaredError(net, Xv, Tv);
  std::vector<Index> order(static_cast<std::size_t>(N));
  std::iota(order.begin(), order.end(), 0);
  const Index B = std::max(1, o.batch);
  std::vector<MatrixXf> Z, A, dW(L), db(L);
  MatrixXf Xb, Tb, Y, dZ, dA;
  int t = 0;
  for (int epoch = 0; epoch < o.epochs; ++epoch) {
    const double phase = static_cast<double>(epoch) / std::max(1, o.epochs);
    const auto lr =
        static_cast<float>(o.learningRate * (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * phase))));
    std::shuffle(order.begin(), order.end(), rng);
    for (Index start = 0; start < N; start += B) {
      const Index len = std::min(B, N - start);
      Xb.resize(X.rows(), len);
      Tb.resize(T.rows(), len);
      for (Index j = 0; j < len; ++j) {
        Xb.col(j) = X.col(order[static_cast<std::size_t>(start + j)]);
        Tb.col(j) = T.col(order[static_cast<std::size_t>(start + j)]);
      }
      net.forward(Xb, Z, A, Y);
      dZ = (2.0f / static_cast<float>(len)) * (Y - Tb);
      for (std::size_t l = L; l-- > 0;) {
        const MatrixXf& in = l == 0 ? Xb : A[l - 1];
        dW[l].resize(net.w[l].rows(), net.w[l].cols());
        gemm(false, true, 1.0f, dZ, in, 0.0f, dW[l]);
        db[l] = dZ.rowwise().sum();
        if (l == 0) break;
        dA.resize(net.w[l].cols(), len);
        gemm(true, false, 1.0f, net.w[l], dZ, 0.0f, dA);
        dA.array() *= (Z[l - 1].array() > 0.0f).cast<float>();
        dZ.swap(dA);
      }
      ++t;
      const auto wd = static_cast<float>(o.weightDecay);
      for (std::size_t l = 0; l < L; ++l) {
        sw[l].step(net.w[l], dW[l], lr, wd, t);
        sb[l].step(net.b[l], db[l], lr, 0.0f, t);
      }
    }
    fit.epochs = epoch + 1;
    const double v = meanSquaredError(net, Xv, Tv);
    if (v < fit.bestValidation) {
      fit.bestValidation = v;
      fit.bestEpoch = epoch + 1;
      best = net;
    }
    if (o.progress) o.progress(o.stage, epoch + 1, o.epochs);
  }
  net = best;
  net.w.back() *= scale;
  net.b.back() *= scale;
  fit.bestValidation *= static_cast<double>(scale) * scale;
  return fit;
}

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

/// RL and RA (samples by #E) of a subset's samples against their identity's rest.
void subsetRla(const DatasetSubset& s, const Topology& topo, int nv, const TrainOptions& o,
               MatrixXd& RL, MatrixXd& RA) {
  const Index E = topo.numEdges();
  RL.resize(s.samples, E);
  RA.resize(s.samples, E);
  parallelFor(s.samples, o.threads, s.name + " rla", o.progress, [&](int i) {
    const Rla r = computeRla(topo, s.restOf(i, nv), s.sample(i, nv));
    RL.row(i) = r.rl.transpose();
    RA.row(i) = r.ra.transpose();
  });
}

/// The vertex map that mirrors the body samples for the MLP (core/model/train.h, mlpMirror): empty
/// when the option is off or the template is not mirror symmetric.
std::vector<int> mlpMirrorMap(const Points& templateV, const TrainOptions& o) {
  if (!o.mlpMirror) return {};
  try {
    return mirrorMap(templateV);
  } catch (const Error&) {
    return {};  // not symmetric: no mirrored samples
  }
}

/// The vertex metric of a residual head: M (P by P) with c^T M c the mean squared vertex
/// displacement that RL, RA = basis^T c cause through g at `rest` (no pose), after rigid
/// alignment, to first order. Column i of the Jacobian is a central difference of g along row i
/// of the basis; the basis rows have unit norm and a step of kMetricStep keeps every entry well
/// inside g's linear range.
MatrixXd vertexMetric(const Topology& topo, const Points& rest, const MatrixXf& basis,
                      const TrainOptions& o) {
  constexpr double kMetricStep = 0.02;
  const Index P = basis.rows(), E = topo.numEdges(), nv = rest.rows();
  MatrixXd D(3 * nv, P);
  std::mutex mutex;
  std::vector<std::unique_ptr<Reconstructor>> pool;
  parallelFor(static_cast<int>(P), o.threads, "mlp vertex metric", o.progress, [&](int i) {
    std::unique_ptr<Reconstructor> g;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!pool.empty()) {
        g = std::move(pool.back());
        pool.pop_back();
      }
    }
    if (!g) g = std::make_unique<Reconstructor>(topo, rest);
    const VectorXd b = basis.row(i).transpose().cast<double>();
    const VectorXd rl = kMetricStep * b.head(E), ra = kMetricStep * b.tail(E);
    const Points plus = rigidlyAligned(g->reconstruct(rl, ra), rest);
    const Points minus = rigidlyAligned(g->reconstruct(-rl, -ra), rest);
    const Points d = (plus - minus) / (2 * kMetricStep);
    D.col(i) = Eigen::Map<const VectorXd>(d.data(), d.size());
    std::lock_guard<std::mutex> lock(mutex);
    pool.push_back(std::move(g));
  });
  return D.transpose() * D / static_cast<double>(nv);
}

/// Trains the MLP correction of `m` (components already in place) on the body subset, and on its
/// samples mirrored through `mirror` (a vertex map; empty: none). Each sample's RL / RA are
/// computed where its residual is, so only the float residuals are held (2 #E by the columns).
void trainCorrection(PanoManModel& m, const Topology& topo, const DatasetSubset& body,
                     const std::vector<int>& mirror, const TrainOptions& o, MlpReport& mr) {
  // The MLP correction on the body residuals. Each body sample's beta is fitted as evaluation
  // and posing fit it (robust fit on all groups' components, core/model/beta_fit.h); its residual
  // is what the components miss, clipped to the Huber thresholds so that creases no component can
  // represent do not dominate the loss. The output head is an uncentred PCA basis of the
  // residuals, and the last bias is shifted so that R(0) = 0: the rest pose stays exact.
  m.mlp.basisMean = VectorXd::Zero(2 * static_cast<Index>(m.numEdges()));
  if (o.mlpHidden > 0) {
    const auto t = Clock::now();
    const int N = body.samples;
    const int nv = topo.numVertices();
    const bool withMirror = !mirror.empty();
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
      const bool isMirror = j >= N;
      const int k = isMirror ? j - N : j;
      const int i = order[static_cast<std::size_t>(k)];
      const int col = isMirror ? nTrain + k : (k < nTrain ? k : k + nMirror + nRest);
      const Rla r = isMirror ? computeRla(topo, mirrored(body.restOf(i, nv), mirror),
                                          mirrored(body.sample(i, nv), mirror))
                             : computeRla(topo, body.restOf(i, nv), body.sample(i, nv));
      const VectorXd& rl = r.rl;
      const VectorXd& ra = r.ra;
      ModelParams p = neutralParams(m);
      fitRl.fit(rl, p, true);
      fitRa.fit(ra, p, true);
      Xin.col(col).head(K) = p.beta[kKindRl][kGroupBody].cast<float>();
      Xin.col(col).tail(K) = p.beta[kKindRa][kGroupBody].cast<float>();
      R.col(col).head(E) = (rl - fitRl.blend(p)).cwiseMax(-clipRl).cwiseMin(clipRl).cast<float>();
      R.col(col).tail(E) = (ra - fitRa.blend(p)).cwiseMax(-clipRa).cwiseMin(clipRa).cast<float>();
    });
    Xin = Xin.cwiseMax(static_cast<float>(-kMlpInputLimit))
              .cwiseMin(static_cast<float>(kMlpInputLimit));
    const int fitCols = nTrain + nMirror + nRest;
    // The head: an RL / RA PCA basis (of the pool's size when the head is then chosen in the
    // vertex metric). Coefficients C = analysis R; the head's residual is basis^T c.
    const int want = o.mlpCoefficients;
    const bool pooled = o.mlpVertexLoss && o.mlpHeadPool > want;
    if (o.progress) o.progress("mlp basis", 0, 1);
    MatrixXf basis =
        residualBasis(R.leftCols(fitCols), pooled ? o.mlpHeadPool : want, o.seed * 7919 + 23);
    if (o.progress) o.progress("mlp basis", 1, 1);
    const auto tm = Clock::now();
    MatrixXd M = vertexMetric(topo, m.shapeMean, basis, o);
    MatrixXf analysis = basis;  // c = analysis r; orthonormal rows: analysis = basis
    mr.headPool = 0;
    if (pooled && basis.rows() > want && M.diagonal().mean() > 1e-20) {
      const Index P0 = basis.rows();
      MatrixXf C0(P0, cols);  // all columns: a block of R would be copied
      gemm(false, false, 1.0f, basis, R, 0.0f, C0);
      MetricHead head = metricHead(basis, C0.leftCols(fitCols), M, o.mlpVertexRidge, want);
      basis = std::move(head.basis);
      analysis = std::move(head.analysis);
      // The pool's share of the validation residual, in the metric.
      const MatrixXd cv = C0.rightCols(nVal).cast<double>();
      mr.validationVertexPool =
          (cv.transpose() * M * cv).trace() / static_cast<double>(std::max(1, nVal));
      M = std::move(head.metric);
      mr.headPool = static_cast<int>(P0);
    }
    mr.metricSeconds = secondsSince(tm);
    const Index P = basis.rows();
    MatrixXf C(P, cols);
    gemm(false, false, 1.0f, analysis, R, 0.0f, C);
    // Validation floors: the residual alone, and what is left after the head's reconstruction.
    double resid = 0, floor = 0;
    {
      MatrixXf back(R.rows(), nVal);
      gemm(true, false, 1.0f, basis, C.rightCols(nVal), 0.0f, back);
      resid = R.rightCols(nVal).squaredNorm();
      floor = (R.rightCols(nVal) - back).squaredNorm();
    }
    analysis.resize(0, 0);
    MatrixXf Rv = R.rightCols(nVal);  // for the validation figure with the MLP
    R.resize(0, 0);
    // The loss's metric: the network learns U c (U upper triangular, U^T U the metric), and
    // its output layer is mapped back to c afterwards.
    MatrixXf U = MatrixXf::Identity(P, P);
    // A metric without scale (residuals g does not show at all) would make U vanish in float:
    // then the plain coefficient loss.
    const bool vertexLoss = o.mlpVertexLoss && M.diagonal().mean() > 1e-20;
    if (vertexLoss) {
      MatrixXd Mr = M;
      Mr.diagonal().array() += o.mlpVertexRidge * M.diagonal().mean();
      const Eigen::LLT<MatrixXd> llt(Mr);
      if (llt.info() != Eigen::Success) throw Error("training: the MLP's vertex metric is not positive definite");
      U = MatrixXd(llt.matrixU()).cast<float>();
    }
    MatrixXf UC(P, cols);
    gemm(false, false, 1.0f, U, C, 0.0f, UC);
    MlpFit fit =
        trainMlp(Xin.leftCols(fitCols), UC.leftCols(fitCols), Xin.rightCols(nVal), UC.rightCols(nVal),
                 MlpSettings{{o.mlpHidden}, o.mlpEpochs, o.mlpBatch, o.mlpLearningRate,
                             o.mlpWeightDecay, o.seed * 7919 + 17, "mlp", o.progress});
    UC.resize(0, 0);
    if (vertexLoss) {
      const auto Ut = U.triangularView<Eigen::Upper>();
      fit.net.w.back() = Ut.solve(fit.net.w.back());
      fit.net.b.back() = Ut.solve(fit.net.b.back());
    }
    {
      // Validation figures in both metrics, from the network's coefficients.
      std::vector<MatrixXf> Z, A;
      MatrixXf Y;
      fit.net.forward(Xin.rightCols(nVal), Z, A, Y);
      const MatrixXd err = (Y - C.rightCols(nVal)).cast<double>();
      const MatrixXd truth = C.rightCols(nVal).cast<double>();
      const double n = std::max(1, nVal);
      // In RL / RA, against the true residual (the head's rows need not be orthonormal: a
      // head chosen in the metric is an oblique projection).
      gemm(true, false, -1.0f, basis, Y, 1.0f, Rv);
      fit.bestValidation = Rv.cast<double>().squaredNorm() / n;
      Rv.resize(0, 0);
      mr.validationVertexHead = (truth.transpose() * M * truth).trace() / n;
      mr.validationVertexWithMlp = (err.transpose() * M * err).trace() / n;
    }
    mr.vertexLoss = vertexLoss;
    ModelMlp& mlp = m.mlp;
    mlp.w1 = fit.net.w[0].cast<double>();
    mlp.b1 = fit.net.b[0].col(0).cast<double>();
    mlp.w2 = fit.net.w[1].cast<double>();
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
    mr.validationWithMlp = fit.bestValidation;
    mr.seconds = secondsSince(t);
  } else {
    clearMlp(m);
  }

}

// ---- the theta -> beta MLP ------------------------------------------------------------------

/// Each joint's left / right partner by name (a trailing _l <-> _r; itself otherwise); empty when
/// some partner is missing.
std::vector<int> mirrorJoints(const std::vector<std::string>& names) {
  std::vector<int> partner;
  for (const std::string& name : names) {
    std::string p = name;
    const std::size_t n = name.size();
    if (n > 2 && name[n - 2] == '_' && (name[n - 1] == 'l' || name[n - 1] == 'r'))
      p[n - 1] = name[n - 1] == 'l' ? 'r' : 'l';
    const auto it = std::find(names.begin(), names.end(), p);
    if (it == names.end()) return {};
    partner.push_back(static_cast<int>(it - names.begin()));
  }
  return partner;
}

/// The pose prior (PanoManModel::posePriorTheta): the body subset's distinct theta labels (the
/// joints' 3 #J columns) and, when every joint has a left / right partner by name, their mirror
/// images. Leaves m as it is when the body subset has no theta labels of that width.
void setPosePrior(PanoManModel& m, const Dataset& data) {
  const DatasetSubset& body = data.subsets[kGroupBody];
  const int nj = m.numJoints(), cols = 3 * nj;
  if (nj < 1 || body.thetaColumns < cols || body.theta.empty()) return;
  const std::vector<int> partner = mirrorJoints(m.jointNames);
  std::vector<std::vector<float>> rows;
  for (int i = 0; i < body.samples; ++i) {
    const float* t = body.theta.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(body.thetaColumns);
    rows.emplace_back(t, t + cols);
    if (partner.empty()) continue;
    // Reflected through x = 0: each joint takes its partner's (wx, -wy, -wz).
    std::vector<float> r(static_cast<std::size_t>(cols));
    for (int j = 0; j < nj; ++j) {
      const std::size_t q = 3 * static_cast<std::size_t>(partner[static_cast<std::size_t>(j)]);
      r[3 * static_cast<std::size_t>(j)] = t[q];
      r[3 * static_cast<std::size_t>(j) + 1] = -t[q + 1];
      r[3 * static_cast<std::size_t>(j) + 2] = -t[q + 2];
    }
    rows.push_back(std::move(r));
  }
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  m.posePriorTheta.resize(static_cast<Index>(rows.size()), cols);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int c = 0; c < cols; ++c) m.posePriorTheta(static_cast<Index>(i), c) = rows[i][static_cast<std::size_t>(c)];
}

/// Whether `o` asks for a theta MLP (two positive widths; checkTrainable rejects other counts).
bool thetaMlpAsked(const TrainOptions& o) {
  return !o.thetaMlpHidden.empty() &&
         std::all_of(o.thetaMlpHidden.begin(), o.thetaMlpHidden.end(), [](int h) { return h > 0; });
}

/// Every subset has theta labels.
bool hasThetaLabels(const Dataset& data) {
  return std::all_of(data.subsets.begin(), data.subsets.end(),
                     [](const DatasetSubset& s) { return s.thetaColumns > 0; });
}

/// Why `data` cannot train the theta MLP of `m` (empty when it can): a subset without theta.npy,
/// or theta columns that do not fit the model's #J joints (3 #J + #X, the same #X everywhere).
std::string thetaDataProblem(const PanoManModel& m, const Dataset& data) {
  const int nj = m.numJoints();
  for (const DatasetSubset& s : data.subsets) {
    const std::string file = data.dir + "/" + s.name + "/theta.npy";
    if (s.thetaColumns == 0) return file + ": missing, the theta MLP needs the theta labels";
    if (nj < 1 || s.thetaColumns < 3 * nj) {
      std::string msg = file + ": ";
      msg += std::to_string(s.thetaColumns);
      msg += " columns, fewer than 3 x the model's ";
      msg += std::to_string(nj);
      msg += " joints";
      return msg;
    }
    if (s.thetaColumns != data.subsets[0].thetaColumns) {
      std::string msg = file + ": ";
      msg += std::to_string(s.thetaColumns);
      msg += " columns, " + data.subsets[0].name + "/theta.npy has ";
      msg += std::to_string(data.subsets[0].thetaColumns);
      return msg;
    }
  }
  return {};
}

/// Left and right swapped for the theta MLP's mirrored samples: the mesh through its vertex map
/// (mirrorMap), joints by name (a trailing _l <-> _r), expressions by mirrorExpression. Empty
/// when the template, the joints or the expressions have no mirror image.
struct ThetaMirror {
  std::vector<int> vertices, joints, expressions;
  bool empty() const { return vertices.empty(); }

  /// theta (3 #J + #X) of the mirrored pose: each joint takes its partner's axis-angle reflected
  /// through x = 0, (wx, wy, wz) -> (wx, -wy, -wz); each expression its partner's weight.
  VectorXd theta(const VectorXd& t) const {
    VectorXd out(t.size());
    const Index nj = static_cast<Index>(joints.size());
    for (Index j = 0; j < nj; ++j) {
      const Index p = joints[static_cast<std::size_t>(j)];
      out.segment<3>(3 * j) << t[3 * p], -t[3 * p + 1], -t[3 * p + 2];
    }
    for (Index k = 0; k < static_cast<Index>(expressions.size()); ++k)
      out[3 * nj + k] = t[3 * nj + expressions[static_cast<std::size_t>(k)]];
    return out;
  }
};

ThetaMirror thetaMirror(const PanoManModel& m) {
  ThetaMirror mirror;
  // The face rig's expressions, then (in datasets with MakeHuman's face units) the units' columns
  // (faceUnitColumnNames()), each mirrored by name.
  const int rigCount = static_cast<int>(expressionNames().size());
  const std::vector<int> unitMirror = faceUnitColumnMirror();
  if (m.thetaMlp.expressions != rigCount &&
      m.thetaMlp.expressions != rigCount + static_cast<int>(unitMirror.size()))
    return {};
  for (int k = 0; k < rigCount; ++k) mirror.expressions.push_back(mirrorExpression(k));
  if (m.thetaMlp.expressions > rigCount)
    for (int c : unitMirror) mirror.expressions.push_back(rigCount + c);
  mirror.joints = mirrorJoints(m.jointNames);
  if (mirror.joints.empty()) return {};
  try {
    mirror.vertices = mirrorMap(m.shapeMean);
  } catch (const Error&) {
    return {};
  }
  return mirror;
}

/// All of p's beta in the theta MLP's output order: rl_body, rl_face, rl_hand, ra_body, ...
VectorXf concatenatedBeta(const ModelParams& p) {
  Index n = 0;
  for (const auto& kind : p.beta)
    for (const VectorXd& b : kind) n += b.size();
  VectorXf out(n);
  Index at = 0;
  for (const auto& kind : p.beta)
    for (const VectorXd& b : kind) {
      out.segment(at, b.size()) = b.cast<float>();
      at += b.size();
    }
  return out;
}

/// Trains the theta MLP of `m` (components and joints in place, thetaDataProblem(m, data) empty)
/// on every sample of `data`: input alpha of its identity's rest (least squares on the shape
/// basis) and its theta row, target the robust beta fit of its RL / RA (as the correction's).
/// Each subset's validation samples are held out, with their mirror images.
void trainThetaMlp(PanoManModel& m, const Dataset& data, const Topology& topo,
                   const TrainOptions& o, ThetaMlpReport& r) {
  const auto start = Clock::now();
  const int nv = topo.numVertices();
  const int nj = m.numJoints();
  const int thetaCols = data.subsets[0].thetaColumns;
  m.thetaMlp = ThetaMlp{};
  m.thetaMlp.expressions = thetaCols - 3 * nj;
  const ThetaMirror mirror = o.thetaMlpMirror ? thetaMirror(m) : ThetaMirror{};

  // Columns: the training samples of every subset, their mirror images, the validation samples.
  struct Column {
    int subset, sample;
    bool mirrored;
  };
  std::vector<Column> train, validation;
  std::mt19937_64 rng(o.seed * 7919 + 29);
  for (int g = 0; g < kModelGroups; ++g) {
    const int n = data.subsets[static_cast<std::size_t>(g)].samples;
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    const int nVal = static_cast<int>(std::lround(o.thetaMlpValidation * n));
    for (int k = 0; k < n; ++k)
      (k < nVal ? validation : train).push_back({g, order[static_cast<std::size_t>(k)], false});
  }
  const int nTrain = static_cast<int>(train.size());
  const int nMirror = mirror.empty() ? 0 : nTrain;
  std::vector<Column> columns = train;
  for (int k = 0; k < nMirror; ++k) columns.push_back({train[k].subset, train[k].sample, true});
  columns.insert(columns.end(), validation.begin(), validation.end());
  const int fitCols = nTrain + nMirror, cols = static_cast<int>(columns.size());

  // Inputs and targets, one rest shape (identity, mirrored or not) at a time so that it is
  // measured once: alpha of the rest (least squares on the shape basis), and of each of its
  // samples the theta row and the robust beta fit of its RL / RA against the rest.
  std::map<std::tuple<int, int, bool>, std::vector<int>> byRest;
  for (int c = 0; c < cols; ++c) {
    const Column& col = columns[static_cast<std::size_t>(c)];
    const DatasetSubset& s = data.subsets[static_cast<std::size_t>(col.subset)];
    byRest[{col.subset, s.identity[static_cast<std::size_t>(col.sample)], col.mirrored}].push_back(
        c);
  }
  const std::vector<std::pair<const std::tuple<int, int, bool>, std::vector<int>>> rests(
      byRest.begin(), byRest.end());
  const BetaFitter fitRl(m, kKindRl), fitRa(m, kKindRa);
  const Index D = kModelShapeComponents + thetaCols - 3;
  Index S = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) S += m.numComponents(k, g);
  MatrixXf X(D, cols), T(S, cols);
  parallelFor(static_cast<int>(rests.size()), o.threads, "theta beta fit", o.progress, [&](int k) {
    const auto& [key, list] = rests[static_cast<std::size_t>(k)];
    const auto& [g, id, flip] = key;
    const DatasetSubset& s = data.subsets[static_cast<std::size_t>(g)];
    Points rest = s.identityRest(id, nv);
    if (flip) rest = mirrored(rest, mirror.vertices);
    const VectorXd alpha = fitAlpha(m, rest);
    const RlaRest restRla = computeRlaRest(topo, rest);
    for (const int c : list) {
      const int i = columns[static_cast<std::size_t>(c)].sample;
      VectorXd theta = Eigen::Map<const VectorXf>(
                           s.theta.data() + static_cast<std::size_t>(i) * thetaCols, thetaCols)
                           .cast<double>();
      const Points V = flip ? mirrored(s.sample(i, nv), mirror.vertices) : s.sample(i, nv);
      if (flip) theta = mirror.theta(theta);
      const Rla rla = computeRla(topo, restRla, V);
      ModelParams p = neutralParams(m);
      fitRl.fit(rla.rl, p, true);
      fitRa.fit(rla.ra, p, true);
      X.col(c) = thetaMlpInput(alpha, theta).cast<float>();
      T.col(c) = concatenatedBeta(p);
    }
  });
  r.fitSeconds = secondsSince(start);

  // Inputs standardised over the training columns (a scale of at least 0.01, so that an input
  // the training never moves is not blown up when it does move).
  ThetaMlp& net = m.thetaMlp;
  const MatrixXf Xfit = X.leftCols(fitCols);
  net.inputOffset = Xfit.rowwise().mean().cast<double>();
  net.inputScale = ((Xfit.colwise() - Xfit.rowwise().mean()).rowwise().squaredNorm() /
                    static_cast<float>(std::max(1, fitCols)))
                       .cwiseSqrt()
                       .cwiseMax(0.01f)
                       .cast<double>();
  const VectorXf offset = net.inputOffset.cast<float>(), scale = net.inputScale.cast<float>();
  const MatrixXf Xn = (X.colwise() - offset).array().colwise() / scale.array();
  const int nVal = cols - fitCols;
  const MlpFit fit =
      trainMlp(Xn.leftCols(fitCols), T.leftCols(fitCols), Xn.rightCols(nVal), T.rightCols(nVal),
               MlpSettings{o.thetaMlpHidden, o.thetaMlpEpochs, o.thetaMlpBatch,
                           o.thetaMlpLearningRate, o.thetaMlpWeightDecay, o.seed * 7919 + 31,
                           "theta mlp", o.progress});
  net.w1 = fit.net.w[0].cast<double>();
  net.b1 = fit.net.b[0].col(0).cast<double>();
  net.w2 = fit.net.w[1].cast<double>();
  net.b2 = fit.net.b[1].col(0).cast<double>();
  net.w3 = fit.net.w[2].cast<double>();
  net.b3 = fit.net.b[2].col(0).cast<double>();

  // Validation figures of the stored network against the two baselines.
  const VectorXd mean = T.leftCols(fitCols).rowwise().mean().cast<double>();
  ThetaMlpFigures all;
  for (int c = fitCols; c < cols; ++c) {
    const int g = columns[static_cast<std::size_t>(c)].subset;
    const VectorXd t = T.col(c).cast<double>();
    const VectorXd y = net.forward(X.col(c).cast<double>());
    for (ThetaMlpFigures* f : {&all, &r.validationBySubset[static_cast<std::size_t>(g)]}) {
      ++f->samples;
      f->mse += (y - t).squaredNorm();
      f->mseMean += (mean - t).squaredNorm();
      f->mseZero += t.squaredNorm();
    }
  }
  for (ThetaMlpFigures* f :
       {&all, &r.validationBySubset[0], &r.validationBySubset[1], &r.validationBySubset[2]}) {
    const double n = static_cast<double>(std::max(1, f->samples)) * static_cast<double>(S);
    f->mse /= n;
    f->mseMean /= n;
    f->mseZero /= n;
  }
  r.validation = all;

  // In vertex distances: the model at the MLP's beta against the model at the fitted beta (the
  // same alpha), on the first validation body samples; and at the mean beta for comparison.
  {
    ModelEvaluator evaluator(m);
    auto params = [&](const VectorXd& alpha, const VectorXd& beta) {
      ModelParams p;
      p.alpha = alpha;
      Index at = 0;
      for (int k = 0; k < kModelKinds; ++k)
        for (int g = 0; g < kModelGroups; ++g) {
          p.beta[k][g] = beta.segment(at, m.numComponents(k, g));
          at += m.numComponents(k, g);
        }
      return p;
    };
    ThetaMlpVertexFigures& v = r.validationBodyVertices;
    for (int c = fitCols; c < cols && v.samples < kThetaMlpVertexSamples; ++c) {
      const Column& col = columns[static_cast<std::size_t>(c)];
      if (col.subset != kGroupBody) continue;
      const VectorXd alpha = X.col(c).head(kModelShapeComponents).cast<double>();
      const Points fitted = evaluator.evaluate(params(alpha, T.col(c).cast<double>()));
      const Points predicted =
          evaluator.evaluate(params(alpha, net.forward(X.col(c).cast<double>())));
      const Points average = evaluator.evaluate(params(alpha, mean));
      const AlignedError e = rigidAlignedError(predicted, fitted);
      ++v.samples;
      v.meanMm += 1e3 * e.mean;
      v.maxMm = std::max(v.maxMm, 1e3 * e.max);
      v.meanMmMeanBeta += 1e3 * rigidAlignedError(average, fitted).mean;
    }
    v.meanMm /= std::max(1, v.samples);
    v.meanMmMeanBeta /= std::max(1, v.samples);
  }
  r.trained = true;
  r.note.clear();
  r.hidden = o.thetaMlpHidden;
  r.inputs = static_cast<int>(D);
  r.outputs = static_cast<int>(S);
  r.epochs = fit.epochs;
  r.bestEpoch = fit.bestEpoch;
  r.trainSamples = nTrain;
  r.mirroredSamples = nMirror;
  r.validationSamples = nVal;
  r.seconds = secondsSince(start);
}

/// Edges a face component may use (TrainOptions::faceSupportBelowNeck_m): both ends above the
/// neck joint less that margin on the template; empty (no limit) when the margin is negative or
/// the skeleton has no "neck".
std::vector<char> faceSupportEdges(const Topology& topo, const Points& templateV,
                                   const Skeleton& skeleton, const TrainOptions& o) {
  if (o.faceSupportBelowNeck_m < 0) return {};
  const auto it = std::find(skeleton.names.begin(), skeleton.names.end(), "neck");
  if (it == skeleton.names.end() || skeleton.regressor.cols() != templateV.rows()) return {};
  const Index neck = it - skeleton.names.begin();
  const double y = (skeleton.regressor.row(neck) * templateV)(0, 1) - o.faceSupportBelowNeck_m;
  const auto& E = topo.edges();
  std::vector<char> keep(static_cast<std::size_t>(E.rows()), 0);
  for (Index e = 0; e < E.rows(); ++e)
    keep[static_cast<std::size_t>(e)] = templateV(E(e, 0), 1) > y && templateV(E(e, 1), 1) > y;
  return keep;
}

/// The sparse localized components of group g (both kinds) of `s` into m.components, and their
/// reports. `allowed` (per edge, empty: all) limits the components' supports: the data is
/// zeroed outside it before the decomposition, and any entry outside is dropped after.
void decomposeGroup(PanoManModel& m, const DatasetSubset& s, const Topology& topo,
                    const EdgeGeodesicDistance& distance, const TrainOptions& o, int g,
                    const std::vector<char>& allowed, TrainReport& rep) {
  const auto& go = o.groups[static_cast<std::size_t>(g)];
  const int nv = topo.numVertices();
  const Index E = topo.numEdges();
  MatrixXd X[kModelKinds];
  {
    const auto t = Clock::now();
    subsetRla(s, topo, nv, o, X[kKindRl], X[kKindRa]);
    rep.rlaSeconds += secondsSince(t);
  }
  for (int k = 0; k < kModelKinds; ++k) {
    const std::string stage = std::string(kModelGroupNames[g]) + " " + kModelKindNames[k];
    if (!allowed.empty())
      for (Index e = 0; e < E; ++e)
        if (!allowed[static_cast<std::size_t>(e)]) X[k].col(e).setZero();
    const std::vector<int> rows = evenlySpaced(s.samples, go.maxFrames);
    MatrixXd Xs(static_cast<Index>(rows.size()), E);
    for (std::size_t r = 0; r < rows.size(); ++r) Xs.row(static_cast<Index>(r)) = X[k].row(rows[r]);
    SplocOptions so = groupSplocOptions(o, g);
    if (o.progress)
      so.progress = [&](int it, double) { o.progress(stage, it + 1, o.splocIterations); };
    if (o.progress) o.progress(stage, 0, o.splocIterations);
    SplocResult res = computeSplocs(Xs, distance, so);
    Xs.resize(0, 0);
    if (!allowed.empty())
      res.components.prune(
          [&](Index row, Index, double) { return allowed[static_cast<std::size_t>(row)] != 0; });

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

}  // namespace

TrainOptions quickTrainOptions() {
  TrainOptions o;
  o.groups = {GroupTrainOptions{12, 0.05, 0.6, 0}, GroupTrainOptions{8, 0.01, 0.12, 0},
              GroupTrainOptions{8, 0.01, 0.08, 0}};
  o.splocIterations = 3;
  o.mlpHidden = 32;
  o.mlpCoefficients = 8;
  o.mlpHeadPool = 16;
  o.mlpEpochs = 20;
  o.mlpBatch = 8;
  o.thetaMlpHidden = {32, 48};
  o.thetaMlpEpochs = 60;
  o.thetaMlpBatch = 8;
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
  if (std::any_of(o.thetaMlpHidden.begin(), o.thetaMlpHidden.end(), [](int h) { return h < 0; }))
    throw Error("training: theta MLP widths must not be negative");
  if (thetaMlpAsked(o)) {
    if (o.thetaMlpHidden.size() != 2)
      throw Error("training: the theta MLP has two hidden layers; give two widths (e.g. 400,600)");
    if (o.thetaMlpEpochs < 0 || o.thetaMlpBatch < 1 || !(o.thetaMlpLearningRate > 0) ||
        !(o.thetaMlpValidation > 0 && o.thetaMlpValidation < 1))
      throw Error("training: theta MLP options out of range");
    if (hasThetaLabels(data)) {
      int val = 0, all = 0;
      for (const DatasetSubset& s : data.subsets) {
        val += static_cast<int>(std::lround(o.thetaMlpValidation * s.samples));
        all += s.samples;
      }
      if (val < 1 || all - val < 2)
        throw Error(data.dir + ": " + std::to_string(all) +
                    " samples are too few to train and validate the theta MLP");
    }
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

  PanoManModel m;
  m.faces = topo.faces();
  m.edges = topo.edges();

  // Shape PCA (Eq. 2) about the template.
  {
    const auto t = Clock::now();
    std::vector<Points> shapes;
    for (int i = 0; i < data.identities; ++i) shapes.push_back(data.identityRest(i));
    const int k = std::min({std::max(o.shapeComponents, 1), kModelMaxShapeComponents,
                            data.identities - 1});
    const ShapePca pca =
        sliderFirstShapePca(shapes, data.sliderIdentities, templateV, k, kModelShapeComponents);
    m.shapeMean = templateV;
    const int k10 = std::min(k, kModelShapeComponents);
    m.shapeBasis = MatrixXd::Zero(kModelShapeComponents, 3 * nv);
    m.shapeBasis.topRows(k10) = pca.basis.topRows(k10);
    if (k > kModelShapeComponents) m.shapeBasisMore = pca.basis.bottomRows(k - kModelShapeComponents);
    for (int i = 0; i < k10; ++i) rep.shapeExplainedVariance.push_back(pca.explainedVariance[i]);
    // The semantic controls (gender, age, muscle, weight, height) of a model of the template.
    if (nv == kMhBodyVertexCount) {
      const std::string assets = o.assetsDir.empty() ? defaultAssetsDir() : o.assetsDir;
      m.semanticMap = learnSemanticMap(m, loadMakeHumanAssets(assets + "/makehuman"));
    }
    rep.shapeSeconds = secondsSince(t);
  }

  const EdgeGeodesicDistance distance(topo, templateV);
  const std::vector<char> faceEdges = faceSupportEdges(topo, templateV, skeleton, o);
  for (int g = 0; g < kModelGroups; ++g)
    decomposeGroup(m, data.subsets[static_cast<std::size_t>(g)], topo, distance, o, g,
                   g == kGroupFace ? faceEdges : std::vector<char>{}, rep);

  trainCorrection(m, topo, data.subsets[kGroupBody], mlpMirrorMap(templateV, o), o, rep.mlp);

  m.jointNames = skeleton.names;
  m.jointParents = skeleton.parents;
  m.jointRegressor = Eigen::SparseMatrix<double>(skeleton.regressor);
  m.jointRegressor.makeCompressed();
  setPosePrior(m, data);
  if (!thetaMlpAsked(o)) {
    rep.thetaMlp.note = "not asked for (no hidden widths)";
  } else if (const std::string problem = thetaDataProblem(m, data); !problem.empty()) {
    rep.thetaMlp.note = "not trained: " + problem;
  } else {
    trainThetaMlp(m, data, topo, o, rep.thetaMlp);
  }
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
  trainCorrection(m, topo, data.subsets[kGroupBody], mlpMirrorMap(m.shapeMean, o), o, rep.mlp);
  setPosePrior(m, data);
  m.date = isoDateNow();
  rep.seconds = secondsSince(start);
  if (report) *report = std::move(rep);
}

void retrainFace(PanoManModel& m, const Dataset& data, const Topology& topo,
                 const Skeleton& skeleton, const TrainOptions& o, TrainReport* report) {
  const auto start = Clock::now();
  TrainOptions check = o;
  check.groups[kGroupBody].components = check.groups[kGroupHand].components = 1;
  check.mlpHidden = 0;
  check.thetaMlpHidden.clear();
  checkTrainable(data, check);
  if (m.numVertices() != topo.numVertices() || m.numEdges() != topo.numEdges() ||
      data.numVertices != m.numVertices())
    throw Error(data.dir + ": the model's mesh differs from the dataset's topology");
  TrainReport rep;
  const EdgeGeodesicDistance distance(topo, m.shapeMean);
  decomposeGroup(m, data.subsets[kGroupFace], topo, distance, o, kGroupFace,
                 faceSupportEdges(topo, m.shapeMean, skeleton, o), rep);
  if (m.betaNeutral)
    for (int k = 0; k < kModelKinds; ++k)
      (*m.betaNeutral)[static_cast<std::size_t>(k)][kGroupFace] =
          VectorXd::Zero(m.numComponents(k, kGroupFace));
  m.thetaMlp = ThetaMlp{};
  rep.thetaMlp.note = "removed: the face components were retrained (build-model --face-from)";
  m.trainingData += "; face components from " + data.dir;
  m.date = isoDateNow();
  rep.seconds = secondsSince(start);
  if (report) *report = std::move(rep);
}

void checkThetaMlpTrainable(const PanoManModel& m, const Dataset& data, const Topology& topo,
                            const TrainOptions& o) {
  if (!thetaMlpAsked(o))
    throw Error("training: no theta MLP asked for (give two hidden widths, e.g. 400,600)");
  TrainOptions check = o;
  for (auto& g : check.groups) g.components = 1;  // the model's components stay
  check.mlpHidden = 0;                            // and its correction
  checkTrainable(data, check);
  if (m.numVertices() != topo.numVertices() || m.numEdges() != topo.numEdges() ||
      data.numVertices != m.numVertices())
    throw Error(data.dir + ": the model's mesh differs from the dataset's topology");
  if (const std::string problem = thetaDataProblem(m, data); !problem.empty()) throw Error(problem);
}

void retrainThetaMlp(PanoManModel& m, const Dataset& data, const Topology& topo,
                     const TrainOptions& o, TrainReport* report) {
  const auto start = Clock::now();
  checkThetaMlpTrainable(m, data, topo, o);
  TrainReport rep;
  trainThetaMlp(m, data, topo, o, rep.thetaMlp);
  setPosePrior(m, data);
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
  const ThetaMlpReport& t = r.thetaMlp;
  const ThetaMlpVertexFigures& tv = t.validationBodyVertices;
  const nlohmann::json vertices = {{"samples", tv.samples},
                                   {"mean_mm", tv.meanMm},
                                   {"max_mm", tv.maxMm},
                                   {"mean_mm_mean_beta", tv.meanMmMeanBeta}};
  auto figures = [](const ThetaMlpFigures& f) -> nlohmann::json {
    return {
        {"samples", f.samples}, {"mse", f.mse}, {"mse_mean", f.mseMean}, {"mse_zero", f.mseZero}};
  };
  nlohmann::json bySubset;
  for (int g = 0; g < kModelGroups; ++g)
    bySubset[kModelGroupNames[g]] = figures(t.validationBySubset[static_cast<std::size_t>(g)]);
  const nlohmann::json thetaJson = {{"trained", t.trained},
                                    {"note", t.note},
                                    {"hidden", t.hidden},
                                    {"inputs", t.inputs},
                                    {"outputs", t.outputs},
                                    {"epochs", t.epochs},
                                    {"best_epoch", t.bestEpoch},
                                    {"train_samples", t.trainSamples},
                                    {"mirrored_samples", t.mirroredSamples},
                                    {"validation_samples", t.validationSamples},
                                    {"validation", figures(t.validation)},
                                    {"validation_by_subset", bySubset},
                                    {"validation_body_vertices", vertices},
                                    {"fit_seconds", t.fitSeconds},
                                    {"seconds", t.seconds}};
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
            {"loss", m.vertexLoss ? "vertex" : "rla"},
            {"validation_vertex_rms_mm_head", 1e3 * std::sqrt(m.validationVertexHead)},
            {"validation_vertex_rms_mm_with_mlp", 1e3 * std::sqrt(m.validationVertexWithMlp)},
            {"metric_seconds", m.metricSeconds},
            {"head_pool", m.headPool},
            {"validation_vertex_rms_mm_pool", 1e3 * std::sqrt(m.validationVertexPool)},
            {"seconds", m.seconds}}},
          {"theta_mlp", thetaJson},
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
