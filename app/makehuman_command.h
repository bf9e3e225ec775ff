#pragma once
// `panoman import-makehuman DIR [--out assets/makehuman]`: a MakeHuman data folder (MakeHuman's
// own layout) into the project's compact form (core/io/makehuman_assets.h). Bad input throws
// panoman::Error with a one-line message before anything is written; main() prints it and exits
// with code 2.

#include <string>

namespace CLI {
class App;
}

namespace panoman::app {

struct ImportMakeHumanArgs {
  std::string dataDir;                    ///< MakeHuman data folder (3dobjs/, targets/, ...)
  std::string out = "assets/makehuman";  ///< compact form
};

/// Declares the subcommand on `app`, its options filling `args` when parsed.
CLI::App* addImportMakeHumanCommand(CLI::App& app, ImportMakeHumanArgs& args);

void runImportMakeHuman(const ImportMakeHumanArgs& args);

}  // namespace panoman::app
