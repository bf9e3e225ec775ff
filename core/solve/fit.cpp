#include "core/solve/fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <cstdio>
#include <sstream>

#include "core/base/error.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"
#include "core/model/theta_mlp.h"
#include "core/solve/arap.h"
#include "core/solve/shell_solver.h"

namespace panoman {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace

struct Fitter::Impl {
  const PanoManModel& model;
  Topology topo;
  ShellEnergy energy;
  ShellSolver solver;
  ArapDeformer arap;
  ModelEvaluator evaluator;
  std::vector<std::vector<std::pair<int, double>>> jointRows;  ///< regressor rows
  std::vector<char> finger;  ///< joints below a wrist (the hand gestures' joints)
  /// Per kind and group: M^T W (K x #E) and M^T W M (K x K), W = 1 (RL) or w_e (RA).
  Eigen::SparseMatrix<double, Eigen::RowMajor> MtW[kModelKinds][kModelGroups];
  MatrixXd MtWM[kModelKinds][kModelGroups];
  VectorXd weight[kModelKinds];

  explicit Impl(const PanoManModel& m)
      : model(m),
        topo(m.faces, m.numVertices(), "model"),
        energy(topo, m.shapeMean),
        solver(energy),
        arap(topo, m.shapeMean),
        evaluator(m) {
    jointRows.resize(static_cast<std::size_t>(m.numJoints()));
    for (Index v = 0; v < m.jointRegressor.outerSize(); ++v)
      for (Eigen::SparseMatrix<double>::InnerIterator it(m.jointRegressor, v); it; ++it)
        if (it.value() != 0)
          jointRows[static_cast<std::size_t>(it.row())].emplace_back(static_cast<int>(v), it.value());
    finger.assign(static_cast<std::size_t>(m.numJoints()), 0);
    std::vector<char> hand(finger.size(), 0);
    for (int j = 0; j < m.numJoints(); ++j) {
      const int par = m.jointParents[static_cast<std::size_t>(j)];
      hand[static_cast<std::size_t>(j)] = m.jointNames[static_cast<std::size_t>(j)].rfind("wrist", 0) == 0 ||
                                          (par >= 0 && hand[static_cast<std::size_t>(par)]);
      finger[static_cast<std::size_t>(j)] = par >= 0 && hand[static_cast<std::size_t>(par)];
    }
    weight[kKindRl] = VectorXd::Ones(m.numEdges());
    weight[kKindRa] = energy.bendWeights();  // of the mean shape
    for (int k = 0; k < kModelKinds; ++k)
      for (int g = 0; g < kModelGroups; ++g) {
        const Eigen::SparseMatrix<double>& M = m.components[k][g].comp;
        MtW[k][g] = M.transpose() * weight[k].asDiagonal();
        MtWM[k][g] = MatrixXd(MtW[k][g] * M);
      }
  }

  std::vector<PointConstraint> constraints(const FitTargets& t) const {
    std::vector<PointConstraint> c;
    for (const FitPoint& p : t.points) {
      PointConstraint pc;
      pc.coefficients = p.vertex >= 0 ? std::vector<std::pair<int, double>>{{p.vertex, 1.0}}
                                      : jointRows[static_cast<std::size_t>(p.joint)];
      pc.target = p.position;
      pc.weight = p.weight;
      pc.name = p.name;
      c.push_back(std::move(pc));
    }
    return c;
  }

  /// The exact minimiser of E_S + E_B + kappa E_params over the beta of `group` (both kinds),
  /// V and every other weight fixed; the MLP correction is held at the current beta.
  void betaStep(int group, const Points& V, const Points& rest, const FitTargets& t,
                const FitOptions& o, ModelParams& p) const {
    const Rla x = computeRla(topo, rest, V);
    const VectorXd& r = evaluator.lastCorrection();  // R at the current beta (setTargets)
    const Index ne = model.numEdges();
    for (int k = 0; k < kModelKinds; ++k) {
      VectorXd y = (k == kKindRl ? x.rl : x.ra) - r.segment(k * ne, ne);
      for (int g = 0; g < kModelGroups; ++g) {
        y -= model.components[k][g].mean;
        if (g != group) y -= model.components[k][g].comp * p.beta[k][g];
      }
      MatrixXd A = MtWM[k][group];
      VectorXd b = MtW[k][group] * y;
      // A small pull towards the current weights keeps badly determined components (no target
      // near their support) where they are.
      const double ridge = kFitBetaRidge * std::max(1e-300, A.diagonal().mean());
      A.diagonal().array() += ridge;
      b += ridge * p.beta[k][group];
      for (const FitParam& q : t.params) {
        if (q.alpha || q.kind != k || q.group != group) continue;
        A(q.index, q.index) += o.paramWeight * q.weight;
        b[q.index] += o.paramWeight * q.weight * q.value;
      }
      p.beta[k][group] = A.ldlt().solve(b).cwiseMax(-kFitBetaLimit).cwiseMin(kFitBetaLimit);
    }
  }

  /// ARAP of V towards G onto the targets. A step that would fold the mesh (a target far out of
  /// reach pulls a spike that the local steps cannot unfold) is retried with the targets moved
  /// only halfway from where the mesh has them, up to three times; if every try folds, V stays.
  /// Returns the fraction of the way to the targets that was taken (1, 0.5, 0.25, 0.125 or 0).
  double arapTowards(const Points& G, Points& V, const Points& rest,
                     const std::vector<PointConstraint>& cons, int iterations) {
    if (cons.empty()) return 1.0;
    double s = 1.0;
    for (int attempt = 0; attempt < 4; ++attempt, s *= 0.5) {
      Points trial = V;
      for (std::size_t k = 0; k < cons.size(); ++k) {
        Eigen::Vector3d q = Eigen::Vector3d::Zero();
        for (const auto& [v, w] : cons[k].coefficients) q += w * V.row(v).transpose();
        arap.setConstraintTarget(static_cast<int>(k), q + s * (cons[k].target - q));
      }
      arap.solve(G, trial, iterations);
      if (trial.allFinite() && invertedTriangleFraction(topo, rest, trial) <= kFitMaxFolds) {
        V = std::move(trial);
        return s;
      }
    }
    return 0.0;
  }

  /// The energy's targets: the model's RL, RA for p (and its correction, for betaStep).
  void setTargets(const Points& rest, const ModelParams& p, bool restChanged) {
    const Rla& x = evaluator.blend(p);
    if (restChanged)
      energy.setTargets(rest, x.rl, x.ra);
    else
      energy.setTargets(x.rl, x.ra);
  }
};

Fitter::Fitter(const PanoManModel& model) : impl_(std::make_unique<Impl>(model)) {}
Fitter::~Fitter() = default;

FitReport Fitter::fit(const FitTargets& t, const FitOptions& o) {
  Impl& s = *impl_;
  const PanoManModel& m = s.model;
  const auto start = Clock::now();
  if (t.points.empty() && t.params.empty()) throw Error("fit: no targets");
  for (const FitPoint& p : t.points)
    if ((p.vertex >= 0) == (p.joint >= 0) || p.vertex >= m.numVertices() || p.joint >= m.numJoints() ||
        !p.position.allFinite() || !std::isfinite(p.weight) || p.weight < 0)
      throw Error("fit: bad point target '" + p.name + "'");
  FitReport rep;

  // 1. IK.
  auto t0 = Clock::now();
  ModelParams p = neutralParams(m);
  IkResult ik;
  std::vector<IkTarget> ikTargets;
  if (!t.points.empty()) {
    for (const FitPoint& q : t.points) ikTargets.push_back({q.joint, q.vertex, q.position, q.weight});
    ik = solveIk(m, ikTargets, o.ik);
    // Joints no target sees, as the pose prior has them for what the joint targets show of
    // the body (the finger joints' directions say nothing of the legs).
    std::vector<int> observed = {0};
    for (const IkTarget& q : ikTargets)
      if (q.joint > 0 && !s.finger[static_cast<std::size_t>(q.joint)]) observed.push_back(q.joint);
    std::sort(observed.begin(), observed.end());
    observed.erase(std::unique(observed.begin(), observed.end()), observed.end());
    rep.posePriorJoints =
        applyPosePrior(m, observed, unobservedJoints(m, ikTargets), ik, o.posePrior);
    p.alpha = ik.alpha;
    rep.ikRms_mm = 1e3 * ik.rmsError_m;
    rep.stages.push_back({"ik", ik.iterations, secondsSince(t0)});
  }
  p.alpha.conservativeResize(kModelShapeComponents);
  for (const FitParam& q : t.params)
    if (q.alpha) p.alpha[q.index] = q.value;

  // 2. beta(alpha, theta) and g.
  t0 = Clock::now();
  if (o.useThetaMlp && !t.points.empty() && hasThetaMlp(m)) {
    // The training data move one part at a time (body poses with the hands at rest, gestures
    // with the body at rest, expressions alone), so each group's beta comes from the MLP shown
    // only its own part of theta: the body's joints for the body, the finger joints (below the
    // wrists) for the hands; the face starts at the neutral expression and is fitted from the
    // points.
    VectorXd theta = VectorXd::Zero(thetaMlpThetaSize(m));
    theta.head(ik.theta.size()) = ik.theta;
    VectorXd bodyTheta = theta, handTheta = VectorXd::Zero(theta.size()), none = handTheta;
    for (int j = 0; j < m.numJoints(); ++j)
      if (s.finger[static_cast<std::size_t>(j)]) {
        handTheta.segment<3>(3 * j) = theta.segment<3>(3 * j);
        bodyTheta.segment<3>(3 * j).setZero();
      }
    const VectorXd alpha = p.alpha;
    ModelParams body, hand, face;
    thetaToBeta(m, alpha, bodyTheta, body);
    thetaToBeta(m, alpha, handTheta, hand);
    thetaToBeta(m, alpha, none, face);
    for (int k = 0; k < kModelKinds; ++k) {
      p.beta[k][kGroupBody] = body.beta[k][kGroupBody];
      p.beta[k][kGroupHand] = hand.beta[k][kGroupHand];
      p.beta[k][kGroupFace] = face.beta[k][kGroupFace];
    }
    rep.thetaMlpUsed = true;
  }
  for (const FitParam& q : t.params)
    if (!q.alpha) p.beta[q.kind][q.group][q.index] = q.value;
  Points V = s.evaluator.evaluate(p);
  std::vector<PointConstraint> cons = s.constraints(t);
  const std::size_t pointTargets = cons.size();  // the rest are the weak priors below
  if (!cons.empty()) {
    // Rigid placement of the model's mesh on the targets.
    Eigen::Matrix3Xd src(3, static_cast<Index>(cons.size())), dst(3, static_cast<Index>(cons.size()));
    for (std::size_t k = 0; k < cons.size(); ++k) {
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      for (const auto& [v, c] : cons[k].coefficients) q += c * V.row(v).transpose();
      src.col(static_cast<Index>(k)) = q;
      dst.col(static_cast<Index>(k)) = cons[k].target;
    }
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    if (cons.size() >= 3) {
      T = Eigen::umeyama(src, dst, false);
    } else {
      T.block<3, 1>(0, 3) = dst.rowwise().mean() - src.rowwise().mean();
    }
    if (T.allFinite())
      V = ((V * T.block<3, 3>(0, 0).transpose()).rowwise() + T.block<3, 1>(0, 3).transpose()).eval();
  }
  // Parts no target observes stay where IK's skeleton carries them, weakly (FitOptions).
  if (!ikTargets.empty() && o.unobservedPriorWeight > 0)
    for (const IkTarget& q : unobservedPartTargets(m, ik, ikTargets, o.unobservedPriorPoints)) {
      PointConstraint pc;
      pc.coefficients = {{q.vertex, 1.0}};
      pc.target = q.position;
      pc.weight = o.unobservedPriorWeight;
      pc.name = "unobserved part prior, vertex " + std::to_string(q.vertex);
      cons.push_back(std::move(pc));
    }
  rep.unobservedPriorPoints = static_cast<int>(cons.size() - pointTargets);
  rep.stages.push_back({"g", 0, secondsSince(t0)});
  if (o.trace && pointTargets > 0) {
    double sum = 0;
    for (std::size_t k = 0; k < pointTargets; ++k) {
      const PointConstraint& c = cons[k];
      Eigen::Vector3d q = -c.target;
      for (const auto& [v, w] : c.coefficients) q += w * V.row(v).transpose();
      sum += q.norm();
    }
    o.trace("start: point targets missed by " + std::to_string(1e3 * sum / static_cast<double>(pointTargets)) +
            " mm on average; IK rms " + std::to_string(rep.ikRms_mm) + " mm");
  }

  // 3. Block coordinate descent: face, body, hand. Each iteration deforms the guidance mesh
  // G = g(alpha, beta) as rigidly as possible onto the point targets (large rotations in few
  // steps), then takes the stage's beta that best explains the deformed mesh (the exact
  // minimiser of E_S + E_B over it, V fixed) and re-evaluates G; the last stage ends with
  // damped Gauss-Newton steps on the shell energy itself (Eq. 6).
  const Points rest = modelRestShape(m, p.alpha);
  s.setTargets(rest, p, true);
  s.energy.setConstraints(cons, o.lambda);
  if (!cons.empty()) s.arap.setConstraints(cons, o.lambda);
  s.arap.resetRotations();  // every fit starts afresh: the same targets give the same mesh
  Points G = V;
  auto meanMiss = [&] {
    double sum = 0;
    for (std::size_t k = 0; k < pointTargets; ++k) {
      Eigen::Vector3d q = -cons[k].target;
      for (const auto& [v, w] : cons[k].coefficients) q += w * V.row(v).transpose();
      sum += q.norm();
    }
    return pointTargets == 0 ? 0.0 : 1e3 * sum / static_cast<double>(pointTargets);
  };
  const int groups[3] = {kGroupFace, kGroupBody, kGroupHand};
  const int iterations[3] = {o.faceIterations, o.bodyIterations, o.handIterations};
  for (int si = 0; si < 3; ++si) {
    t0 = Clock::now();
    const std::string name = kModelGroupNames[groups[si]];
    FitStage stage{name, 0, 0};
    for (int it = 0; it < iterations[si]; ++it) {
      const auto ta = Clock::now();
      const double reached = s.arapTowards(G, V, rest, cons, o.arapIterations);
      const double arapMs = 1e3 * secondsSince(ta);
      const double miss = meanMiss();
      const auto tb = Clock::now();
      const ModelParams before = p;
      s.betaStep(groups[si], V, rest, t, o, p);
      const Points& next = s.evaluator.evaluate(p);
      if (next.allFinite() && invertedTriangleFraction(s.topo, rest, next) <= kFitMaxFolds) {
        G = next;
        if (cons.empty()) V = G;  // parameter targets alone: the model's own mesh is the answer
      } else {
        p = before;  // the guidance would fold: keep the last good weights
        if (o.trace) o.trace(name + ": the new weights fold the guidance mesh; kept the last good ones");
      }
      s.setTargets(rest, p, false);
      if (o.trace) {
        char line[300];
        std::snprintf(line, sizeof line, "%s %d: targets missed by %.2f mm after ARAP (%.0f ms, "
                      "%.3g of the way); beta, targets and g %.0f ms", name.c_str(), it, miss,
                      arapMs, reached, 1e3 * secondsSince(tb));
        o.trace(line);
      }
      ++stage.iterations;
      if (o.progress) o.progress("fit " + name, it + 1, iterations[si]);
    }
    if (si == 2) {
      // Last: onto the targets from the final guidance, then the shell energy itself.
      s.arapTowards(G, V, rest, cons, o.arapIterations);
      ShellSolveOptions step;
      step.maxIterations = o.shellIterations;
      step.solver = o.shellSolver;
      const Points beforeShell = V;
      const ShellSolveReport sr = s.solver.solve(V, step);
      if (!V.allFinite() || invertedTriangleFraction(s.topo, rest, V) > kFitMaxFolds) {
        V = beforeShell;  // a step that folds the mesh is not taken
        if (o.trace) o.trace("shell: the step would fold the mesh; kept the mesh before it");
      }
      if (o.trace) {
        char line[300];
        std::snprintf(line, sizeof line, "shell: E %.4g -> %.4g (S %.3g B %.3g C %.3g), %d steps, "
                      "%.0f ms; targets missed by %.2f mm", sr.initial.total(), sr.final.total(),
                      sr.final.stretch, sr.final.bend, sr.final.constraint, sr.iterations,
                      1e3 * sr.seconds, meanMiss());
        o.trace(line);
      }
    }
    stage.seconds = secondsSince(t0);
    rep.stages.push_back(stage);
  }

  rep.energy = s.energy.energy(V);
  for (std::size_t k = 0; k < pointTargets; ++k) {
    const PointConstraint& c = cons[k];
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (const auto& [v, w] : c.coefficients) q += w * V.row(v).transpose();
    rep.pointResidual_mm.push_back(1e3 * (q - c.target).norm());
  }
  for (const FitParam& q : t.params)
    rep.paramResidual.push_back(std::abs((q.alpha ? p.alpha[q.index] : p.beta[q.kind][q.group][q.index]) - q.value));
  rep.V = std::move(V);
  rep.params = std::move(p);
  rep.seconds = secondsSince(start);
  return rep;
}

nlohmann::json toJson(const FitReport& r, const FitTargets& t) {
  nlohmann::json j;
  nlohmann::json cons = nlohmann::json::array();
  double sum = 0, mx = 0;
  for (std::size_t k = 0; k < t.points.size() && k < r.pointResidual_mm.size(); ++k) {
    cons.push_back({{"name", t.points[k].name}, {"residual_mm", r.pointResidual_mm[k]}});
    sum += r.pointResidual_mm[k];
    mx = std::max(mx, r.pointResidual_mm[k]);
  }
  for (std::size_t k = 0; k < t.params.size() && k < r.paramResidual.size(); ++k)
    cons.push_back({{"name", t.params[k].name}, {"residual", r.paramResidual[k]}});
  j["constraints"] = cons;
  j["residual_mean_mm"] = t.points.empty() ? 0.0 : sum / static_cast<double>(t.points.size());
  j["residual_max_mm"] = mx;
  nlohmann::json stages = nlohmann::json::array();
  for (const FitStage& s : r.stages)
    stages.push_back({{"name", s.name}, {"iterations", s.iterations}, {"seconds", s.seconds}});
  j["stages"] = stages;
  j["seconds"] = r.seconds;
  j["energy"] = {{"stretch", r.energy.stretch}, {"bend", r.energy.bend}, {"constraint", r.energy.constraint}};
  j["theta_mlp"] = r.thetaMlpUsed;
  j["ik_rms_mm"] = r.ikRms_mm;
  j["unobserved_prior_points"] = r.unobservedPriorPoints;
  j["pose_prior_joints"] = r.posePriorJoints;
  j["alpha"] = std::vector<double>(r.params.alpha.data(), r.params.alpha.data() + r.params.alpha.size());
  nlohmann::json beta;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const VectorXd& b = r.params.beta[k][g];
      beta[kModelKindNames[k]][kModelGroupNames[g]] = std::vector<double>(b.data(), b.data() + b.size());
    }
  j["beta"] = beta;
  return j;
}

}  // namespace panoman
