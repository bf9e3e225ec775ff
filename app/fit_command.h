#pragma once
// `panoman fit`: the model fitted to constraints (core/solve/fit.h), and the fitting evaluation and
// benchmark (`panoman eval --fit`, `fit_s` in `panoman bench`). Bad input throws panoman::Error
// with a one-line message before anything is written; main() prints it and exits with code 2.
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include "core/solve/fit.h"

#include "core/io/template_mesh.h"

namespace CLI {
class App;
}

namespace panoman::app {

struct FitArgs {
  std::string model;    ///< empty: the built-in model
  std::string targets;  ///< T.json
  std::string out;      ///< fitted mesh (.obj, .ply, .glb)
  std::string report;   ///< R.json, or empty
  double lambda = 1e4;
  double unobservedPrior = FitOptions{}.unobservedPriorWeight;  ///< FitOptions::unobservedPriorWeight
  int posePrior = FitOptions{}.posePrior.neighbours;  ///< PosePriorOptions::neighbours
  double posePriorShrink = FitOptions{}.posePrior.shrink;  ///< PosePriorOptions::shrink
  bool json = false;    ///< print the report on stdout
};

/// Declares `fit` on `app`, its options filling `args` when parsed.
CLI::App* addFitCommand(CLI::App& app, FitArgs& args);
void runFit(const FitArgs& args);

/// `panoman eval --fit`: fits held-out poses from the 127 feature points (core/solve/fit_eval.h).
void runEvalFit(const std::string& model, const std::string& templatePath, bool json, bool quick,
                std::uint64_t seed, int threads, const FitOptions& options = {});

/// The fitting benchmark: median seconds of fitting `runs` (at most 5) held-out composite poses
/// from their 127 feature points on the model with the default options. {"fit_s", "fit_stage_s":
/// {...}, "fit_solvers": {"own" | "ik_ceres" | "shell_ceres": {"fit_s", "fit_s_range", "ik_s",
/// "ik_s_range", "hand_stage_s", "feature_mean_mm"}}} (the same targets with the own solvers,
/// Ceres for IK, Ceres for the last shell step; fit_s is that of the variant the defaults are),
/// or {"fit_s": null, "fit_note"} when the model file does not exist.
nlohmann::json benchFit(const std::string& modelPath, const std::string& templatePath, int runs);

}  // namespace panoman::app
