#include "app/components_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/model_commands.h"
#include "core/io/makehuman_assets.h"
#include "core/io/template_mesh.h"
#include "core/model/component_names.h"
#include "core/model/face_labels.h"
#include "core/rig/template_rig.h"

namespace panoman::app {

CLI::App* addComponentsCommand(CLI::App& app, ComponentsArgs& args) {
  auto* cmd = app.add_subcommand(
      "components", "Every component's name beside its id: region and action, or face unit");
  cmd->add_option("MODEL", args.model, "Model file (.npz); default the built-in model");
  cmd->add_flag("--json", args.json, "Print one JSON object");
  cmd->add_option("--filter", args.filter, "Only the components whose id or name contains this");
  return cmd;
}

void runComponents(const ComponentsArgs& args) {
  const std::string path = modelPathOrBuiltin(args.model);
  const PanoManModel model = loadModel(path);
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  struct Row {
    std::string id, region, action;
  };
  std::vector<Row> rows;
  for (const ComponentName& n : nameComponents(model, rig.skin))
    rows.push_back({n.id, n.region, n.action});
  const MakeHumanAssets mh = loadMakeHumanAssets(defaultAssetsDir() + "/makehuman");
  for (const FaceComponentLabel& l :
       labelFaceComponents(model, rig.topo, faceUnitTargets(model.shapeMean, mh)))
    rows.push_back({l.id.rfind("beta.", 0) == 0 ? l.id.substr(5) : l.id, "face", l.label});
  std::erase_if(rows, [&](const Row& r) {
    return !args.filter.empty() && (r.id + " " + r.region + " " + r.action).find(args.filter) ==
                                       std::string::npos;
  });
  if (args.json) {
    nlohmann::json j = nlohmann::json::array();
    for (const Row& r : rows) j.push_back({{"id", r.id}, {"region", r.region}, {"action", r.action}});
    std::cout << nlohmann::json{{"model", path}, {"components", j}}.dump(2) << "\n";
    return;
  }
  for (const Row& r : rows)
    std::printf("%-14s %s · %s\n", r.id.c_str(), r.region.c_str(), r.action.c_str());
}

}  // namespace panoman::app
