#pragma once
// Damped Gauss-Newton (Levenberg-Marquardt) on the vertices for the discrete-shell energy
// (core/solve/shell_energy.h; paper §5.3). Each step solves
//     (J^T J + mu D) dx = -J^T r,    D = diag(J^T J) + a small floor
// by sparse Cholesky (CHOLMOD supernodal through Eigen). The pattern of J^T J is fixed by the
// topology and the constraint vertices, so the symbolic analysis is done once per pattern and
// reused across iterations and across calls; only the numeric factorisation is repeated.
//
// ShellSolveOptions::solver = Solver::Ceres hands the same problem to Ceres instead
// (shell_solver_ceres.cpp): one residual block per edge (its stretch and bend rows) and per
// constraint, each vertex a parameter block, the energy's analytic Jacobian
// (ShellEnergy::jacobian) as the cost functions' derivatives, Levenberg-Marquardt with
// SPARSE_NORMAL_CHOLESKY on SuiteSparse. It is kept for the comparison of `panoman bench`
// (docs/measurements.md); the own solver is the default.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include "core/base/solver_choice.h"
#include "core/geometry/mesh.h"
#include "core/solve/shell_energy.h"

namespace panoman {

struct ShellSolveOptions {
  int maxIterations = 10;
  /// Stop when a step lowers the energy by less than this fraction of it.
  double relativeTolerance = 1e-5;
  /// Initial damping mu (relative to diag(J^T J)); grows 10x on a rejected step, shrinks 3x on
  /// an accepted one.
  double damping = 1e-4;
  /// Wall-clock budget in ms (0: none): no new iteration starts after it is spent.
  double budget_ms = 0;
  Solver solver = Solver::Own;
};

struct ShellSolveReport {
  int iterations = 0;       ///< accepted steps
  int factorizations = 0;   ///< numeric factorisations (rejected steps included; Ceres: linear solves)
  ShellEnergyParts initial, final;
  double seconds = 0;
  double assemble_ms = 0, factor_ms = 0, solve_ms = 0;  ///< summed over the iterations
  bool converged = false;   ///< stopped by the tolerance, not by the caps
};

/// The minimisation of ShellSolver::solve by Ceres (options.solver is not read); the same
/// guarantee: V's energy never rises. assemble_ms holds Ceres' residual and Jacobian evaluation,
/// factor_ms its linear solves (factorisation and solve), solve_ms 0.
ShellSolveReport solveShellCeres(const ShellEnergy& energy, Points& V, const ShellSolveOptions& options = {});

class ShellSolver {
 public:
  /// `energy` must outlive the solver; its targets and constraints may change between calls.
  explicit ShellSolver(const ShellEnergy& energy);
  ~ShellSolver();
  ShellSolver(ShellSolver&&) noexcept;
  ShellSolver& operator=(ShellSolver&&) noexcept;
  /// Improves V (#V by 3) in place; never returns a V with a higher energy than it was given.
  ShellSolveReport solve(Points& V, const ShellSolveOptions& options = {});
  /// How many symbolic analyses were made (one per constraint pattern).
  int analyses() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoman
