#include "app/makehuman_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>

#include "app/progress.h"
#include "core/io/makehuman_assets.h"

namespace panoman::app {

CLI::App* addImportMakeHumanCommand(CLI::App& app, ImportMakeHumanArgs& args) {
  auto* cmd = app.add_subcommand(
      "import-makehuman",
      "Validate a MakeHuman data folder and write its compact form (targets.npz + files)");
  cmd->add_option("DIR", args.dataDir, "MakeHuman data folder: 3dobjs/base.obj, targets/, rigs/, ...")
      ->required();
  cmd->add_option("--out", args.out, "Output folder (default assets/makehuman)");
  return cmd;
}

void runImportMakeHuman(const ImportMakeHumanArgs& args) {
  ProgressBar progress;
  const MhImportSummary s = importMakeHuman(args.dataDir, args.out, std::ref(progress));
  const auto mb = [](long long bytes) { return static_cast<double>(bytes) / 1e6; };
  std::printf("import-makehuman: base.obj %d vertices; %d targets, %.1f MB as text -> "
              "targets.npz %.1f MB; %zu other files copied (%.1f MB) into %s\n",
              s.vertexCount, s.targetCount, mb(s.targetTextBytes), mb(s.targetsNpzBytes),
              s.copied.size(), mb(s.copiedBytes), args.out.c_str());
}

}  // namespace panoman::app
