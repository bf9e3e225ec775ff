#pragma once
// Sparse localized deformation components (Neumann et al. 2013) of data that lives on mesh edges
// (RL or RA vectors, one scalar per edge per frame), with an adaptive support radius per component
// (after Liu et al. 2019): large-scale motions get large supports, fingers and lids small ones.
//
// Problem: X (F frames by n entries, centred) ~ W C with W (F by K) and C (K by n), minimising
//   E(W, C) = ||X - W C||_F^2 + lambda * sum_k sum_i Lambda_k(i) |C_k(i)|
// subject to |W(f, k)| <= 1 (which fixes the scale ambiguity between W and C). The spatially
// varying L1 weights are
//   Lambda_k(i) = clamp((d_k(i) - d_min_k) / (d_max_k - d_min_k), 0, 1),  d_min_k = f * d_max_k,
// with d_k(i) the distance (m) from entry i to component k's centre, d_max_k = support_m[k] and
// f = SplocOptions::freeFraction: entries near the centre are free, entries beyond d_max_k are
// fully penalised, and entries at d_k(i) >= maxSupport_m are forced to 0 (hard locality).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"

namespace panoman {

/// Distances (m) from one entry (an edge, for RL / RA data) to all n entries.
class EntryDistance {
 public:
  virtual ~EntryDistance() = default;
  /// Number of entries n.
  virtual int size() const = 0;
  /// n distances (m) from `entry` (in [0, n)) to every entry; 0 at `entry`, +infinity where
  /// unreachable, never NaN. Throws Error if `entry` is out of range.
  virtual Eigen::VectorXd from(int entry) const = 0;
};

/// Geodesic distance between edges, approximated by shortest paths on the edge-midpoint graph:
/// two edges are adjacent when they share a face, the step between them costs the distance (m)
/// between their midpoints. One Dijkstra per call, O(#E log #E).
class EdgeGeodesicDistance final : public EntryDistance {
 public:
  /// V  topo.numVertices() by 3 positions (m). Throws Error if the row count differs.
  EdgeGeodesicDistance(const Topology& topo, const Points& V);
  int size() const override { return static_cast<int>(offsets_.size()) - 1; }
  Eigen::VectorXd from(int entry) const override;

 private:
  std::vector<int> offsets_;    ///< #E + 1 CSR offsets into neighbors_ / steps_
  std::vector<int> neighbors_;  ///< edges sharing a face with each edge
  std::vector<double> steps_;   ///< midpoint distances (m) to those edges
};

struct SplocOptions {
  int components = 50;      ///< K, in [1, min(F, n)]
  int iterations = 10;      ///< outer (C-step, W-step) iterations, >= 0
  int admmIterations = 10;  ///< ADMM iterations per C-step, >= 1
  /// Relative L1 weight: lambda = sparsity * ||X||_F * sqrt(F / n), i.e. sparsity times F times
  /// the RMS entry of X, so that a component's soft threshold is about sparsity times the RMS
  /// entry whatever the scale and size of X. >= 0.
  double sparsity = 0.01;
  double minSupport_m = 0.02;  ///< smallest adaptive support radius d_max_k (m), > 0
  /// Largest support radius (m), >= minSupport_m: the support of every component when
  /// adaptiveSupport is off, and the hard cut-off beyond which component entries are 0.
  double maxSupport_m = 0.3;
  /// After the initialisation and after every outer iteration, propose for each component
  /// d_max_k = (distance holding 95 % of sum |C_k|) / freeFraction, clamped to
  /// [minSupport_m, maxSupport_m], so that this mass lies in the free zone. After the
  /// initialisation all proposals are taken; after an iteration they are taken in component order
  /// as long as E stays at or below its value before the iteration (growth lowers E and always
  /// passes; shrinking spends what the iteration gained). When false, d_max_k = maxSupport_m.
  bool adaptiveSupport = true;
  double freeFraction = 0.5;  ///< d_min_k / d_max_k, in (0, 1)
  double rho = 10.0;          ///< ADMM penalty, > 0: the C-update solves (W^T W + rho I) C = ...
  /// Worker threads (>= 1). Work is split into fixed column blocks reduced in a fixed order, so
  /// the result is bit-identical for every thread count.
  int threads = 2;
  /// Called after each outer iteration with its index (0-based) and energy E.
  std::function<void(int iter, double energy)> progress;
};

struct SplocResult {
  /// F by K weights. After the last iteration they are refit by unconstrained least squares and
  /// each column scaled to max |W(:, k)| = 1 (the scale moved into component k), so
  /// splocWeights(components, X) reproduces them.
  Eigen::MatrixXd weights;
  Eigen::SparseMatrix<double> components;  ///< n by K (CSC): column k is component k
  std::vector<int> centres;                ///< K centre entries, in [0, n), distinct
  std::vector<double> support_m;           ///< K support radii d_max_k (m)
  /// E(W, C) after each outer iteration (before the final refit), with the supports in force
  /// after it. Non-increasing, with or without adaptive supports.
  std::vector<double> energy;
  double seconds = 0;              ///< wall time of the whole computation (s)
  double secondsPerIteration = 0;  ///< mean wall time of one outer iteration (s)
};

/// Sparse localized components of X (F by n, already centred), with distances between entries
/// from `distance` (distance.size() == n). Greedy initialisation: component k is centred on the
/// entry with the largest residual norm over frames, C_k is the residual's projection on that
/// entry's time series restricted to d < maxSupport_m, W_k its least-squares weights. Then
/// `iterations` times: a C-step by ADMM (one K by K Cholesky, dense K by n updates; Z-step a
/// weighted soft threshold), a W-step by block-coordinate descent with |W| <= 1, and the support
/// update. Each step is kept only if it does not raise E. Throws Error on bad options, K > F or K >
/// n, non-finite X, or distance.size() != n.
SplocResult computeSplocs(const Eigen::MatrixXd& X, const EntryDistance& distance,
                          const SplocOptions& options);

/// Least-squares weights of data in fixed components (for evaluation).
///   components  n by K (as SplocResult::components);  X  F by n, centred like the training data
/// Returns F by K, argmin_W ||X - W components^T||_F (minimum-norm if components are dependent).
/// Throws Error if X.cols() != n or X is not finite.
Eigen::MatrixXd splocWeights(const Eigen::SparseMatrix<double>& components,
                             const Eigen::MatrixXd& X);

}  // namespace panoman
