#include "app/shapes_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <random>

#include "app/model_commands.h"
#include "core/base/error.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_image.h"
#include "core/io/template_mesh.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/model/shape_semantic.h"
#include "core/rig/mh_body.h"
#include "core/rig/template_rig.h"

namespace panoman::app {

CLI::App* addShapesCommand(CLI::App& app, ShapesArgs& args) {
  auto* cmd = app.add_subcommand(
      "shapes", "Contact sheet: 12 people of the shape space and the semantic controls' extremes");
  cmd->add_option("MODEL", args.model, "Model file (.npz); default the built-in model");
  cmd->add_option("--out", args.out, "Output picture (.png)")->required();
  cmd->add_option("--seed", args.seed, "Seed of the people (7)");
  return cmd;
}

void runShapes(const ShapesArgs& args) {
  const PanoManModel model = loadModel(modelPathOrBuiltin(args.model));
  if (model.semanticMap.rows() == 0)
    throw Error(modelPathOrBuiltin(args.model) +
                ": the model has no semantic shape map; rebuild it with `panoman build-model`");
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  const MakeHumanAssets mh = loadMakeHumanAssets(defaultAssetsDir() + "/makehuman");
  const MhBodyMaker maker(mh, rig.mesh.V.col(1).minCoeff());
  std::vector<Points> shapes;
  std::mt19937_64 rng(args.seed * 7919 + 1);
  for (int i = 0; i < 12; ++i) {
    MhPerson p;
    p.macro = sampleMhMacro(rng);
    if (i % 2 == 1) p.local = sampleMhLocalVariation(rng, 0.7);
    shapes.push_back(projectOnShapeSpace(
        model, maker.personRest(p, rig.mesh.F, rig.skeleton, rig.skin.weights)));
  }
  auto semantic = [&](auto edit) {
    SemanticShape s;
    edit(s);
    shapes.push_back(modelRestShape(model, alphaFromSemantic(model, s).alpha));
  };
  semantic([](SemanticShape& s) { s.gender = 0; });
  semantic([](SemanticShape& s) { s.gender = 1; });
  semantic([](SemanticShape& s) { s.ageYears = 10; });
  semantic([](SemanticShape& s) { s.ageYears = 90; });
  semantic([](SemanticShape& s) { s.muscle = 0; });
  semantic([](SemanticShape& s) { s.muscle = 1; });
  semantic([](SemanticShape& s) { s.weight = 0; });
  semantic([](SemanticShape& s) { s.weight = 1; });
  for (double h : {0.0, 1.0}) {
    MhMacroParameters p;
    p.height = h;
    const double cm = bodyHeightCm(MhBodyMaker::body(maker.macroVertices(p)));
    semantic([cm](SemanticShape& s) { s.height_cm = cm; });
  }
  Eigen::AlignedBox3d frame;
  for (const Points& V : shapes)
    for (Eigen::Index v = 0; v < V.rows(); ++v) frame.extend(Eigen::Vector3d(V.row(v).transpose()));
  RenderView view;
  view.width = 128;
  view.height = 256;
  view.frame = frame;
  std::vector<Image> tiles;
  for (const Points& V : shapes) tiles.push_back(renderMesh(V, rig.mesh.F, view));
  writePng(args.out, contactSheet(tiles, 12));
  std::printf("shapes: 12 people and 10 semantic extremes (gender 0/1, age 10/90, muscle 0/1, "
              "weight 0/1, lowest/highest height) -> %s\n",
              args.out.c_str());
}

}  // namespace panoman::app
