#include "app/curve_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <functional>

#include "app/progress.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/dataset.h"
#include "core/io/plot.h"
#include "core/model/component_curve.h"
#include "core/model/model.h"

namespace panoman::app {

namespace {

namespace fs = std::filesystem;

int groupIndex(const std::string& name) {
  for (int g = 0; g < kModelGroups; ++g)
    if (name == kModelGroupNames[g]) return g;
  throw Error("--group '" + name + "': unknown group (body, face or hand)");
}

/// Creates the folder `path` goes into; throws naming `path` if it cannot be made.
void makeParentFolder(const std::string& path) {
  const fs::path folder = fs::path(path).parent_path();
  if (folder.empty()) return;
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw Error(path + ": cannot create its folder (" + ec.message() + ")");
}

std::string csvOf(const ComponentCurve& c) {
  std::string s =
      "group,components,vertex_mean_mm,vertex_max_mm,rl_relative_residual,ra_relative_residual,"
      "nnz_per_component,seconds\n";
  for (const CurvePoint& p : c.points) {
    char line[256];
    std::snprintf(line, sizeof line, "%s,%d,%.4f,%.4f,%.6f,%.6f,%.1f,%.2f\n", c.group.c_str(),
                  p.components, p.vertexMeanMm, p.vertexMaxMm, p.rlRelativeResidual,
                  p.raRelativeResidual, p.nonzerosPerComponent, p.seconds);
    s += line;
  }
  return s;
}

Image chartOf(const ComponentCurve& c) {
  PlotSpec spec;
  spec.title = c.group + ": held-out reconstruction error vs. component count";
  spec.xLabel = "components K (RL and RA each)";
  spec.yLabel = "mean vertex error (mm)";
  PlotSeries s;
  s.name = std::to_string(c.heldOut) + " held-out samples, " + std::to_string(c.frames) +
           " frames decomposed";
  for (const CurvePoint& p : c.points) {
    s.x.push_back(p.components);
    s.y.push_back(p.vertexMeanMm);
  }
  spec.series.push_back(std::move(s));
  return linePlot(spec);
}

}  // namespace

CLI::App* addComponentCurveCommand(CLI::App& app, ComponentCurveArgs& a) {
  CLI::App* c = app.add_subcommand(
      "component-curve",
      "Held-out reconstruction error against component count for one group (paper Fig. 7)");
  c->add_option("--data", a.dataDir, "Dataset folder in `panoman synth`'s layout")->required();
  c->add_option("--group", a.group, "body, face or hand")->required();
  c->add_option("--counts", a.counts, "Increasing component counts, e.g. 50,100,150,200,250")
      ->delimiter(',')
      ->required();
  c->add_option("--out", a.out, "Output CSV, one row per count")->required();
  c->add_option("--png", a.png, "Also write a chart of the mean vertex error (PNG)");
  c->add_option("--frames", a.frames, "Frames given to each decomposition (600)")
      ->check(CLI::Range(1, 1000000));
  c->add_option("--iterations", a.iterations, "SPLOC iterations (5)")->check(CLI::Range(0, 1000));
  c->add_option("--threads", a.threads, "Worker threads")->check(CLI::Range(1, 64));
  c->add_option("--template", a.templatePath, "Template file (.zae or .dae)");
  return c;
}

void runComponentCurve(const ComponentCurveArgs& a) {
  const int group = groupIndex(a.group);
  ProgressBar bar;
  const CurveOptions o{.maxFrames = a.frames,
                       .iterations = a.iterations,
                       .threads = a.threads,
                       .progress = std::ref(bar)};
  const TriMesh templ = loadTemplate(a.templatePath);
  const Topology topo(templ.F, static_cast<int>(templ.V.rows()), a.templatePath);
  // The counts are checked before any progress line, so that bad input gives one line.
  const Dataset data = readDataset(a.dataDir, topo);
  checkComponentCurve(data, group, a.counts, o);
  checkDatasetRegistered(data, topo, a.threads, std::ref(bar));
  makeParentFolder(a.out);
  if (!a.png.empty()) makeParentFolder(a.png);

  const ComponentCurve c = componentCurve(data, topo, templ.V, group, a.counts, o);
  const Image chart = a.png.empty() ? Image{} : chartOf(c);  // fails before anything is written
  writeFileAtomically(a.out, csvOf(c));
  if (!a.png.empty()) writePng(a.png, chart);

  std::printf("%s: %d samples, last %d held out, %d frames decomposed, %.1f s\n", c.group.c_str(),
              c.samples, c.heldOut, c.frames, c.seconds);
  std::printf("%6s %10s %10s %8s %8s %10s %8s\n", "K", "mean mm", "max mm", "RL res", "RA res",
              "nnz/comp", "s");
  for (const CurvePoint& p : c.points)
    std::printf("%6d %10.3f %10.3f %8.4f %8.4f %10.1f %8.1f\n", p.components, p.vertexMeanMm,
                p.vertexMaxMm, p.rlRelativeResidual, p.raRelativeResidual, p.nonzerosPerComponent,
                p.seconds);
}

}  // namespace panoman::app
