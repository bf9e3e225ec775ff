#pragma once
// `panoman shapes [MODEL] --out SHEET.png`: a contact sheet of the model's shape space — 12
// MakeHuman people the training never drew (macro bodies, every second with local variation),
// each as the model makes it (projected on the whole shape space), then the semantic controls at
// their extremes (gender 0 / 1, age 10 / 90 years, muscle 0 / 1, weight 0 / 1, the height
// MakeHuman's modifier reaches at 25 years, lowest / highest), all in one frame so sizes compare.
// Bad input throws panoman::Error with a one-line message; main() prints it and exits 2.

#include <cstdint>
#include <string>

namespace CLI {
class App;
}

namespace panoman::app {

struct ShapesArgs {
  std::string model;  ///< empty: the built-in model
  std::string out;
  std::uint64_t seed = 7;  ///< of the people (the same stream as eval's real bodies)
};

CLI::App* addShapesCommand(CLI::App& app, ShapesArgs& args);
void runShapes(const ShapesArgs& args);

}  // namespace panoman::app
