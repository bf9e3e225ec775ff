#pragma once
// Fitting the model to sparse constraints (paper §5): vertex positions, joint positions (through
// the joint regressor) and parameter values; the pipeline of the paper's Table 1:
//
//   1. IK       joint rotations theta, root translation and shape alpha from the point targets
//               (core/solve/ik.h);
//   2. g        beta = beta(alpha, theta) by the model's second MLP (core/model/theta_mlp.h) when
//   the
//               model has one, the mesh V = g(alpha, beta) rigidly placed on the targets;
//   3. face, body, hand   block coordinate descent (§5.3) on the energy of Eq. 6
//                  E(V, beta) = E_S + E_B + lambda E_C + kappa sum (param - target)^2
//               with the vertices and the stage's group of beta (both kinds) free. Each
//               iteration deforms the guidance mesh G = g(alpha, beta) as rigidly as possible
//               onto the point targets (core/solve/arap.h: large rotations in few steps, which a
//               Gauss-Newton step — a linearisation in the positions — makes only in many),
//               then takes the exact minimiser over the stage's beta with V fixed (E_S + E_B
//               are quadratic in beta: RL, RA are linear in it; a weighted least-squares
//               problem whose normal matrix is formed per group once) and re-evaluates G. The
//               hand stage ends with damped Gauss-Newton steps on Eq. 6 itself
//               (core/solve/shell_solver.h).
//
// The MLP correction R(beta_body) of the targets is evaluated at the current beta and held fixed
// within a beta step (its Jacobian would be a dense 2 #E x 2 K_body block); alpha stays at the IK
// estimate (or its parameter target), and the bend weights w_e of the beta steps are those of the
// mean shape.
#include <functional>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>
#include "core/model/model.h"
#include "core/solve/ik.h"
#include "core/solve/pose_prior.h"
#include "core/solve/shell_energy.h"

namespace panoman {

/// Limits of the fit's beta steps: every weight stays within +-kFitBetaLimit (the trainer
/// scales the components so the training poses span [-1, 1]), each step is pulled towards the
/// current weights by kFitBetaRidge times the mean diagonal of its normal matrix, and weights
/// whose guidance mesh g(alpha, beta) would fold more than kFitMaxFolds of its triangles
/// (core/geometry/mesh_measure.h invertedTriangleFraction against the rest shape) are refused,
/// keeping the last good ones: targets no body can reach stretch the mesh, they do not crumple it.
inline constexpr double kFitBetaLimit = 2.0;
inline constexpr double kFitBetaRidge = 1e-4;
inline constexpr double kFitMaxFolds = 1e-3;

/// A point target: a vertex or a joint of the model at `position`.
struct FitPoint {
  int vertex = -1;  ///< or -1
  int joint = -1;   ///< index into model.jointNames, or -1
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m
  double weight = 1.0;
  std::string name;  ///< "vertex 12" or the joint's name
};

/// A parameter target: alpha_index, or beta[kind][group][index].
struct FitParam {
  bool alpha = false;
  int kind = 0, group = 0, index = 0;
  double value = 0;
  double weight = 1.0;
  std::string name;  ///< as written: "alpha.3", "beta.body.rl.17"
};

/// Parses a parameter name of `model`: "alpha.I" (I in [0, 10)) or "beta.GROUP.KIND.I" (GROUP
/// body, face or hand; KIND rl or ra; I in [0, K_g)). Returns it with value 0 and weight 1.
/// Throws Error starting with `where` naming the parameter and the problem.
FitParam parseParam(const std::string& name, const PanoManModel& model, const std::string& where);

struct FitTargets {
  std::vector<FitPoint> points;
  std::vector<FitParam> params;
};

/// Parses {"constraints": [...]}: each entry {"vertex": i | "joint": "name", "position": [x, y,
/// z], "weight": w (optional, 1)} or {"param": "alpha.3" | "beta.body.rl.17", "value": v,
/// "weight": w (optional)}. Throws Error "<what>: constraints[k]: <problem>" for an unknown joint
/// or parameter, an index out of range, a non-finite or missing number, an unknown key, an entry
/// that is neither kind; and for an empty list or a document that is not such an object.
FitTargets parseFitTargets(const nlohmann::json& doc, const PanoManModel& model,
                           const std::string& what);
/// Reads and parses the JSON file `path` (malformed JSON: Error naming the file and the place).
FitTargets readFitTargets(const std::string& path, const PanoManModel& model);
/// readFitTargets on the file's text already in memory; `source` names it in errors.
FitTargets parseFitTargetsText(std::string_view text, const PanoManModel& model,
                               const std::string& source);

struct FitOptions {
  double lambda = 1e4;        ///< weight of the point constraints (1 / m^2)
  double paramWeight = 1e2;   ///< kappa, weight of the parameter targets
  int faceIterations = 1;     ///< block coordinate descent iterations per stage
  int bodyIterations = 2;
  int handIterations = 1;
  int arapIterations = 20;    ///< local/global steps per iteration
  int shellIterations = 1;    ///< Gauss-Newton steps on Eq. 6 at the end
  Solver shellSolver = Solver::Own;  ///< of those steps (ShellSolveOptions::solver)
  bool useThetaMlp = true;    ///< initialise beta from theta when the model can
  /// Parts no point target observes (unobservedPartTargets: the feet, for the 127 feature
  /// points) are held weakly where IK's skeleton carries them, by this many vertices per joint
  /// with this weight each (a point target's is its own, usually 1); 0 points: not held.
  int unobservedPriorPoints = 24;
  double unobservedPriorWeight = 0.3;
  /// Those parts' joints are first turned as the model's pose prior estimates from the joints
  /// the targets do observe (core/solve/pose_prior.h; models without one, or 0 neighbours: the
  /// rest).
  PosePriorOptions posePrior;
  IkOptions ik;
  /// Called as stages advance: stage, iterations done, iterations in the stage.
  std::function<void(const std::string&, int, int)> progress;
  /// Called with one line per iteration (energies, errors, timings) when set: for diagnosis.
  std::function<void(const std::string&)> trace;
};

struct FitStage {
  std::string name;  ///< "ik", "g", "face", "body", "hand"
  int iterations = 0;
  double seconds = 0;
};

struct FitReport {
  Points V;                   ///< fitted vertices (m), in the targets' frame
  ModelParams params;         ///< final alpha, beta
  std::vector<FitStage> stages;
  std::vector<double> pointResidual_mm;  ///< |point(V) - target| per point target
  std::vector<double> paramResidual;     ///< |param - target| per parameter target
  ShellEnergyParts energy;               ///< of Eq. 6 at the end (constraints with lambda)
  bool thetaMlpUsed = false;
  double ikRms_mm = 0;  ///< how well IK's skeleton met the point targets
  int unobservedPriorPoints = 0;  ///< vertices held by the unobserved-part prior
  int posePriorJoints = 0;        ///< joints the pose prior turned
  double seconds = 0;
};

/// Fits many target sets on one model, reusing the topology, the normal matrices of the beta
/// steps and the shell solver's symbolic factorisation across calls.
class Fitter {
 public:
  /// `model` must outlive the fitter.
  explicit Fitter(const PanoManModel& model);
  ~Fitter();
  Fitter(const Fitter&) = delete;
  Fitter& operator=(const Fitter&) = delete;
  /// Throws Error on targets the model cannot take (checked as parseFitTargets does).
  FitReport fit(const FitTargets& targets, const FitOptions& options = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The JSON of `panoman fit --report`: {"constraints": [{"name", "residual_mm"} | {"name",
/// "residual"}], "residual_mean_mm", "residual_max_mm", "stages": [{"name", "iterations",
/// "seconds"}], "seconds", "energy": {"stretch", "bend", "constraint"}, "theta_mlp", "ik_rms_mm",
/// "alpha": [...], "beta": {"rl": {"body": [...], ...}, "ra": {...}}}.
nlohmann::json toJson(const FitReport& report, const FitTargets& targets);

}  // namespace panoman
