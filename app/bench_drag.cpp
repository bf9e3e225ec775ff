#include "app/bench_drag.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "app/bench_arap.h"
#include "core/model/model.h"
#include "core/rig/template_rig.h"
#include "core/solve/drag_session.h"
#include "core/solve/shell_solver.h"

namespace panoman::app {

namespace {

constexpr int kDragFrames = 30;
constexpr double kDragBudgetMs = 30;
constexpr int kStillUpdates = 10;
constexpr int kShellComparisonRuns = 3;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

nlohmann::json benchDrag(const std::string& modelPath) {
  const std::string path = modelPath.empty() ? builtinModelPath() : modelPath;
  if (!std::filesystem::exists(path))
    return {{"drag_step_ms", nullptr},
            {"drag_note", path + " does not exist; build it with `panoman build-model`"}};
  const PanoManModel model = loadModel(path);
  ModelEvaluator evaluator(model);
  ModelParams params = neutralParams(model);
  params.alpha = Eigen::Vector3d(0.8, -0.5, 0.3);
  const Points guidance = evaluator.evaluate(params);
  const Points rest = modelRestShape(model, params.alpha);
  const Points joints = model.jointRegressor * guidance;
  auto nearest = [&](const std::string& name) {
    const auto it = std::find(model.jointNames.begin(), model.jointNames.end(), name);
    if (it == model.jointNames.end()) return -1;
    Eigen::Index i = 0;
    (guidance.rowwise() - joints.row(it - model.jointNames.begin()))
        .rowwise()
        .squaredNorm()
        .minCoeff(&i);
    return static_cast<int>(i);
  };
  std::vector<int> pins;
  for (const char* n :
       {"pelvis",     "spine1",     "spine2",     "spine3",  "neck",    "head",  "jaw",
        "clavicle_l", "clavicle_r", "shoulder_r", "elbow_r", "wrist_r", "hip_l", "hip_r",
        "knee_l",     "knee_r",     "ankle_l",    "ankle_r", "toes_l",  "toes_r"})
    if (const int v = nearest(n); v >= 0) pins.push_back(v);
  const int hand = nearest("middle1_l");
  if (hand < 0) return {{"drag_step_ms", nullptr}, {"drag_note", path + " has no joint middle1_l"}};
  const Eigen::Vector3d start = guidance.row(hand).transpose();
  const Eigen::Vector3d direction = Eigen::Vector3d(0.3, 1.0, 0.4).normalized();
  std::vector<Eigen::Vector3d> drag;
  for (int f = 1; f <= kDragFrames; ++f) drag.push_back(start + 0.2 * f / kDragFrames * direction);

  DragSession session(evaluator.topology(), rest, evaluator.lastRl(), evaluator.lastRa(), guidance);
  session.setHandles(pins, {{hand, start}});
  const double setupMs = session.lastStats().ms;
  std::vector<double> stepMs, iterations;
  for (const Eigen::Vector3d& target : drag) {
    session.moveHandle(0, target);
    session.update(kDragBudgetMs);
    stepMs.push_back(session.lastStats().ms);
    iterations.push_back(session.lastStats().iterations);
  }
  const Points held = session.mesh();
  for (int i = 0; i < kStillUpdates; ++i) session.update(kDragBudgetMs);
  const double energy10 = session.energy().total();
  const Points after10 = session.mesh();

  Points converged = held;
  ShellSolver solver(session.shellEnergy());
  ShellSolveOptions o;
  o.solver = Solver::Own;
  o.maxIterations = 100;
  o.damping = 1e-9;
  o.relativeTolerance = 1e-10;
  const ShellSolveReport rep = solver.solve(converged, o);
  const double reference = rep.final.total();

  // The same convergence from the held mesh by the own Gauss-Newton (a fresh solver: its
  // symbolic analysis included) and by Ceres (docs/measurements.md, "Ceres against the own
  // solvers"), alternately, three times each.
  // The warm own solver (`solver` above, its analysis and damping kept from the last call) is
  // what the fit and the drag session's refine() have after their first call.
  std::vector<double> ownMs, warmMs, ceresMs, ownEnergy, ceresEnergy, ceresIterations;
  std::vector<double> stepOwnMs, stepCeresMs, stepEnergy;
  ShellSolveOptions ownOptions = o, ceresOptions = o;
  ownOptions.solver = Solver::Own;
  ceresOptions.solver = Solver::Ceres;
  for (int run = 0; run < kShellComparisonRuns; ++run) {
    Points own = held, warm = held, ceres = held;
    ShellSolver fresh(session.shellEnergy());
    const ShellSolveReport a = fresh.solve(own, ownOptions);
    warmMs.push_back(1e3 * solver.solve(warm, ownOptions).seconds);
    const ShellSolveReport b = solveShellCeres(session.shellEnergy(), ceres, ceresOptions);
    ownMs.push_back(1e3 * a.seconds);
    ceresMs.push_back(1e3 * b.seconds);
    ownEnergy.push_back(a.final.total() / reference);
    ceresEnergy.push_back(b.final.total() / reference);
    ceresIterations.push_back(b.iterations);
    // One step from the held mesh, as the fit's last stage takes: the warm own solver against
    // Ceres.
    ShellSolveOptions one = ownOptions;
    one.maxIterations = 1;
    Points ownStep = held, ceresStep = held;
    const ShellSolveReport c = solver.solve(ownStep, one);
    one.solver = Solver::Ceres;
    const ShellSolveReport d = solveShellCeres(session.shellEnergy(), ceresStep, one);
    stepOwnMs.push_back(1e3 * c.seconds);
    stepCeresMs.push_back(1e3 * d.seconds);
    stepEnergy.push_back(d.final.total() / c.final.total());
  }
  auto range = [](const std::vector<double>& x) {
    return nlohmann::json::array({*std::min_element(x.begin(), x.end()), *std::max_element(x.begin(), x.end())});
  };
  const nlohmann::json shellSolvers = {
      {"own_ms", median(ownMs)},       {"own_ms_range", range(ownMs)},
      {"own_warm_ms", median(warmMs)}, {"own_warm_ms_range", range(warmMs)},
      {"ceres_ms", median(ceresMs)},   {"ceres_ms_range", range(ceresMs)},
      {"own_energy_ratio", range(ownEnergy)}, {"ceres_energy_ratio", range(ceresEnergy)},
      {"own_iterations", rep.iterations}, {"ceres_iterations", median(ceresIterations)},
      {"step_own_warm_ms", median(stepOwnMs)}, {"step_own_warm_ms_range", range(stepOwnMs)},
      {"step_ceres_ms", median(stepCeresMs)}, {"step_ceres_ms_range", range(stepCeresMs)},
      {"step_ceres_over_own_energy", range(stepEnergy)},
      {"runs", kShellComparisonRuns}};

  session.refine();
  const double refineMs = session.lastStats().ms;
  const int refineIterations = session.lastStats().iterations;
  const double refined = session.energy().total();
  double pinError = 0;
  for (int p : pins) pinError = std::max(pinError, (after10.row(p) - guidance.row(p)).norm());

  nlohmann::json out = {
      {"drag_step_ms", median(stepMs)},
      {"drag_max_step_ms", *std::max_element(stepMs.begin(), stepMs.end())},
      {"drag_budget_ms", kDragBudgetMs},
      {"drag_iterations_per_update", median(iterations)},
      {"drag_setup_ms", setupMs},
      {"drag_energy_ratio_10", energy10 / reference},
      {"drag_energy_10", energy10},
      {"drag_converged_energy", reference},
      {"drag_converged_iterations", rep.iterations},
      {"drag_converged_ms", rep.seconds * 1e3},
      {"drag_handle_error_mm", 1e3 * (after10.row(hand).transpose() - drag.back()).norm()},
      {"drag_pin_max_error_mm", 1e3 * pinError},
      {"drag_refine_ms", refineMs},
      {"drag_refine_iterations", refineIterations},
      {"drag_refine_energy_ratio", refined / reference},
      {"drag_pins", pins.size()},
      {"shell_solvers", shellSolvers},
      {"drag_model", path},
      {"drag_path",
       "alpha (0.8, -0.5, 0.3), neutral beta; left hand 20 cm up, out and forward in "
       "30 frames, then 10 still updates"},
  };
  const ArapRun arap = runArapCgal(guidance, model.faces, pins, hand, drag, kStillUpdates);
  if (!arap.available) {
    out["arap_cgal_iteration_ms"] = nullptr;
    out["arap_cgal_note"] = arap.note;
    return out;
  }
  out["arap_cgal_preprocess_ms"] = arap.preprocess_ms;
  out["arap_cgal_iteration_ms"] = median(arap.frame_ms);
  out["arap_cgal_shell_energy_ratio"] = session.shellEnergy().energy(arap.V).total() / reference;
  return out;
}

}  // namespace panoman::app
