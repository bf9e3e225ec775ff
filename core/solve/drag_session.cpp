#include "core/solve/drag_session.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "core/base/error.h"
#include "core/geometry/rla.h"

namespace panoman {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

bool folded(double angleError) { return !(std::abs(angleError) <= std::numbers::pi / 2); }

/// Whether face f of V has zero or non-finite area.
bool degenerate(const Points& V, const Triangles& F, Index f) {
  const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  const double area2 = (b - a).cross(c - a).squaredNorm();
  return !(area2 > 0) || !std::isfinite(area2);
}

/// M's shell part (see the header): sum_e (1 / l_rest^2) L_e + w_e c_e c_e^T on the rest shape,
/// #V x #V with every diagonal entry present.
Eigen::SparseMatrix<double> isotropicShellMatrix(const ShellEnergy& energy, const Points& rest) {
  const Topology& topo = energy.topology();
  const auto& E = topo.edges();
  const auto& O = topo.edgeOpposite();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(topo.numEdges()) * 20);
  for (int e = 0; e < topo.numEdges(); ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    const double k = 1.0 / (energy.restLengths()[e] * energy.restLengths()[e]);
    t.emplace_back(v[0], v[0], k);
    t.emplace_back(v[1], v[1], k);
    t.emplace_back(v[0], v[1], -k);
    t.emplace_back(v[1], v[0], -k);
    // grad a_e = c ⊗ n on a flat hinge: wing heights h0, h1 and the feet s0, s1 of the opposite
    // vertices along the edge (as in core/solve/shell_energy.cpp's dihedral gradient).
    const Vec3 x1 = rest.row(v[0]), x2 = rest.row(v[1]), p0 = rest.row(v[2]), p1 = rest.row(v[3]);
    const Vec3 d = x2 - x1;
    const double dd = d.squaredNorm(), len = std::sqrt(dd);
    const double h0 = d.cross(p0 - x1).norm() / len, h1 = d.cross(p1 - x1).norm() / len;
    const double s0 = (p0 - x1).dot(d) / dd, s1 = (p1 - x1).dot(d) / dd;
    const double c[4] = {(1 - s0) / h0 + (1 - s1) / h1, s0 / h0 + s1 / h1, -1 / h0, -1 / h1};
    const double w = energy.bendWeights()[e];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) t.emplace_back(v[i], v[j], w * c[i] * c[j]);
  }
  Eigen::SparseMatrix<double> M(topo.numVertices(), topo.numVertices());
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

void requireTargets(const Topology& topo, const Points& rest, const VectorXd& rl,
                    const VectorXd& ra) {
  if (rest.rows() != topo.numVertices() || !rest.allFinite())
    throw Error("drag session: the rest shape must be " + std::to_string(topo.numVertices()) +
                " finite points");
  for (const auto& [x, name] : {std::pair{&rl, "RL"}, std::pair{&ra, "RA"}})
    if (x->size() != topo.numEdges() || !x->allFinite())
      throw Error(std::string("drag session: ") + name + " must be " +
                  std::to_string(topo.numEdges()) + " finite values");
}

}  // namespace

std::vector<int> invertedTriangles(const ShellEnergy& energy, const Points& V) {
  const Topology& topo = energy.topology();
  if (V.rows() != topo.numVertices()) throw Error("inverted triangles: wrong vertex count");
  const VectorXd a = computeDihedralAngles(topo, V);
  std::vector<char> bad(static_cast<std::size_t>(topo.numFaces()), 0);
  for (int e = 0; e < topo.numEdges(); ++e)
    if (folded(wrapAngle(a[e] - energy.targetAngles()[e])))
      for (int s = 0; s < 2; ++s) bad[static_cast<std::size_t>(topo.edgeFaces()(e, s))] = 1;
  std::vector<int> out;
  for (int f = 0; f < topo.numFaces(); ++f)
    if (bad[static_cast<std::size_t>(f)] || degenerate(V, topo.faces(), f)) out.push_back(f);
  return out;
}

struct DragSession::Impl {
  const Topology& topo;
  DragOptions options;
  ShellEnergy energy;
  Points V;
  std::vector<int> pinned;
  std::vector<DragHandle> moving;
  DragStats stats;

  Points rest;                     ///< rest shape M was built on
  Eigen::SparseMatrix<double> Ms;  ///< M's shell part
  Eigen::SparseMatrix<double> M;   ///< Ms + constraints + regularisation
  std::vector<Index> diag;         ///< value index of each diagonal entry (same in Ms and M)
  Eigen::CholmodSimplicialLLT<Eigen::SparseMatrix<double>> llt;

  // E, g = J^T r and the angle errors at V.
  ShellEnergyParts parts;
  VectorXd g, angleError;
  // L-BFGS pairs (s, y = change of g), oldest first from `first`, in a ring of options.history.
  std::vector<VectorXd> S, Y;
  std::vector<double> rho;
  int first = 0, count = 0;
  bool converged = false;
  // Where the line search goes on: 1 after a step, the next untried length when a call ran out of
  // time while backtracking. Restarting at 1 would never get past a step length that fails when
  // only one trial fits in a call (a slow or busy machine, a tiny budget, a big pull).
  double resumeStep = 1;
  // Expected costs (ms) of one evaluation and of one direction (two-loop and solve with M): the
  // larger of a running average and the last one, so that a slower machine is noticed at once.
  double evalMs = 0, directionMs = 0, evalAverage = 0, directionAverage = 0;
  std::optional<ShellSolver> solver;
  // Scratch.
  Eigen::MatrixXd rhs, sol;
  VectorXd z, gTrial, angleTrial;
  Points trial;

  Impl(const Topology& t, const Points& r, const DragOptions& o)
      : topo(t), options(o), energy(t, r) {}

  /// E, g and the angle errors at V; timed.
  void evaluate() {
    const auto t = Clock::now();
    parts = energy.gradient(V, g, &angleError);
    noteEval(msSince(t));
  }
  static void note(double ms, double& average, double& expected) {
    average = average > 0 ? 0.7 * average + 0.3 * ms : ms;
    expected = std::max(average, ms);
  }
  void noteEval(double ms) { note(ms, evalAverage, evalMs); }

  void buildShellMatrix(const Points& r) {
    rest = r;
    Ms = isotropicShellMatrix(energy, rest);
    diag.assign(static_cast<std::size_t>(Ms.cols()), -1);
    for (Index c = 0; c < Ms.outerSize(); ++c)
      for (Index k = Ms.outerIndexPtr()[c]; k < Ms.outerIndexPtr()[c + 1]; ++k)
        if (Ms.innerIndexPtr()[k] == c) diag[static_cast<std::size_t>(c)] = k;
    llt.analyzePattern(Ms);
    if (llt.info() != Eigen::Success) throw Error("drag session: CHOLMOD could not analyse M");
  }

  /// M = Ms + the constraints' lambda w_k + 1e-6 of the mean diagonal (M is singular without
  /// handles: translations), factorised.
  void factorize() {
    M = Ms;
    double mean = 0;
    for (Index k : diag) mean += Ms.valuePtr()[k];
    mean /= static_cast<double>(diag.size());
    for (Index k : diag) M.valuePtr()[k] += 1e-6 * mean;
    for (const PointConstraint& c : energy.constraints())
      for (const auto& [v, coef] : c.coefficients)
        M.valuePtr()[diag[static_cast<std::size_t>(v)]] += energy.lambda() * c.weight * coef * coef;
    llt.factorize(M);
    if (llt.info() != Eigen::Success) throw Error("drag session: M could not be factorised");
    clearHistory();
  }

  /// factorize(), evaluate() and the stats of a call that began at `start`.
  void refactor(Clock::time_point start) {
    factorize();
    evaluate();
    stats = {};
    stats.factorizations = 1;
    stats.energy = parts;
    stats.ms = msSince(start);
  }

  void clearHistory() {
    first = count = 0;
    converged = false;
    resumeStep = 1;
  }

  /// z = -H g, H the L-BFGS inverse Hessian on top of M^-1 (two-loop recursion).
  void direction() {
    const auto t = Clock::now();
    const int m = options.history;
    z = -g;
    std::vector<double> alpha(static_cast<std::size_t>(count));
    for (int i = count - 1; i >= 0; --i) {
      const int j = (first + i) % m;
      alpha[static_cast<std::size_t>(i)] =
          rho[static_cast<std::size_t>(j)] * S[static_cast<std::size_t>(j)].dot(z);
      z -= alpha[static_cast<std::size_t>(i)] * Y[static_cast<std::size_t>(j)];
    }
    const Index n = V.rows();
    rhs = Eigen::Map<const Points>(z.data(), n, 3);
    sol = llt.solve(rhs);
    Eigen::Map<Points>(z.data(), n, 3) = sol;
    for (int i = 0; i < count; ++i) {
      const int j = (first + i) % m;
      const double beta = rho[static_cast<std::size_t>(j)] * Y[static_cast<std::size_t>(j)].dot(z);
      z += (alpha[static_cast<std::size_t>(i)] - beta) * S[static_cast<std::size_t>(j)];
    }
    const double ms = msSince(t);
    note(ms, directionAverage, directionMs);
  }

  /// Adds the pair s = trial - V, y = gTrial - g, written straight into the ring's next slot
  /// (no allocation); a pair without positive curvature is skipped.
  void pushPair() {
    const int m = options.history;
    if (static_cast<int>(S.size()) < m) {
      S.resize(static_cast<std::size_t>(m));
      Y.resize(static_cast<std::size_t>(m));
      rho.resize(static_cast<std::size_t>(m));
    }
    if (count == m) {  // the slot of the oldest pair is overwritten
      first = (first + 1) % m;
      --count;
    }
    const auto j = static_cast<std::size_t>((first + count) % m);
    S[j] = Eigen::Map<const VectorXd>(trial.data(), trial.size()) -
           Eigen::Map<const VectorXd>(V.data(), V.size());
    Y[j] = gTrial - g;
    const double sy = S[j].dot(Y[j]);
    if (!(sy > 1e-12 * S[j].norm() * Y[j].norm())) return;
    rho[j] = 1.0 / sy;
    ++count;
  }

  /// Whether the trial (its angle errors in angleTrial) folds a hinge not folded now or makes a
  /// degenerate triangle.
  bool foldsSomething() const {
    for (Index e = 0; e < angleTrial.size(); ++e)
      if (folded(angleTrial[e]) && !folded(angleError[e])) return true;
    for (Index f = 0; f < topo.numFaces(); ++f)
      if (degenerate(trial, topo.faces(), f) && !degenerate(V, topo.faces(), f)) return true;
    return false;
  }

  /// One L-BFGS iteration within the deadline; false when it took no step.
  enum class Step { kTaken, kNoTime, kNoDescent };
  Step iterate(Clock::time_point start, double budget_ms) {
    const double margin = 1.1;  // the estimates are averages: keep some room
    if (msSince(start) + margin * (directionMs + evalMs) > budget_ms) return Step::kNoTime;
    direction();
    double slope = g.dot(z);  // directional derivative of E / 2 along z
    if (!(slope < 0)) {
      clearHistory();
      direction();
      slope = g.dot(z);
      if (!(slope < 0)) return Step::kNoDescent;
    }
    const double f = parts.total();
    const double minStep = std::ldexp(1.0, -29);  // 30 halvings from 1
    double a = resumeStep;
    for (int attempt = 0; a >= minStep; ++attempt, a *= 0.5) {
      // The first trial was in the estimate that let this iteration start.
      if (attempt > 0 && msSince(start) + margin * evalMs > budget_ms) {
        resumeStep = a;  // the direction is the same at the next call unless something changes
        return Step::kNoTime;
      }
      trial = V + a * Eigen::Map<const Points>(z.data(), V.rows(), 3);
      const auto t = Clock::now();
      const ShellEnergyParts next = energy.gradient(trial, gTrial, &angleTrial);
      noteEval(msSince(t));
      ++stats.evaluations;
      // Armijo on E: E(x + a z) <= E(x) + 1e-4 a dE.z, dE = 2 g.
      if (!std::isfinite(next.total()) || next.total() > f + 2e-4 * a * slope || foldsSomething())
        continue;
      pushPair();
      V.swap(trial);
      g.swap(gTrial);
      angleError.swap(angleTrial);
      parts = next;
      ++stats.iterations;
      resumeStep = 1;
      if (f - next.total() <= options.relativeTolerance * f) converged = true;
      return Step::kTaken;
    }
    resumeStep = 1;
    return Step::kNoDescent;
  }
};

DragSession::DragSession(const Topology& topo, const Points& rest, const VectorXd& rl,
                         const VectorXd& ra, const Points& start, const DragOptions& options) {
  if (!(options.lambda > 0) || !std::isfinite(options.lambda) || !(options.pinWeight > 0) ||
      !std::isfinite(options.pinWeight) || !(options.handleWeight > 0) ||
      !std::isfinite(options.handleWeight) || options.history < 1 ||
      !(options.relativeTolerance >= 0))
    throw Error("drag session: lambda and the weights must be positive and finite, history >= 1");
  requireTargets(topo, rest, rl, ra);
  if (start.rows() != topo.numVertices() || !start.allFinite())
    throw Error("drag session: the start mesh must be " + std::to_string(topo.numVertices()) +
                " finite points");
  impl_ = std::make_unique<Impl>(topo, rest, options);
  Impl& s = *impl_;
  s.energy.setTargets(rest, rl, ra);
  s.energy.setConstraints({}, options.lambda);
  s.V = start;
  s.buildShellMatrix(rest);
  s.factorize();
  s.evaluate();
  s.direction();  // measures a solve
  s.stats.energy = s.parts;
}

DragSession::~DragSession() = default;
DragSession::DragSession(DragSession&&) noexcept = default;
DragSession& DragSession::operator=(DragSession&&) noexcept = default;

void DragSession::setTargets(const Points& rest, const VectorXd& rl, const VectorXd& ra) {
  Impl& s = *impl_;
  requireTargets(s.topo, rest, rl, ra);
  const auto start = Clock::now();
  s.energy.setTargets(rest, rl, ra);
  if (rest != s.rest) s.buildShellMatrix(rest);
  s.refactor(start);
}

void DragSession::setHandles(const std::vector<int>& pinned,
                             const std::vector<DragHandle>& moving) {
  Impl& s = *impl_;
  const int nv = s.topo.numVertices();
  const std::string range = ", out of range [0, " + std::to_string(nv) + ")";
  auto entry = [](const char* kind, std::size_t k, int v) {
    std::string what = "drag session: ";
    what += kind;
    what += std::to_string(k);
    what += " (vertex ";
    what += std::to_string(v);
    what += ")";
    return what;
  };
  // Who uses each vertex: 0 none, k + 1 pinned entry k, -(k + 1) moving handle k.
  std::vector<int> owner(static_cast<std::size_t>(nv), 0);
  for (std::size_t k = 0; k < pinned.size(); ++k) {
    const int v = pinned[k];
    const std::string what = entry("pinned entry ", k, v);
    if (v < 0 || v >= nv) throw Error(what + range);
    int& o = owner[static_cast<std::size_t>(v)];
    if (o != 0) throw Error(what + " is also pinned entry " + std::to_string(o - 1));
    o = static_cast<int>(k) + 1;
  }
  for (std::size_t k = 0; k < moving.size(); ++k) {
    const int v = moving[k].vertex;
    const std::string what = entry("moving handle ", k, v);
    if (v < 0 || v >= nv) throw Error(what + range);
    if (!moving[k].target.allFinite()) throw Error(what + " has a target that is not finite");
    int& o = owner[static_cast<std::size_t>(v)];
    if (o > 0) throw Error(what + " is also pinned (pinned entry " + std::to_string(o - 1) + ")");
    if (o < 0) throw Error(what + " is also moved by moving handle " + std::to_string(-o - 1));
    o = -static_cast<int>(k) - 1;
  }
  const auto start = Clock::now();
  std::vector<PointConstraint> c;
  c.reserve(pinned.size() + moving.size());
  for (int v : pinned) {
    std::string name = "pinned vertex ";
    name += std::to_string(v);
    c.push_back({{{v, 1.0}}, s.V.row(v).transpose(), s.options.pinWeight, name});
  }
  for (const DragHandle& h : moving) {
    std::string name = "moving vertex ";
    name += std::to_string(h.vertex);
    c.push_back({{{h.vertex, 1.0}}, h.target, s.options.handleWeight, name});
  }
  s.energy.setConstraints(std::move(c), s.options.lambda);
  s.pinned = pinned;
  s.moving = moving;
  s.refactor(start);
}

void DragSession::moveHandle(int k, const Eigen::Vector3d& target) {
  Impl& s = *impl_;
  if (k < 0 || k >= static_cast<int>(s.moving.size()))
    throw Error("drag session: moving handle " + std::to_string(k) + " does not exist (there are " +
                std::to_string(s.moving.size()) + ")");
  if (!target.allFinite())
    throw Error("drag session: the target of moving handle " + std::to_string(k) + " (vertex " +
                std::to_string(s.moving[static_cast<std::size_t>(k)].vertex) + ") is not finite");
  // E_C changes by a linear and a constant term: update E and g in place (no evaluation).
  const int ck = static_cast<int>(s.pinned.size()) + k;
  const PointConstraint& c = s.energy.constraints()[static_cast<std::size_t>(ck)];
  const double w = s.energy.lambda() * c.weight;
  Vec3 p = -c.target;
  for (const auto& [v, coef] : c.coefficients) p += coef * s.V.row(v).transpose();
  const Vec3 shift = c.target - target;  // p becomes p + shift
  s.parts.constraint += w * ((p + shift).squaredNorm() - p.squaredNorm());
  for (const auto& [v, coef] : c.coefficients) s.g.segment<3>(3 * v) += w * coef * shift;
  s.energy.setConstraintTarget(ck, target);
  s.moving[static_cast<std::size_t>(k)].target = target;
  s.converged = false;
}

const Points& DragSession::update(double budget_ms) {
  Impl& s = *impl_;
  if (!(budget_ms > 0) || !std::isfinite(budget_ms))
    throw Error("drag session: the time budget must be a positive number of ms, got " +
                std::to_string(budget_ms));
  const auto start = Clock::now();
  s.stats = {};
  while (!s.converged) {
    const Impl::Step step = s.iterate(start, budget_ms);
    if (step == Impl::Step::kNoTime) {
      // Nothing fitted: the estimates may be stale (one slow evaluation on a busy machine), and
      // only a step would renew them, so let them decay — a later call then tries again.
      if (s.stats.evaluations == 0)
        for (double* x : {&s.evalMs, &s.evalAverage, &s.directionMs, &s.directionAverage})
          *x *= 0.7;
      break;
    }
    if (step == Impl::Step::kNoDescent) s.converged = true;
  }
  s.stats.converged = s.converged;
  s.stats.energy = s.parts;
  s.stats.ms = msSince(start);
  return s.V;
}

ShellSolveOptions DragSession::refineOptions() {
  ShellSolveOptions o;
  o.maxIterations = 5;
  o.budget_ms = 1000;
  o.damping = 1e-8;
  o.relativeTolerance = 1e-7;
  return o;
}

const Points& DragSession::refine(const ShellSolveOptions& options) {
  Impl& s = *impl_;
  const auto start = Clock::now();
  if (!s.solver) s.solver.emplace(s.energy);
  s.trial = s.V;
  const ShellSolveReport rep = s.solver->solve(s.trial, options);
  s.energy.gradient(s.trial, s.gTrial, &s.angleTrial);
  if (!s.foldsSomething()) s.V.swap(s.trial);
  s.evaluate();
  s.clearHistory();
  s.stats = {};
  s.stats.iterations = rep.iterations;
  s.stats.factorizations = rep.factorizations;
  s.stats.converged = rep.converged;
  s.stats.energy = s.parts;
  s.stats.ms = msSince(start);
  return s.V;
}

const Points& DragSession::mesh() const { return impl_->V; }
ShellEnergyParts DragSession::energy() const { return impl_->energy.energy(impl_->V); }
const ShellEnergy& DragSession::shellEnergy() const { return impl_->energy; }
const DragStats& DragSession::lastStats() const { return impl_->stats; }
const std::vector<int>& DragSession::pinned() const { return impl_->pinned; }
const std::vector<DragHandle>& DragSession::moving() const { return impl_->moving; }

}  // namespace panoman
