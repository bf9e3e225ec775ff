#include "app/expressions_command.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "app/model_commands.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_image.h"
#include "core/io/template_mesh.h"
#include "core/model/face_eval.h"
#include "core/model/model.h"
#include "core/rig/template_rig.h"

namespace panoman::app {

CLI::App* addExpressionsCommand(CLI::App& app, ExpressionsArgs& args) {
  auto* cmd = app.add_subcommand("expressions",
                                 "Contact sheet: MakeHuman's sculpted expression units as sculpted "
                                 "and as the model makes them");
  cmd->add_option("MODEL", args.model, "Model file (.npz); default the built-in model");
  cmd->add_option("--out", args.out, "Output picture (.png); a .csv of the errors beside it")
      ->required();
  cmd->add_option("--held-out-model", args.heldOutModel,
                  "A validation model trained with build-model --hold-out-units");
  cmd->add_option("--hold-out-units", args.holdOutUnits, "The units it was trained without")
      ->delimiter(',')
      ->allow_extra_args(false);
  return cmd;
}

namespace {

struct Row {
  std::string name, set, model;
  double errorMm = 0, displacementMm = 0;
};

}  // namespace

void runExpressions(const ExpressionsArgs& args) {
  if (std::filesystem::path(args.out).extension() != ".png")
    throw Error(args.out + ": the contact sheet must end in .png");
  if (args.heldOutModel.empty() != args.holdOutUnits.empty())
    throw Error("--held-out-model and --hold-out-units: give both or neither");
  const std::string path = modelPathOrBuiltin(args.model);
  const PanoManModel model = loadModel(path);
  std::optional<PanoManModel> validation;
  if (!args.heldOutModel.empty()) validation = loadModel(args.heldOutModel);
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  const MakeHumanAssets mh = loadMakeHumanAssets(defaultAssetsDir() + "/makehuman");
  const FaceUnitTargets targets = faceUnitTargets(rig.mesh.V, mh);

  // The head, framed once for every tile so that sizes compare.
  const double neck = rig.skin.joints.rest(rig.skeleton.index("neck"), 1);
  Eigen::AlignedBox3d frame;
  for (Eigen::Index v = 0; v < rig.mesh.V.rows(); ++v)
    if (rig.mesh.V(v, 1) > neck + 0.02)
      frame.extend(Eigen::Vector3d(rig.mesh.V.row(v).transpose()));
  RenderView view;
  view.width = view.height = 160;
  view.yaw_rad = 0.35;
  view.frame = frame;

  std::vector<Image> tiles;
  std::vector<Row> rows;
  const FaceProjector projector(model, rig.topo);
  std::optional<FaceProjector> validationProjector;
  if (validation) validationProjector.emplace(*validation, rig.topo);
  auto show = [&](const PanoManModel& m, const std::string& label, std::size_t i) {
    const FaceProjector& project = &m == &model ? projector : *validationProjector;
    const Points& T = targets.targets[i];
    const Eigen::VectorXd d = (T - rig.mesh.V).rowwise().norm();
    std::vector<char> still(static_cast<std::size_t>(d.size()));
    for (Eigen::Index v = 0; v < d.size(); ++v)
      still[static_cast<std::size_t>(v)] = d[v] <= kFaceMovedVertex_m;
    const Points V = alignedOn(evaluateModel(m, project.project(T)), T, still);
    const Eigen::VectorXd err = (V - T).rowwise().norm();
    Row r{targets.names[i], targets.sets[i], label, 0, 0};
    int moved = 0;
    for (Eigen::Index v = 0; v < d.size(); ++v)
      if (!still[static_cast<std::size_t>(v)]) {
        ++moved;
        r.errorMm += 1e3 * err[v];
        r.displacementMm += 1e3 * d[v];
      }
    if (moved > 0) r.errorMm /= moved, r.displacementMm /= moved;
    rows.push_back(r);
    const VertexColours c = colourMap(1e3 * err, 0.0, 3.0);
    tiles.push_back(renderMesh(T, rig.mesh.F, view));
    tiles.push_back(renderMesh(V, rig.mesh.F, view, &c));
  };
  for (std::size_t i = 0; i < targets.targets.size(); ++i)
    if (targets.sets[i] == expressionUnitSets()[0]) show(model, path, i);
  if (validation) {
    std::vector<std::string> held;
    for (const std::string& h : args.holdOutUnits) {
      held.push_back(h);
      held.push_back(mirroredFaceUnitName(h));
    }
    for (std::size_t i = 0; i < targets.targets.size(); ++i)
      if ((targets.sets[i] == expressionUnitSets()[0] || targets.sets[i] == "pose") &&
          std::find(held.begin(), held.end(), targets.names[i]) != held.end())
        show(*validation, args.heldOutModel + " (held out)", i);
  }
  writePng(args.out, contactSheet(tiles, 8));
  std::string csv = "unit,set,model,error_mm,displacement_mm\n";
  for (const Row& r : rows) {
    char line[512];
    std::snprintf(line, sizeof line, "%s,%s,%s,%.3f,%.3f\n", r.name.c_str(), r.set.c_str(),
                  r.model.c_str(), r.errorMm, r.displacementMm);
    csv += line;
  }
  const std::string csvPath = std::filesystem::path(args.out).replace_extension(".csv").string();
  writeFileAtomically(csvPath, csv);
  std::printf(
      "expressions: %zu units as sculpted (left) and reproduced (right, error 0-3 mm) -> "
      "%s, errors in %s\n",
      rows.size(), args.out.c_str(), csvPath.c_str());
}

}  // namespace panoman::app
