// The shell energy of Eq. 6-8 and 11 (core/solve/shell_energy.h) minimised by Ceres, for the
// comparison with the own Gauss-Newton (core/solve/shell_solver.cpp).
#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>
#include <vector>

#include "core/base/error.h"
#include "core/solve/shell_solver.h"

namespace panoman {
namespace {

using RowJacobian = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// r(V) and its analytic Jacobian J(V) for the whole mesh, computed once per point Ceres
/// evaluates (V is the parameter memory: Ceres writes each point there before calling back),
/// from which every residual block takes its rows.
class ShellCache final : public ceres::EvaluationCallback {
 public:
  ShellCache(const ShellEnergy& e, const Points& V) : energy_(e), V_(V) {}
  void PrepareForEvaluation(bool jacobians, bool newPoint) override {
    if (newPoint || r.size() == 0) {
      r = energy_.residuals(V_);
      haveJ_ = false;
    }
    if (jacobians && !haveJ_) {
      J = energy_.jacobian(V_);
      haveJ_ = true;
    }
  }
  Eigen::VectorXd r;
  RowJacobian J;

 private:
  const ShellEnergy& energy_;
  const Points& V_;
  bool haveJ_ = false;
};

/// Rows `rows` of r and J over the vertices `vertices` (distinct; one parameter block of 3 each).
class ShellRows final : public ceres::CostFunction {
 public:
  ShellRows(const ShellCache& cache, std::vector<int> rows, std::vector<int> vertices)
      : cache_(cache), rows_(std::move(rows)), vertices_(std::move(vertices)) {
    set_num_residuals(static_cast<int>(rows_.size()));
    mutable_parameter_block_sizes()->assign(vertices_.size(), 3);
  }
  bool Evaluate(double const* const*, double* r, double** J) const override {
    const int n = static_cast<int>(rows_.size());
    for (int i = 0; i < n; ++i) r[i] = cache_.r[rows_[static_cast<std::size_t>(i)]];
    if (J == nullptr) return true;
    for (std::size_t b = 0; b < vertices_.size(); ++b)
      if (J[b] != nullptr) std::fill(J[b], J[b] + 3 * n, 0.0);
    for (int i = 0; i < n; ++i)
      for (RowJacobian::InnerIterator it(cache_.J, rows_[static_cast<std::size_t>(i)]); it; ++it) {
        const int v = static_cast<int>(it.col() / 3);
        const std::size_t b = static_cast<std::size_t>(
            std::find(vertices_.begin(), vertices_.end(), v) - vertices_.begin());
        if (b < vertices_.size() && J[b] != nullptr) J[b][3 * i + it.col() % 3] = it.value();
      }
    return true;
  }

 private:
  const ShellCache& cache_;
  std::vector<int> rows_, vertices_;
};

}  // namespace

ShellSolveReport solveShellCeres(const ShellEnergy& energy, Points& V, const ShellSolveOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const Topology& topo = energy.topology();
  if (V.rows() != topo.numVertices() || !V.allFinite())
    throw Error("shell solver: the start mesh must be " + std::to_string(topo.numVertices()) +
                " finite points");
  ShellSolveReport rep;
  rep.initial = energy.energy(V);
  ShellCache cache(energy, V);
  ceres::Problem::Options po;
  po.evaluation_callback = &cache;
  ceres::Problem problem(po);
  auto block = [&](int v) { return V.data() + 3 * static_cast<Eigen::Index>(v); };
  const int ne = topo.numEdges();
  for (int e = 0; e < ne; ++e) {
    // Rows of edge e: its stretch (over its two end points) and its bend (over all four).
    std::vector<int> verts = {topo.edges()(e, 0), topo.edges()(e, 1), topo.edgeOpposite()(e, 0),
                              topo.edgeOpposite()(e, 1)};
    std::vector<double*> blocks;
    for (int v : verts) blocks.push_back(block(v));
    problem.AddResidualBlock(new ShellRows(cache, {e, ne + e}, std::move(verts)), nullptr, blocks);
  }
  const std::vector<PointConstraint>& cons = energy.constraints();
  for (std::size_t k = 0; k < cons.size(); ++k) {
    std::vector<int> verts;
    std::vector<double*> blocks;
    for (const auto& [v, c] : cons[k].coefficients) {
      verts.push_back(v);
      blocks.push_back(block(v));
    }
    if (verts.empty()) continue;
    const int row = 2 * ne + 3 * static_cast<int>(k);
    problem.AddResidualBlock(new ShellRows(cache, {row, row + 1, row + 2}, std::move(verts)),
                             nullptr, blocks);
  }
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = std::max(1, o.maxIterations);
  so.function_tolerance = o.relativeTolerance;
  so.gradient_tolerance = 0;
  so.parameter_tolerance = 0;
  // Ceres' LM damps with diag(J^T J) / radius: the own solver's mu D with mu = 1 / radius.
  so.initial_trust_region_radius = 1.0 / std::max(o.damping, 1e-12);
  if (o.budget_ms > 0) so.max_solver_time_in_seconds = o.budget_ms / 1e3;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  rep.iterations = summary.num_successful_steps;
  rep.factorizations = summary.num_linear_solves;
  rep.assemble_ms = 1e3 * (summary.residual_evaluation_time_in_seconds +
                           summary.jacobian_evaluation_time_in_seconds);
  rep.factor_ms = 1e3 * summary.linear_solver_time_in_seconds;
  rep.final = energy.energy(V);
  rep.converged = summary.termination_type == ceres::CONVERGENCE;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

}  // namespace panoman
