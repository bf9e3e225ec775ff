#pragma once
// The model subcommands of `panoman`: build-model, pose, eval. Each throws panoman::Error with a
// one-line message for bad input; main() prints it and exits with code 2.

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/base/solver_choice.h"
#include "core/solve/joint_pose.h"

namespace panoman::app {

struct BuildModelArgs {
  std::string templatePath;
  std::string dataDir;  ///< empty: synthesise the built-in data
  std::string out;      ///< empty: the built-in model's place
  bool quick = false;
  bool keepData = false;  ///< keep the synthesised data next to the model
  std::uint64_t seed = 1;
  int threads = 2;
  std::vector<int> components;  ///< body, face, hand counts; empty: the defaults
  int mlpCoefficients = -1;     ///< -1: the default
  int mlpEpochs = -1, mlpHidden = -1;
  double mlpClip = -1;
  double mlpWeightDecay = -1;  ///< < 0: the default
  std::string mlpLoss;         ///< "vertex" or "rla"; empty: the default (vertex)
  double mlpVertexRidge = -1;
  int mlpHeadPool = -1;        ///< -1: the default
  std::string mlpFrom;  ///< retrain only the MLP of this model
  std::string thetaMlpFrom;         ///< retrain only the theta -> beta MLP of this model
  int thetaMlpEpochs = -1;          ///< -1: the default
  std::vector<int> thetaMlpHidden;  ///< two widths; empty: the default; a 0: no theta MLP
  int thetaMlpMirror = -1;          ///< 0 / 1: train without / with mirrored samples; -1: default
  std::string faceFrom;             ///< retrain only the face components of this model
  std::vector<std::string> holdOutUnits;  ///< face units the synthesis leaves out
  double faceRigShare = 0;                ///< share of face samples from the synthetic rig
  double faceSupportBelowNeck = 1e9;      ///< >= 1e9: the default
  std::vector<double> faceSupport;        ///< face support radii min,max (m); empty: default
};
void runBuildModel(const BuildModelArgs& args);

/// The model to use: `path`, or the built-in model when empty (with a message naming the command
/// that builds it when it is missing).
std::string modelPathOrBuiltin(const std::string& path);

struct PoseArgs {
  std::string model;
  std::string alpha;               ///< "a0,a1,..."
  std::string shape;               ///< "gender=..,age=..,muscle=..,weight=..,height=.." (cm)
  std::vector<std::string> betas;  ///< "GROUP.KIND.INDEX=VALUE"
  std::vector<std::string> facePresets;  ///< "NAME" or "NAME=STRENGTH" (core/model/face_labels.h)
  std::string out;
  std::string report;  ///< JSON with height_cm, weight_kg and alpha of the body; empty: none
  std::string templatePath;         ///< the template (for the rig when posing by joints)
  std::vector<std::string> joints;  ///< "NAME=x,y,z" (degrees, core/rig/joint_angles.h)
  bool draft = false;               ///< with joints: the theta MLP's draft only, not refined
  bool noFoldRelax = false;         ///< with joints: keep g's mesh where it folds (no relaxFolds)
  std::string preset;               ///< a pose library preset to apply first; empty: none
  double presetAmount = 1.0;        ///< blend towards the preset, in [0, 1]
  bool mirror = false;              ///< mirror the pose left <-> right
  std::string copySide;             ///< "L2R" or "R2L": one side's joints onto the other's
  bool listPresets = false;         ///< print the library instead of posing
  bool checkPresets = false;        ///< with listPresets: pose each one, count folded triangles
  std::string sheet;                ///< with checkPresets: a contact sheet PNG of the presets
  std::string savePreset;           ///< save the joint pose as a user preset of this name
  std::string library;              ///< the user pose folder; empty: userPoseFolder()
};
void runPose(const PoseArgs& args);

struct EvalArgs {
  std::string model;
  std::string templatePath;
  bool json = false;
  bool quick = false;  ///< fewer held-out samples (tests)
  std::uint64_t seed = 7;
  int threads = 2;
  Solver solver = Solver::Own;  ///< of the robust beta fits
  std::vector<std::string> holdOutUnits;  ///< face units reported apart
  /// Which parts to measure: "held-out", "joint-posing", "faces" (empty: all).
  std::vector<std::string> only;
  JointPoseOptions jointPose;  ///< of the joint-posing part (its beta solver is `solver`)
};
void runEval(const EvalArgs& args);

/// The evaluation benchmark of `panoman bench`: median alpha, beta -> vertices (MLP and g
/// included) over `runs` calls of a slider drag (one body component moving) from a held-out pose
/// (a body pose, a gesture and an expression projected on the model). Returns {"eval_ms",
/// "eval_parts_ms": {blend, mlp, g}, "eval_model"}; {"eval_ms": null, "eval_note"} when the model
/// file does not exist.
nlohmann::json benchEval(const std::string& modelPath, const std::string& templatePath, int runs);

/// The decomposition benchmark: seconds per SPLOC iteration (5 iterations, 2 threads) on RA
/// vectors of 100 frames of the template (the left arm bent and twisted at random), at K = 20 and
/// K = 50 — the sizes of DESIGN.md's reference Python figures. {"sploc_s_per_iteration": {"k20",
/// "k50"}, "sploc_frames"}.
nlohmann::json benchSploc(const std::string& templatePath);

}  // namespace panoman::app
