#include "app/fit_command.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/body_export.h"
#include "app/model_commands.h"
#include "app/progress.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/geometry/rla.h"
#include "core/io/mesh_io.h"
#include "core/model/beta_fit.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/template_rig.h"
#include "core/solve/feature_points.h"
#include "core/solve/fit.h"
#include "core/solve/fit_eval.h"

namespace panoman::app {

namespace fs = std::filesystem;

CLI::App* addFitCommand(CLI::App& app, FitArgs& a) {
  auto* c = app.add_subcommand(
      "fit", "Fit the model to vertex, joint and parameter targets (paper §5)");
  c->add_option("MODEL", a.model, "Model file (.npz); default the built-in model");
  c->add_option("--targets", a.targets, "Targets JSON {\"constraints\": [...]}")->required();
  c->add_option("--out", a.out, "Fitted mesh (.obj, .ply, .off, .stl or .glb)")->required();
  c->add_option("--report", a.report, "Write the fit report (JSON) here");
  c->add_option("--lambda", a.lambda, "Weight of the point constraints (1e4)")
      ->check(CLI::PositiveNumber);
  c->add_option("--unobserved-prior", a.unobservedPrior,
                "Weight holding parts no target observes (the feet, from the 127 feature points) "
                "where IK's skeleton carries them (0.3; 0: not held)")
      ->check(CLI::Range(0.0, 1e6));
  c->add_option("--pose-prior", a.posePrior,
                "Neighbours of the pose prior that turns joints no target sees (the feet) as the "
                "training poses do for the observed joints (96; 0: IK's rest)")
      ->check(CLI::Range(0, 100000));
  c->add_option("--pose-prior-shrink", a.posePriorShrink,
                "How strongly the pose prior falls back to the rest where the neighbours' "
                "rotations disagree (100; 0: their plain weighted mean)")
      ->check(CLI::Range(0.0, 1e6));
  c->add_flag("--json", a.json, "Print the report on stdout");
  return c;
}

void runFit(const FitArgs& a) {
  const std::string path = modelPathOrBuiltin(a.model);
  const PanoManModel model = loadModel(path);
  const FitTargets targets = readFitTargets(a.targets, model);
  checkWritableMesh(a.out, model.shapeMean, model.faces);  // fail before the work
  if (!a.report.empty() && fs::is_directory(a.report))
    throw Error(a.report + ": is a folder, not a report file");
  FitOptions o;
  o.lambda = a.lambda;
  o.unobservedPriorWeight = a.unobservedPrior;
  o.posePrior.neighbours = a.posePrior;
  o.posePrior.shrink = a.posePriorShrink;
  ProgressBar bar;
  if (!a.json) o.progress = std::ref(bar);
  Fitter fitter(model);
  const FitReport r = fitter.fit(targets, o);
  if (!r.V.allFinite()) throw Error("fit: the solver produced a non-finite mesh; nothing written");
  writeModelBody(a.out, r.V, model);
  nlohmann::json j = toJson(r, targets);
  j["model"] = path;
  j["targets"] = a.targets;
  if (!a.report.empty()) writeFileAtomically(a.report, j.dump(2) + "\n");
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("fitted %zu point and %zu parameter targets: residual mean %.3f mm, max %.3f mm\n",
              targets.points.size(), targets.params.size(), j["residual_mean_mm"].get<double>(),
              j["residual_max_mm"].get<double>());
  for (const FitStage& s : r.stages)
    std::printf("  %-5s %3d iterations %8.3f s\n", s.name.c_str(), s.iterations, s.seconds);
  std::printf("total %.3f s; wrote %s\n", r.seconds, a.out.c_str());
}

void runEvalFit(const std::string& model, const std::string& templatePath, bool json, bool quick,
                std::uint64_t seed, int threads, const FitOptions& options) {
  const std::string path = modelPathOrBuiltin(model);
  const PanoManModel m = loadModel(path);
  const TemplateRig rig = buildTemplateRig(templatePath, defaultAssetsDir());
  HeldOutOptions o;
  o.quick = quick;
  o.seed = seed;
  o.threads = threads;
  ProgressBar bar;
  o.progress = std::ref(bar);
  const FitEvalReport r = evaluateFits(m, rig, o, options);
  nlohmann::json j = toJson(r);
  j["model"] = path;
  j["solver"] = solverName(options.ik.solver);
  j["shell_solver"] = solverName(options.shellSolver);
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("fits of held-out poses from %d feature points, %s (mm, no alignment)\n",
              r.featurePoints, path.c_str());
  std::printf("%-28s %5s %9s %9s %9s %9s %9s %8s\n", "subset", "fits", "feat", "body", "face",
              "hand", "vertex", "s/fit");
  for (const FitSubsetErrors* e : {&r.subsets[0], &r.subsets[1], &r.subsets[2], &r.all})
    std::printf("%-28s %5d %9.3f %9.3f %9.3f %9.3f %9.3f %8.3f\n", e->name.c_str(), e->fits,
                e->featureMeanMm, e->featureRegionMeanMm[kGroupBody],
                e->featureRegionMeanMm[kGroupFace], e->featureRegionMeanMm[kGroupHand],
                e->vertexMeanMm, e->secondsMean);
  std::printf("vertex error by body part (share of the mean / mean over the part's vertices):\n");
  for (int k = 0; k < kFitPartCount && k < static_cast<int>(r.all.partShareMm.size()); ++k)
    std::printf("  %-10s %8.3f %9.3f\n", kFitParts[k], r.all.partShareMm[static_cast<std::size_t>(k)],
                r.all.partMeanMm[static_cast<std::size_t>(k)]);
  std::printf("forearm twist 150 deg fitted: min section area %.3f (PanoMan), %.3f (LBS)\n",
              r.twist150AreaRatio, r.twist150AreaRatioLbs);
}

nlohmann::json benchFit(const std::string& modelPath, const std::string& templatePath, int runs) {
  const std::string path = modelPath.empty() ? builtinModelPath() : modelPath;
  if (!fs::exists(path))
    return {{"fit_s", nullptr},
            {"fit_note", path + " does not exist; build it with `panoman build-model`"}};
  const PanoManModel model = loadModel(path);
  const TemplateRig rig = buildTemplateRig(templatePath, defaultAssetsDir());
  HeldOutOptions o;
  o.quick = true;  // a few held-out composite poses are enough for timing
  const HeldOutData data = makeHeldOutData(model, rig, o);
  const std::vector<FeaturePoint> features =
      totalCaptureFeatures(model, readFaceLandmarks(defaultAssetsDir() + "/face_landmarks.json"));
  Fitter fitter(model);
  // The own solvers, then the same targets with Ceres for IK and for the last shell step
  // (docs/measurements.md, "Ceres against the own solvers"), interleaved so that the machine's
  // load falls on all three alike.
  struct Variant {
    const char* key;
    FitOptions options;
    std::vector<double> seconds, ikSeconds, shellSeconds, featureMm;
  };
  std::vector<Variant> variants(3);
  variants[0].key = "own";
  variants[0].options.ik.solver = Solver::Own;
  variants[0].options.shellSolver = Solver::Own;
  variants[1].key = "ik_ceres";
  variants[1].options.ik.solver = Solver::Ceres;
  variants[1].options.shellSolver = Solver::Own;
  variants[2].key = "shell_ceres";
  variants[2].options.ik.solver = Solver::Own;
  variants[2].options.shellSolver = Solver::Ceres;
  const FitOptions defaults;
  const std::size_t dflt = defaults.ik.solver == Solver::Ceres && defaults.shellSolver == Solver::Own ? 1
                           : defaults.ik.solver == Solver::Own && defaults.shellSolver == Solver::Ceres ? 2
                                                                                                      : 0;
  nlohmann::json stages;
  const int n = std::max(1, std::min(runs, 5));
  for (int i = 0; i < n; ++i) {
    const Points& truth = data.composite[static_cast<std::size_t>(i) % data.composite.size()].V;
    const Points tp = featurePositions(model, features, truth);
    FitTargets t;
    for (std::size_t k = 0; k < features.size(); ++k)
      t.points.push_back({features[k].vertex, features[k].joint, tp.row(static_cast<Eigen::Index>(k)).transpose(), 1.0, features[k].name});
    for (Variant& v : variants) {
      const FitReport r = fitter.fit(t, v.options);
      v.seconds.push_back(r.seconds);
      double feature = 0;
      for (double e : r.pointResidual_mm) feature += e;
      v.featureMm.push_back(feature / static_cast<double>(std::max<std::size_t>(1, r.pointResidual_mm.size())));
      for (const FitStage& s : r.stages) {
        if (s.name == "ik") v.ikSeconds.push_back(s.seconds);
        if (s.name == "hand") v.shellSeconds.push_back(s.seconds);
        if (&v == &variants[dflt]) stages[s.name] = s.seconds;  // of the last run
      }
    }
  }
  auto median = [](std::vector<double> x) {
    if (x.empty()) return 0.0;
    std::sort(x.begin(), x.end());
    return x[x.size() / 2];
  };
  auto range = [](const std::vector<double>& x) {
    if (x.empty()) return nlohmann::json::array();
    return nlohmann::json::array({*std::min_element(x.begin(), x.end()), *std::max_element(x.begin(), x.end())});
  };
  nlohmann::json out = {{"fit_s", median(variants[dflt].seconds)}, {"fit_stage_s", stages}, {"fit_runs", n},
                        {"fit_feature_points", features.size()}};
  nlohmann::json cmp;
  for (const Variant& v : variants)
    cmp[v.key] = {{"fit_s", median(v.seconds)},           {"fit_s_range", range(v.seconds)},
                  {"ik_s", median(v.ikSeconds)},          {"ik_s_range", range(v.ikSeconds)},
                  {"hand_stage_s", median(v.shellSeconds)}, {"feature_mean_mm", median(v.featureMm)}};
  out["fit_solvers"] = cmp;

  // The robust beta fits of `panoman eval` on the composite poses' RL / RA, both kinds: time
  // per pose and the Huber objective each solver reaches.
  const BetaFitter fitRl(model, kKindRl), fitRa(model, kKindRa);
  std::vector<double> ownMs, ceresMs, objectiveRatio;
  for (const HeldOutSample& s : data.composite) {
    const Rla x = computeRla(rig.topo, data.people[static_cast<std::size_t>(s.identity)].rest, s.V);
    ModelParams own = neutralParams(model), ceres = own;
    auto t0 = std::chrono::steady_clock::now();
    fitRl.fit(x.rl, own, true, Solver::Own);
    fitRa.fit(x.ra, own, true, Solver::Own);
    auto t1 = std::chrono::steady_clock::now();
    fitRl.fit(x.rl, ceres, true, Solver::Ceres);
    fitRa.fit(x.ra, ceres, true, Solver::Ceres);
    auto t2 = std::chrono::steady_clock::now();
    ownMs.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    ceresMs.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    objectiveRatio.push_back((fitRl.huberObjective(x.rl, ceres) + fitRa.huberObjective(x.ra, ceres)) /
                             (fitRl.huberObjective(x.rl, own) + fitRa.huberObjective(x.ra, own)));
  }
  out["beta_fit_solvers"] = {{"own_ms", median(ownMs)},     {"own_ms_range", range(ownMs)},
                             {"ceres_ms", median(ceresMs)}, {"ceres_ms_range", range(ceresMs)},
                             {"ceres_over_own_objective", range(objectiveRatio)},
                             {"poses", data.composite.size()}};
  return out;
}

}  // namespace panoman::app
