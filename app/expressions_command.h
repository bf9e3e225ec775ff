#pragma once
// `panoman expressions [MODEL] --out SHEET.png`: the contact sheet of real faces (issue 18) —
// MakeHuman's sculpted expression units (the first set) on the template, each as sculpted and as
// the model reproduces it (the least-squares projection on the face components, then g; the
// reproduction coloured by its vertex error, 0 to 3 mm), side by side; with
// `--held-out-model M --hold-out-units ...` also the held-out units as the validation model M
// (trained without them) reproduces them. Writes SHEET.csv beside it: each unit's error and
// displacement (mm, on the moved vertices, as eval's real_expression_*).
// Bad input throws panoman::Error with a one-line message; main() prints it and exits 2.

#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace panoman::app {

struct ExpressionsArgs {
  std::string model;  ///< empty: the built-in model
  std::string out;
  std::string heldOutModel;               ///< a validation model; empty: none
  std::vector<std::string> holdOutUnits;  ///< the units it was trained without
};

CLI::App* addExpressionsCommand(CLI::App& app, ExpressionsArgs& args);
void runExpressions(const ExpressionsArgs& args);

}  // namespace panoman::app
