#pragma once
// `panoman components [MODEL] [--json]`: every component's name beside its id (issue 19, item
// 6): body and hand components named from their support through the artist skin weights
// (core/model/component_names.h), face components by the MakeHuman unit they resemble most
// (core/model/face_labels.h). `--filter TEXT` keeps the rows whose id or name contains it.
#include <string>

namespace CLI {
class App;
}

namespace panoman::app {

struct ComponentsArgs {
  std::string model;
  bool json = false;
  std::string filter;
};

CLI::App* addComponentsCommand(CLI::App& app, ComponentsArgs& args);
void runComponents(const ComponentsArgs& args);

}  // namespace panoman::app
