#include "core/solve/shell_solver.h"

#include <Eigen/CholmodSupport>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/base/error.h"

namespace panoman {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

}  // namespace

struct ShellSolver::Impl {
  const ShellEnergy& energy;
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
  int analyzedVersion = -1;
  int analyses = 0;
  Eigen::SparseMatrix<double> H, A;
  std::vector<Eigen::Index> diag;  ///< value index of each diagonal entry of H's pattern
  Eigen::VectorXd g;
  double mu = -1;  ///< damping carried between calls (warm start), < 0: not yet set

  explicit Impl(const ShellEnergy& e) : energy(e) {}

  void analyze() {
    const Eigen::SparseMatrix<double>& P = energy.pattern();
    A = P;
    diag.assign(static_cast<std::size_t>(P.cols()), -1);
    for (Eigen::Index c = 0; c < P.outerSize(); ++c)
      for (Eigen::Index k = P.outerIndexPtr()[c]; k < P.outerIndexPtr()[c + 1]; ++k)
        if (P.innerIndexPtr()[k] == c) diag[static_cast<std::size_t>(c)] = k;
    llt.analyzePattern(A);
    if (llt.info() != Eigen::Success) throw Error("shell solver: CHOLMOD could not analyse the system");
    analyzedVersion = energy.patternVersion();
    ++analyses;
  }
};

ShellSolver::ShellSolver(const ShellEnergy& energy) : impl_(std::make_unique<Impl>(energy)) {}
ShellSolver::~ShellSolver() = default;
ShellSolver::ShellSolver(ShellSolver&&) noexcept = default;
ShellSolver& ShellSolver::operator=(ShellSolver&&) noexcept = default;
int ShellSolver::analyses() const { return impl_->analyses; }

ShellSolveReport ShellSolver::solve(Points& V, const ShellSolveOptions& o) {
  Impl& s = *impl_;
  const auto start = Clock::now();
  if (V.rows() != s.energy.topology().numVertices() || !V.allFinite())
    throw Error("shell solver: the start mesh must be " +
                std::to_string(s.energy.topology().numVertices()) + " finite points");
  if (o.solver == Solver::Ceres) return solveShellCeres(s.energy, V, o);
  if (s.analyzedVersion != s.energy.patternVersion()) s.analyze();
  ShellSolveReport rep;
  auto t = Clock::now();
  ShellEnergyParts cur = s.energy.normalEquations(V, s.H, s.g);
  rep.assemble_ms += msSince(t);
  rep.initial = cur;
  if (s.mu < 0) s.mu = o.damping;
  s.mu = std::max(s.mu, o.damping);
  const Eigen::Index n = s.H.rows();
  Points trial(V.rows(), 3);
  for (int it = 0; it < o.maxIterations; ++it) {
    if (o.budget_ms > 0 && msSince(start) >= o.budget_ms) break;
    double meanDiag = 0;
    for (Eigen::Index c = 0; c < n; ++c) meanDiag += s.H.valuePtr()[s.diag[static_cast<std::size_t>(c)]];
    meanDiag = std::max(meanDiag / static_cast<double>(n), 1e-300);
    bool accepted = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      t = Clock::now();
      std::copy(s.H.valuePtr(), s.H.valuePtr() + s.H.nonZeros(), s.A.valuePtr());
      for (Eigen::Index c = 0; c < n; ++c) {
        double& d = s.A.valuePtr()[s.diag[static_cast<std::size_t>(c)]];
        d += s.mu * (d + 1e-6 * meanDiag);
      }
      s.llt.factorize(s.A);
      rep.factor_ms += msSince(t);
      ++rep.factorizations;
      if (s.llt.info() != Eigen::Success) {
        s.mu *= 10;
        continue;
      }
      t = Clock::now();
      const Eigen::VectorXd dx = s.llt.solve(-s.g);
      rep.solve_ms += msSince(t);
      for (Eigen::Index i = 0; i < V.rows(); ++i)
        trial.row(i) = V.row(i) + dx.segment<3>(3 * i).transpose();
      const ShellEnergyParts next = trial.allFinite() ? s.energy.energy(trial) : ShellEnergyParts{
          std::numeric_limits<double>::infinity(), 0, 0};
      if (next.total() < cur.total()) {
        const double gain = (cur.total() - next.total()) / std::max(cur.total(), 1e-300);
        V.swap(trial);
        s.mu = std::max(o.damping, s.mu / 3);
        accepted = true;
        ++rep.iterations;
        t = Clock::now();
        cur = s.energy.normalEquations(V, s.H, s.g);
        rep.assemble_ms += msSince(t);
        if (gain < o.relativeTolerance) rep.converged = true;
      } else {
        s.mu *= 10;
      }
    }
    if (!accepted) {
      rep.converged = true;  // no descent left at any damping: a (local) minimum
      break;
    }
    if (rep.converged) break;
  }
  rep.final = cur;
  rep.seconds = msSince(start) / 1e3;
  return rep;
}

}  // namespace panoman
