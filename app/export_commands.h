#pragma once
// The export subcommands of `panoman`: export-rig (a skinned avatar, core/solve/rig_export.h) and
// animate (a BVH clip as a glTF animation). Bad input throws panoman::Error with a one-line
// message; main() prints it and exits 2, and nothing is written.

#include <cstdint>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace panoman::app {

struct ExportRigArgs {
  std::string model;  ///< empty: the built-in model
  std::string out;
  std::string shape;  ///< semantic shape, as `panoman pose --shape`
  std::string alpha;  ///< "a0,a1,..."
  std::vector<std::string> components;
  int correctives = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> pose;  ///< "NAME=x,y,z" (degrees, the joint's own frame)
  std::string posedMesh;          ///< PanoMan's mesh at `pose`; empty: none
};

CLI::App* addExportRigCommand(CLI::App& app, ExportRigArgs& args);
void runExportRig(const ExportRigArgs& args);

struct AnimateArgs {
  std::string model;  ///< empty: the built-in model
  std::string clip;   ///< .bvh
  std::string out;    ///< .glb
  std::string shape, alpha;
  std::string frames;  ///< "A:B"; empty: the whole clip
  double fps = 0;      ///< 0: the clip's rate
  double toleranceMm = 0.1;
  bool noRootMotion = false;
  bool rawRetarget = false;  ///< keep the clip's poses where they fold the skin (no toning)
  bool noFoldRelax = false;  ///< keep PanoMan's mesh where it folds (no relaxFolds)
  bool toneRelaxed = false;  ///< tone where the relaxed skinning folds (relaxFirst)
  int threads = 2;           ///< frames posed at once
  std::string report;  ///< JSON with the figures; empty: none
};

CLI::App* addAnimateCommand(CLI::App& app, AnimateArgs& args);
void runAnimate(const AnimateArgs& args);

}  // namespace panoman::app
