#pragma once
// `panoman component-curve`: held-out reconstruction error against component count for one
// group (the paper's Fig. 7, core/model/component_curve.h), as a CSV and optionally a PNG chart.
// Bad input throws panoman::Error with a one-line message before anything is written; main() prints
// it and exits with code 2.

#include <string>
#include <vector>

#include "core/io/template_mesh.h"

namespace CLI {
class App;
}

namespace panoman::app {

struct ComponentCurveArgs {
  std::string templatePath = kTemplatePath;
  std::string dataDir;      ///< dataset in `panoman synth`'s layout
  std::string group;        ///< body, face or hand
  std::vector<int> counts;  ///< component counts, increasing
  std::string out;          ///< CSV
  std::string png;          ///< empty: no chart
  int frames = 600, iterations = 5, threads = 2;
};

/// Declares the subcommand on `app`, its options filling `args` when parsed.
CLI::App* addComponentCurveCommand(CLI::App& app, ComponentCurveArgs& args);

void runComponentCurve(const ComponentCurveArgs& args);

}  // namespace panoman::app
