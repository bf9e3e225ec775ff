#include "core/model/sploc.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <queue>
#include <string>
#include <thread>
#include <utility>

#include "core/base/error.h"

namespace panoman {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Columns per work block. Fixed, so that every block is computed the same way whatever the
/// thread count (bit-identical results).
constexpr Index kBlock = 512;
/// Fraction of sum |C_k| that the adaptive support keeps in its free zone.
constexpr double kMassFraction = 0.95;

int numBlocks(Index n) { return static_cast<int>((n + kBlock - 1) / kBlock); }

/// Calls fn(block, begin, length) for every column block of [0, n), on up to `threads` threads.
/// fn must not throw and must only write data owned by its block.
template <class Fn>
void forBlocks(Index n, int threads, const Fn& fn) {
  const int blocks = numBlocks(n);
  const int t = std::max(1, std::min(threads, blocks));
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int b = next++; b < blocks; b = next++) {
      const Index begin = static_cast<Index>(b) * kBlock;
      fn(b, begin, std::min(n, begin + kBlock) - begin);
    }
  };
  if (t == 1) {
    work();
    return;
  }
  std::vector<std::thread> pool;
  for (int i = 1; i < t; ++i) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

/// Calls fn(i) for i in [0, count) on up to `threads` threads; fn must not throw.
template <class Fn>
void forEach(Index count, int threads, const Fn& fn) {
  const Index t = std::max<Index>(1, std::min<Index>(threads, count));
  std::atomic<Index> next{0};
  auto work = [&]() {
    for (Index i = next++; i < count; i = next++) fn(i);
  };
  if (t == 1) {
    work();
    return;
  }
  std::vector<std::thread> pool;
  for (Index i = 1; i < t; ++i) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

/// X C^T (F by K) and C C^T (K by K) for a sparse-in-practice C (K by n), exploiting its zeros.
struct Cross {
  MatrixXd xc;
  MatrixXd cc;
};

Cross crossTerms(const MatrixXd& X, const MatrixXd& C, int threads) {
  const Index F = X.rows(), K = C.rows(), n = C.cols();
  const int blocks = numBlocks(n);
  std::vector<MatrixXd> xc(static_cast<size_t>(blocks)), cc(static_cast<size_t>(blocks));
  forBlocks(n, threads, [&](int b, Index begin, Index len) {
    MatrixXd& a = xc[static_cast<size_t>(b)];
    MatrixXd& g = cc[static_cast<size_t>(b)];
    a.setZero(F, K);
    g.setZero(K, K);
    std::vector<Index> nz;
    nz.reserve(static_cast<size_t>(K));
    for (Index i = begin; i < begin + len; ++i) {
      nz.clear();
      for (Index k = 0; k < K; ++k)
        if (C(k, i) != 0.0) nz.push_back(k);
      for (const Index k : nz) {
        const double v = C(k, i);
        a.col(k) += v * X.col(i);
        for (const Index l : nz) g(k, l) += v * C(l, i);
      }
    }
  });
  Cross out{MatrixXd::Zero(F, K), MatrixXd::Zero(K, K)};
  for (int b = 0; b < blocks; ++b) {
    out.xc += xc[static_cast<size_t>(b)];
    out.cc += cc[static_cast<size_t>(b)];
  }
  return out;
}

/// sum_k,i Lam(k,i) |C(k,i)| (C is 0 wherever Lam is infinite), summed per block in a fixed
/// order.
double weightedL1(const MatrixXd& C, const MatrixXd& Lam, int threads) {
  std::vector<double> part(static_cast<size_t>(numBlocks(C.cols())), 0.0);
  forBlocks(C.cols(), threads, [&](int b, Index begin, Index len) {
    double s = 0;
    for (Index i = begin; i < begin + len; ++i)
      for (Index k = 0; k < C.rows(); ++k)
        if (C(k, i) != 0.0) s += Lam(k, i) * std::abs(C(k, i));
    part[static_cast<size_t>(b)] = s;
  });
  double s = 0;
  for (const double v : part) s += v;
  return s;
}

/// ||X - W C||^2 from ||X||^2 and the cross terms, plus the penalty.
double energyOf(double normX2, const MatrixXd& W, const Cross& cr, double lambda, double l1) {
  const MatrixXd G = W.transpose() * W;
  return normX2 - 2.0 * W.cwiseProduct(cr.xc).sum() + G.cwiseProduct(cr.cc).sum() + lambda * l1;
}

/// Lambda of an entry at distance d (m) from the centre of a component with support s (m).
double lambdaOf(double d, double s, double freeFraction, double cutoff) {
  const double d0 = freeFraction * s;
  return d >= cutoff ? kInf : std::clamp((d - d0) / (s - d0), 0.0, 1.0);
}

/// L1 weights Lambda (K by n) from distances and supports; +inf beyond the hard cut-off.
void fillLambda(const MatrixXd& dist, const std::vector<double>& support, double freeFraction,
                double cutoff, int threads, MatrixXd& Lam) {
  Lam.resize(dist.rows(), dist.cols());
  forBlocks(dist.cols(), threads, [&](int, Index begin, Index len) {
    for (Index i = begin; i < begin + len; ++i)
      for (Index k = 0; k < dist.rows(); ++k)
        Lam(k, i) = lambdaOf(dist(k, i), support[static_cast<size_t>(k)], freeFraction, cutoff);
  });
}

/// Adaptive supports. Proposes, per component, the radius holding kMassFraction of sum |C_k|,
/// over freeFraction, clamped to [minSupport_m, maxSupport_m] (a zero component keeps its
/// support). Proposals are taken in component order while the penalty they add, lambda times
/// the change of sum Lambda |C_k|, fits in `slack` (support growth lowers the penalty and adds
/// slack); slack = +inf takes them all.
void adaptSupports(const MatrixXd& C, const MatrixXd& dist, const SplocOptions& o, double lambda,
                   double slack, std::vector<double>& support) {
  const Index K = C.rows();
  const double cutoff = o.maxSupport_m;
  std::vector<std::vector<std::pair<double, double>>> mass(static_cast<size_t>(K));
  for (Index i = 0; i < C.cols(); ++i)
    for (Index k = 0; k < K; ++k)
      if (C(k, i) != 0.0) mass[static_cast<size_t>(k)].emplace_back(dist(k, i), std::abs(C(k, i)));
  std::vector<double> proposed = support, delta(static_cast<size_t>(K), 0.0);
  forEach(K, o.threads, [&](Index k) {
    const size_t kk = static_cast<size_t>(k);
    auto& m = mass[kk];
    double total = 0;
    for (const auto& e : m) total += e.second;
    if (!(total > 0)) return;
    std::sort(m.begin(), m.end());
    double acc = 0, r = m.back().first;
    for (const auto& [d, a] : m) {
      acc += a;
      if (acc >= kMassFraction * total) {
        r = d;
        break;
      }
    }
    proposed[kk] = std::clamp(r / o.freeFraction, o.minSupport_m, o.maxSupport_m);
    double change = 0;
    for (const auto& [d, a] : m)
      change += (lambdaOf(d, proposed[kk], o.freeFraction, cutoff) -
                 lambdaOf(d, support[kk], o.freeFraction, cutoff)) *
                a;
    delta[kk] = lambda * change;
  });
  for (size_t k = 0; k < support.size(); ++k) {
    if (proposed[k] == support[k]) continue;
    if (delta[k] <= 0 || delta[k] <= slack) {
      support[k] = proposed[k];
      slack -= delta[k];
    }
  }
}

/// Block-coordinate descent on the columns of W with |W| <= 1 (each column's update is exact).
void wStep(MatrixXd& W, const Cross& cr) {
  const Index K = W.cols();
  for (int sweep = 0; sweep < 100; ++sweep) {
    double change = 0;
    for (Index k = 0; k < K; ++k) {
      const double g = cr.cc(k, k);
      VectorXd w = VectorXd::Zero(W.rows());
      if (g > 0) {
        const VectorXd r = cr.xc.col(k) - W * cr.cc.col(k) + W.col(k) * g;
        w = (r / g).cwiseMax(-1.0).cwiseMin(1.0);
      }
      change = std::max(change, (w - W.col(k)).cwiseAbs().maxCoeff());
      W.col(k) = w;
    }
    if (change < 1e-12) break;
  }
}

void requireFinite(const MatrixXd& X, const char* what) {
  if (!X.allFinite()) throw Error(std::string(what) + ": data contains NaN or infinite values");
}

}  // namespace

// ---------------------------------------------------------------------------------------------

EdgeGeodesicDistance::EdgeGeodesicDistance(const Topology& topo, const Points& V) {
  if (V.rows() != topo.numVertices())
    throw Error("EdgeGeodesicDistance: " + std::to_string(V.rows()) + " positions for a mesh of " +
                std::to_string(topo.numVertices()) + " vertices");
  const int E = topo.numEdges();
  Points mid(E, 3);
  for (int e = 0; e < E; ++e)
    mid.row(e) = 0.5 * (V.row(topo.edges()(e, 0)) + V.row(topo.edges()(e, 1)));
  std::vector<int> degree(static_cast<size_t>(E), 0);
  const Triangles& fe = topo.faceEdges();
  for (Index f = 0; f < fe.rows(); ++f)
    for (int c = 0; c < 3; ++c) degree[static_cast<size_t>(fe(f, c))] += 2;
  offsets_.assign(static_cast<size_t>(E) + 1, 0);
  for (int e = 0; e < E; ++e)
    offsets_[static_cast<size_t>(e) + 1] =
        offsets_[static_cast<size_t>(e)] + degree[static_cast<size_t>(e)];
  neighbors_.resize(static_cast<size_t>(offsets_.back()));
  steps_.resize(neighbors_.size());
  std::vector<int> fill(offsets_.begin(), offsets_.end() - 1);
  for (Index f = 0; f < fe.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      for (int o = 1; o < 3; ++o) {
        const int a = fe(f, c), b = fe(f, (c + o) % 3);
        const size_t slot = static_cast<size_t>(fill[static_cast<size_t>(a)]++);
        neighbors_[slot] = b;
        steps_[slot] = (mid.row(a) - mid.row(b)).norm();
      }
}

Eigen::VectorXd EdgeGeodesicDistance::from(int entry) const {
  const int n = size();
  if (entry < 0 || entry >= n)
    throw Error("EdgeGeodesicDistance: entry " + std::to_string(entry) + " is outside [0, " +
                std::to_string(n) + ")");
  VectorXd d = VectorXd::Constant(n, kInf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  d(entry) = 0;
  queue.push({0.0, entry});
  while (!queue.empty()) {
    const auto [du, u] = queue.top();
    queue.pop();
    if (du > d(u)) continue;
    for (int j = offsets_[static_cast<size_t>(u)]; j < offsets_[static_cast<size_t>(u) + 1]; ++j) {
      const int v = neighbors_[static_cast<size_t>(j)];
      const double nd = du + steps_[static_cast<size_t>(j)];
      if (nd < d(v)) {
        d(v) = nd;
        queue.push({nd, v});
      }
    }
  }
  return d;
}

// ---------------------------------------------------------------------------------------------

SplocResult computeSplocs(const Eigen::MatrixXd& X, const EntryDistance& distance,
                          const SplocOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const Index F = X.rows(), n = X.cols();
  const Index K = o.components;
  if (F < 1 || n < 1)
    throw Error("computeSplocs: data is empty (" + std::to_string(F) + " by " + std::to_string(n) +
                ")");
  if (distance.size() != n)
    throw Error("computeSplocs: data has " + std::to_string(n) + " entries but the distance has " +
                std::to_string(distance.size()));
  if (K < 1 || K > F || K > n)
    throw Error("computeSplocs: " + std::to_string(K) + " components need 1 <= K <= min(frames " +
                std::to_string(F) + ", entries " + std::to_string(n) + ")");
  if (o.iterations < 0 || o.admmIterations < 1 || o.threads < 1)
    throw Error("computeSplocs: iterations must be >= 0, admmIterations and threads >= 1");
  if (!(o.sparsity >= 0) || !(o.rho > 0) || !(o.minSupport_m > 0) ||
      !(o.maxSupport_m >= o.minSupport_m) || !(o.freeFraction > 0 && o.freeFraction < 1) ||
      !std::isfinite(o.maxSupport_m) || !std::isfinite(o.sparsity) || !std::isfinite(o.rho))
    throw Error(
        "computeSplocs: need sparsity >= 0, rho > 0, 0 < minSupport_m <= maxSupport_m < inf and "
        "0 < freeFraction < 1");
  requireFinite(X, "computeSplocs");

  const double normX2 = X.squaredNorm();
  const double lambda =
      o.sparsity * std::sqrt(normX2) * std::sqrt(static_cast<double>(F) / static_cast<double>(n));
  const double cutoff = o.maxSupport_m;

  SplocResult res;
  MatrixXd W = MatrixXd::Zero(F, K);
  MatrixXd C = MatrixXd::Zero(K, n);
  MatrixXd dist(K, n);

  // Greedy initialisation on the residual.
  {
    MatrixXd R = X;
    VectorXd norm2 = R.colwise().squaredNorm().transpose();
    std::vector<char> taken(static_cast<size_t>(n), 0);
    for (Index k = 0; k < K; ++k) {
      Index c = -1;
      for (Index i = 0; i < n; ++i)
        if (!taken[static_cast<size_t>(i)] && (c < 0 || norm2(i) > norm2(c))) c = i;
      taken[static_cast<size_t>(c)] = 1;
      res.centres.push_back(static_cast<int>(c));
      const VectorXd d = distance.from(static_cast<int>(c));
      if (d.size() != n || d.hasNaN() || d.minCoeff() < 0)
        throw Error("computeSplocs: distances from entry " + std::to_string(c) +
                    " are not n non-negative numbers");
      dist.row(k) = d.transpose();
      VectorXd w = R.col(c);
      const double a = w.cwiseAbs().maxCoeff();
      if (a <= 0) continue;  // the residual vanished: a zero component
      w /= a;
      std::vector<Index> support;
      for (Index i = 0; i < n; ++i)
        if (d(i) < cutoff) support.push_back(i);
      const double w2 = w.squaredNorm();
      double c2 = 0;
      for (const Index i : support) {
        C(k, i) = w.dot(R.col(i)) / w2;
        c2 += C(k, i) * C(k, i);
      }
      if (c2 <= 0) continue;
      w.setZero();
      for (const Index i : support) w += C(k, i) * R.col(i);
      w /= c2;
      const double s = w.cwiseAbs().maxCoeff();
      if (s <= 0) {
        for (const Index i : support) C(k, i) = 0;
        continue;
      }
      w /= s;
      for (const Index i : support) {
        C(k, i) *= s;
        R.col(i) -= w * C(k, i);
        norm2(i) = R.col(i).squaredNorm();
      }
      W.col(k) = w;
    }
  }

  res.support_m.assign(static_cast<size_t>(K), o.maxSupport_m);
  if (o.adaptiveSupport) adaptSupports(C, dist, o, lambda, kInf, res.support_m);
  MatrixXd Lam;
  fillLambda(dist, res.support_m, o.freeFraction, cutoff, o.threads, Lam);

  Cross cross = crossTerms(X, C, o.threads);
  double l1 = weightedL1(C, Lam, o.threads);
  double E = energyOf(normX2, W, cross, lambda, l1);
  const double E0 = E;

  // ADMM state, warm-started across outer iterations.
  MatrixXd Z = C;
  MatrixXd U = MatrixXd::Zero(K, n);
  const double rho = o.rho;

  const auto loopStart = std::chrono::steady_clock::now();
  for (int it = 0; it < o.iterations; ++it) {
    // C-step: min ||X - W C||^2 + lambda sum Lam |C| by ADMM with the split C = Z.
    {
      const MatrixXd A = W.transpose() * W + rho * MatrixXd::Identity(K, K);
      const MatrixXd M = A.llt().solve(MatrixXd::Identity(K, K));
      const MatrixXd MWt = M * W.transpose();  // K by F
      const MatrixXd P = rho * M;
      const double tau = lambda / (2.0 * rho);
      forBlocks(n, o.threads, [&](int, Index b0, Index len) {
        MatrixXd B(K, len), T(K, len), Cb(K, len);
        B.noalias() = MWt * X.middleCols(b0, len);
        auto Zb = Z.middleCols(b0, len);
        auto Ub = U.middleCols(b0, len);
        for (int a = 0; a < o.admmIterations; ++a) {
          T = Zb - Ub;
          Cb = B;
          Cb.noalias() += P * T;
          for (Index j = 0; j < len; ++j)
            for (Index k = 0; k < K; ++k) {
              const double lam = Lam(k, b0 + j);
              const double v = Cb(k, j) + Ub(k, j);
              double z = 0;
              if (lam != kInf) {
                const double t = tau * lam;
                z = v > t ? v - t : (v < -t ? v + t : 0.0);
              }
              Zb(k, j) = z;
              Ub(k, j) = v - z;
            }
        }
      });
      Cross cz = crossTerms(X, Z, o.threads);
      const double l1z = weightedL1(Z, Lam, o.threads);
      const double Ez = energyOf(normX2, W, cz, lambda, l1z);
      if (Ez <= E) {
        C = Z;
        cross = std::move(cz);
        l1 = l1z;
        E = Ez;
      }
    }
    // W-step: least squares with |W| <= 1.
    {
      MatrixXd Wn = W;
      wStep(Wn, cross);
      const double Ew = energyOf(normX2, Wn, cross, lambda, l1);
      if (Ew <= E) {
        W = std::move(Wn);
        E = Ew;
      }
    }
    // Adaptive supports, kept only within the energy this iteration has gained (so that E never
    // rises from one iteration to the next).
    if (o.adaptiveSupport) {
      const double bound = res.energy.empty() ? E0 : res.energy.back();
      const std::vector<double> before = res.support_m;
      // A margin against rounding: the exact E below is summed in a different order.
      const double slack = (bound - E) - 1e-9 * std::abs(bound);
      adaptSupports(C, dist, o, lambda, std::max(slack, 0.0), res.support_m);
      if (res.support_m != before) {
        fillLambda(dist, res.support_m, o.freeFraction, cutoff, o.threads, Lam);
        const double l1s = weightedL1(C, Lam, o.threads);
        const double Es = energyOf(normX2, W, cross, lambda, l1s);
        if (Es <= bound) {
          l1 = l1s;
          E = Es;
        } else {
          res.support_m = before;
          fillLambda(dist, res.support_m, o.freeFraction, cutoff, o.threads, Lam);
        }
      }
    }
    res.energy.push_back(E);
    if (o.progress) o.progress(it, E);
  }
  const auto loopEnd = std::chrono::steady_clock::now();

  // Final refit: unconstrained least-squares weights, columns scaled to max |W(:, k)| = 1.
  {
    const MatrixXd Wt = cross.cc.completeOrthogonalDecomposition().solve(cross.xc.transpose());
    W = Wt.transpose();
    for (Index k = 0; k < K; ++k) {
      const double s = W.col(k).cwiseAbs().maxCoeff();
      if (s > 0) {
        W.col(k) /= s;
        C.row(k) *= s;
      }
    }
  }

  std::vector<Eigen::Triplet<double>> trip;
  for (Index i = 0; i < n; ++i)
    for (Index k = 0; k < K; ++k)
      if (C(k, i) != 0.0) trip.emplace_back(static_cast<int>(i), static_cast<int>(k), C(k, i));
  res.components.resize(n, K);
  res.components.setFromTriplets(trip.begin(), trip.end());
  res.components.makeCompressed();
  res.weights = std::move(W);
  const auto end = std::chrono::steady_clock::now();
  res.seconds = std::chrono::duration<double>(end - start).count();
  res.secondsPerIteration =
      o.iterations > 0 ? std::chrono::duration<double>(loopEnd - loopStart).count() / o.iterations
                       : 0.0;
  return res;
}

Eigen::MatrixXd splocWeights(const Eigen::SparseMatrix<double>& components,
                             const Eigen::MatrixXd& X) {
  if (X.cols() != components.rows())
    throw Error("splocWeights: data has " + std::to_string(X.cols()) +
                " entries but the components have " + std::to_string(components.rows()));
  requireFinite(X, "splocWeights");
  const MatrixXd xc = X * components;  // F by K
  const MatrixXd cc = MatrixXd(components.transpose() * components);
  const MatrixXd Wt = cc.completeOrthogonalDecomposition().solve(xc.transpose());
  return Wt.transpose();
}

}  // namespace panoman
