// panoman — the command-line tool: template, skeleton, rla, reconstruct, bench. Every subcommand
// has
// --help; errors go to stderr as one line and exit with code 2.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/bench_drag.h"
#include "app/components_command.h"
#include "app/curve_command.h"
#include "app/export_commands.h"
#include "app/expressions_command.h"
#include "app/fit_command.h"
#include "app/makehuman_command.h"
#include "app/model_commands.h"
#include "app/omp_limit.h"
#include "app/progress.h"
#include "app/shapes_command.h"
#include "core/base/error.h"
#include "core/data/synth.h"
#include "core/geometry/reconstruct.h"
#include "core/geometry/rla.h"
#include "core/geometry/topology.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_io.h"
#include "core/io/rla_io.h"
#include "core/io/template_mesh.h"
#include "core/model/model.h"
#include "core/rig/articulation.h"
#include "core/rig/eyes.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/face_rig.h"
#include "core/rig/mh_body.h"
#include "core/rig/skeleton.h"
#include "core/rig/template_rig.h"

namespace {

using namespace panoman;

constexpr int kBadInput = 2;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void runTemplate(const std::string& templatePath, const std::string& out) {
  const TriMesh t = loadTemplate(templatePath);
  const std::string assets = defaultAssetsDir();
  const Skeleton skeleton = readSkeleton(assets + "/skeleton.json", static_cast<int>(t.V.rows()));
  const std::optional<BodyDressing> d = loadBodyDressing(
      assets, t.F, t.V, Eigen::SparseMatrix<double>(skeleton.regressor), skeleton.names);
  writeBody(out, t, d ? &*d : nullptr);
}

/// The template's skeleton to `out` (JSON): computeTemplateSkeleton, then (unless `geometric`)
/// its joints refitted over MakeHuman's people (fitMhJointRegressor, assets/makehuman);
/// optionally the template with a small octahedron at every joint (`obj`, for viewing) and a
/// table of the joints on stdout.
void runSkeleton(const std::string& templatePath, const std::string& out, const std::string& obj,
                 bool table, bool geometric, const MhJointFitOptions& fit) {
  const TriMesh mesh = loadTemplate(templatePath);
  Skeleton skeleton = computeTemplateSkeleton(mesh.V, mesh.F);
  MhJointFitReport report;
  if (!geometric)
    skeleton = fitMhJointRegressor(skeleton, loadMakeHumanAssets(defaultAssetsDir() + "/makehuman"),
                                   mesh.V, mesh.F, fit, &report);
  writeSkeleton(out, skeleton);
  if (!geometric) {  // after the write, so a bad --out gives its one line only
    double fitted = 0, before = 0;
    for (std::size_t j = 0; j < report.joints.size(); ++j) {
      fitted += report.validationMm[j];
      before += report.geometricMm[j];
    }
    const double n = static_cast<double>(report.joints.size());
    std::fprintf(stderr,
                 "refitted %zu joints (and their mirror images) over MakeHuman's people: %.2f mm "
                 "mean on the validation people (geometric joints: %.2f mm)\n",
                 report.joints.size(), fitted / n, before / n);
    if (!report.posedMm.empty()) {
      double posed = 0, posedBefore = 0, restBefore = 0;
      for (std::size_t j = 0; j < report.joints.size(); ++j) {
        posed += report.posedMm[j];
        posedBefore += report.posedRestOnlyMm[j];
        restBefore += report.restOnlyMm[j];
        if (table)
          std::fprintf(stderr,
                       "  %-10s rest %6.2f mm (rest-fitted %6.2f), posed %6.2f mm (%6.2f), mu %g\n",
                       report.joints[j].c_str(), report.validationMm[j], report.restOnlyMm[j],
                       report.posedMm[j], report.posedRestOnlyMm[j], report.posedWeight[j]);
      }
      std::fprintf(stderr,
                   "posed validation bodies: regressed joints %.2f mm mean from the posed "
                   "skeleton's (fitted on rest bodies alone: %.2f mm; their rest %.2f mm)\n",
                   posed / n, posedBefore / n, restBefore / n);
    }
  }
  const Points J = regressJoints(skeleton, mesh.V);
  if (!obj.empty()) {
    const double r = 0.004;  // octahedron half-size (m)
    const Eigen::Index nV = mesh.V.rows(), nF = mesh.F.rows(), nJ = J.rows();
    TriMesh view{Points(nV + 6 * nJ, 3), Triangles(nF + 8 * nJ, 3)};
    view.V.topRows(nV) = mesh.V;
    view.F.topRows(nF) = mesh.F;
    const int faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                             {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    for (Eigen::Index j = 0; j < nJ; ++j) {
      const Eigen::Index b = nV + 6 * j;
      for (int k = 0; k < 6; ++k) {
        Eigen::RowVector3d d = Eigen::RowVector3d::Zero();
        d[k / 2] = k % 2 ? -r : r;
        view.V.row(b + k) = J.row(j) + d;
      }
      for (int k = 0; k < 8; ++k)
        view.F.row(nF + 8 * j + k) << static_cast<int>(b + faces[k][0]),
            static_cast<int>(b + faces[k][1]), static_cast<int>(b + faces[k][2]);
    }
    writeMesh(obj, view);
  }
  if (table) {
    std::printf("%-12s %-12s %9s %9s %9s %8s\n", "joint", "parent", "x", "y", "z", "vertices");
    for (int j = 0; j < skeleton.numJoints(); ++j) {
      const int p = skeleton.parents[static_cast<size_t>(j)];
      std::printf("%-12s %-12s %9.4f %9.4f %9.4f %8d\n",
                  skeleton.names[static_cast<size_t>(j)].c_str(),
                  p < 0 ? "-" : skeleton.names[static_cast<size_t>(p)].c_str(), J(j, 0), J(j, 1),
                  J(j, 2), static_cast<int>(skeleton.regressor.row(j).nonZeros()));
    }
  }
}

void runFaceLandmarks(const std::string& templatePath, const std::string& out) {
  const TriMesh t = loadTemplate(templatePath);
  writeFaceLandmarks(out, computeFaceLandmarks(t.V, t.F), t.V);
}

/// Poses REST (default: the template) with NAME=WEIGHT settings of the face rig.
void runExpression(const std::string& templatePath, const std::string& restPath,
                   const std::vector<std::string>& settings, const std::string& out) {
  const TriMesh t = loadTemplate(templatePath);
  TriMesh rest = restPath.empty() ? t : readMesh(restPath);
  if (rest.V.rows() != t.V.rows() || rest.F != t.F)
    throw Error(restPath + ": is not a shape of the template (other vertices or triangles)");
  const FaceRig rig = buildFaceRig(rest.V, rest.F, computeFaceLandmarks(t.V, t.F));
  std::vector<double> w(expressionNames().size(), 0.0);
  for (const std::string& s : settings) {
    const size_t eq = s.find('=');
    const std::string name = s.substr(0, eq);
    double value = 1;
    if (eq != std::string::npos) {
      try {
        size_t used = 0;
        value = std::stod(s.substr(eq + 1), &used);
        if (used != s.size() - eq - 1) throw std::invalid_argument(s);
      } catch (const std::exception&) {
        throw Error("expression: '" + s + "' is not NAME=WEIGHT with a number for WEIGHT");
      }
    }
    w[static_cast<size_t>(expressionIndex(name))] = value;
  }
  writeMesh(out, TriMesh{applyExpressions(rig, rest.V, w), rest.F});
}

void runSynth(const std::string& templatePath, SynthOptions options) {
  const TemplateRig rig = buildTemplateRig(templatePath, defaultAssetsDir());
  checkSynthInputs(rig, options);  // fail with one line before any progress is shown
  app::ProgressBar bar;
  options.progress = std::ref(bar);
  const SynthReport r = synthesiseDataset(rig, options);
  std::printf("dataset in %s (%.1f s): %d identities, extra self-intersections at most %d\n",
              options.outDir.c_str(), r.seconds, r.identities, r.identitySelfIntersectionsMax);
  std::printf("shape PCA explained variance:");
  double total = 0;
  for (double v : r.explainedVariance) {
    total += v;
    std::printf(" %.3f", v);
  }
  std::printf(" (10 components: %.3f)\n", total);
  std::printf("%-6s %8s %10s %9s %14s %16s %7s\n", "subset", "samples", "identities", "redrawn",
              "max inverted %", "edge ratio range", "finite");
  for (const SubsetQuality& q : r.subsets)
    std::printf("%-6s %8d %10d %9d %14.4f %8.3f..%-7.3f %7s\n", q.name.c_str(), q.samples,
                q.identities, q.rejected, 100.0 * q.worstInvertedFraction, q.minEdgeRatio,
                q.maxEdgeRatio, q.finite ? "yes" : "NO");
}

/// Summary of a model file: counts, non-zeros, MLP, training data, date.
void runInfo(const std::string& path, bool json) {
  const std::string file = app::modelPathOrBuiltin(path);
  const ModelInfo info = describeModel(loadModel(file), file);
  const nlohmann::json j = toJson(info);
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  for (const auto& [key, value] : j.items())
    std::printf("%-22s %s\n", key.c_str(), value.dump().c_str());
}

/// Reads REST and a second mesh that must share its vertex count and triangles.
std::pair<TriMesh, TriMesh> readPair(const std::string& restPath, const std::string& posePath) {
  TriMesh rest = readMesh(restPath), pose = readMesh(posePath);
  if (pose.V.rows() != rest.V.rows())
    throw Error(posePath + ": has " + std::to_string(pose.V.rows()) + " vertices, " + restPath +
                " has " + std::to_string(rest.V.rows()) + "; both must be poses of one mesh");
  if (pose.F != rest.F)
    throw Error(posePath + ": its triangles differ from those of " + restPath +
                "; both must be poses of one mesh");
  return {std::move(rest), std::move(pose)};
}

void runRla(const std::string& restPath, const std::string& posePath, const std::string& out) {
  const auto [rest, pose] = readPair(restPath, posePath);
  const Topology topo(rest.F, static_cast<int>(rest.V.rows()), restPath);
  topo.requireClosedConnected(restPath);
  writeRlaFile(out, topo, computeRla(topo, rest.V, pose.V));
}

void runReconstruct(const std::string& restPath, const std::string& rlaPath,
                    const std::string& out) {
  TriMesh rest = readMesh(restPath);
  const Topology topo(rest.F, static_cast<int>(rest.V.rows()), restPath);
  Reconstructor g(topo, rest.V, {}, restPath);
  const Rla x = readRlaFile(rlaPath, topo);
  writeMesh(out, TriMesh{g.reconstruct(x), rest.F});
}

nlohmann::json timingsJson(const std::vector<ReconstructTimings>& runs) {
  auto med = [&](auto field) {
    std::vector<double> v;
    for (const auto& t : runs) v.push_back(t.*field);
    return median(v);
  };
  return {{"connection_ms", med(&ReconstructTimings::connection_ms)},
          {"frames_ms", med(&ReconstructTimings::frames_ms)},
          {"orthonormal_ms", med(&ReconstructTimings::orthonormal_ms)},
          {"poisson_ms", med(&ReconstructTimings::poisson_ms)},
          {"frame_iterations", runs.back().frame_iterations}};
}

/// The sections of `bench`, in the order they run.
constexpr std::array<const char*, 5> kBenchSections = {"g", "eval", "sploc", "fit", "drag"};

/// `--only` as a set of sections; empty means all. Throws Error naming the unknown one.
std::set<std::string> benchSections(const std::string& only) {
  std::set<std::string> chosen;
  std::stringstream in(only);
  for (std::string name; std::getline(in, name, ',');) {
    if (name.empty()) continue;
    if (std::find(kBenchSections.begin(), kBenchSections.end(), name) == kBenchSections.end())
      throw Error("bench --only: unknown section '" + name + "' (g, eval, sploc, fit, drag)");
    chosen.insert(name);
  }
  if (chosen.empty())
    for (const char* name : kBenchSections) chosen.insert(name);
  return chosen;
}

nlohmann::json benchG(const std::string& templatePath, int runs, bool json) {
  using Clock = std::chrono::steady_clock;
  const TriMesh mesh = loadTemplate(templatePath);
  const Topology topo(mesh.F, static_cast<int>(mesh.V.rows()), templatePath);
  const Points pose =
      articulateLimb(mesh.V, templateLeftArm(), std::numbers::pi / 2, std::numbers::pi / 2);
  const Rla x = computeRla(topo, mesh.V, pose);

  const auto t0 = Clock::now();
  Reconstructor g(topo, mesh.V);
  const double setup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  auto measure = [&](const Rla& input, std::vector<ReconstructTimings>& parts, Points& last) {
    std::vector<double> total;
    for (int i = 0; i < runs; ++i) {
      last = g.reconstruct(input);
      parts.push_back(g.lastTimings());
      total.push_back(g.lastTimings().total_ms);
      if (!json) std::fprintf(stderr, "\rbench: g run %d/%d", i + 1, runs);
    }
    if (!json) std::fprintf(stderr, "\n");
    return median(total);
  };
  std::vector<ReconstructTimings> parts, noisyParts;
  Points V, Vn;
  const double g_ms = measure(x, parts, V);

  // Unrealisable input (uniform noise of 1e-2 on every entry): the least-squares path.
  Rla noisy = x;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1e-2, 1e-2);
  for (Eigen::Index e = 0; e < x.rl.size(); ++e) {
    noisy.rl[e] += u(rng);
    noisy.ra[e] += u(rng);
  }
  const double noisy_ms = measure(noisy, noisyParts, Vn);

  return {
      {"g_ms", g_ms},
      {"g_parts", timingsJson(parts)},
      {"g_setup_ms", setup_ms},
      {"g_runs", runs},
      {"g_pose", "template, left elbow bent 90 deg more, forearm twisted 90 deg"},
      {"g_roundtrip_max_error_m", rigidAlignedMaxError(V, pose)},
      {"g_noisy_ms", noisy_ms},
      {"g_noisy_parts", timingsJson(noisyParts)},
      {"mesh",
       {{"vertices", topo.numVertices()}, {"faces", topo.numFaces()}, {"edges", topo.numEdges()}}},
  };
}

void runBench(const std::string& templatePath, const std::string& modelPath, int runs, bool json,
              const std::string& only) {
  const std::set<std::string> sections = benchSections(only);
  nlohmann::json out = {{"machine", {{"hardware_threads", std::thread::hardware_concurrency()}}}};
  if (sections.count("g")) out.update(benchG(templatePath, runs, json));
  if (sections.count("eval")) out.update(app::benchEval(modelPath, templatePath, runs));
  if (sections.count("sploc")) out.update(app::benchSploc(templatePath));
  if (sections.count("fit")) out.update(app::benchFit(modelPath, templatePath, runs));
  if (sections.count("drag")) out.update(app::benchDrag(modelPath));
  if (json) {
    std::cout << out.dump(2) << "\n";
    return;
  }
  if (out.contains("g_ms")) {
    std::printf("g on the template (%d vertices): %.2f ms median of %d runs (setup %.1f ms)\n",
                out["mesh"]["vertices"].get<int>(), out["g_ms"].get<double>(), runs,
                out["g_setup_ms"].get<double>());
    std::printf("  parts: %s\n", out["g_parts"].dump().c_str());
    std::printf("  round trip max error: %.3g m\n", out["g_roundtrip_max_error_m"].get<double>());
    std::printf("  noisy input: %.2f ms, %s\n", out["g_noisy_ms"].get<double>(),
                out["g_noisy_parts"].dump().c_str());
  }
  if (out.contains("eval_ms")) {
    if (out["eval_ms"].is_null())
      std::printf("model evaluation: %s\n", out["eval_note"].get<std::string>().c_str());
    else
      std::printf("model evaluation (alpha, beta -> vertices): %.2f ms median, parts %s, g %s\n",
                  out["eval_ms"].get<double>(), out["eval_parts_ms"].dump().c_str(),
                  out["eval_g_parts_ms"].dump().c_str());
  }
  if (out.contains("drag_step_ms")) {
    if (out["drag_step_ms"].is_null())
      std::printf("drag session: %s\n", out["drag_note"].get<std::string>().c_str());
    else
      std::printf("drag session: %.2f ms median update (budget %.0f ms), energy after 10 still "
                  "updates / converged %.4f; CGAL ARAP %s ms per iteration\n",
                  out["drag_step_ms"].get<double>(), out["drag_budget_ms"].get<double>(),
                  out["drag_energy_ratio_10"].get<double>(),
                  out["arap_cgal_iteration_ms"].dump().c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  panoman::app::limitOpenMpThreads(argv);
  CLI::App app{"PanoMan Studio: a sparse localized components model of the whole human"};
  app.require_subcommand(1);
  std::string templatePath = kTemplatePath;

  auto* tmpl = app.add_subcommand("template", "Write the built-in template as a triangle mesh");
  std::string tmplOut;
  tmpl->add_option("--out", tmplOut, "Output mesh (.obj, .ply, .off, .stl or .glb)")->required();
  tmpl->add_option("--template", templatePath, "Template file (.zae or .dae)");

  auto* skel = app.add_subcommand(
      "skeleton", "Compute the template's skeleton (joint regressor) and write it as JSON");
  std::string skelOut, skelObj;
  bool skelTable = false;
  skel->add_option("--out", skelOut, "Output skeleton (.json), e.g. assets/skeleton.json")
      ->required();
  skel->add_option("--obj", skelObj, "Also write the template with an octahedron at each joint");
  skel->add_flag("--table", skelTable, "Print the joints (name, parent, position in m)");
  bool skelGeometric = false;
  skel->add_flag("--geometric", skelGeometric,
                 "Only the construction from the mesh, without the fit to MakeHuman's joints");
  skel->add_option("--template", templatePath, "Template file (.zae or .dae)");
  MhJointFitOptions skelFit;
  skel->add_option("--posed-people", skelFit.posedPeople,
                   "People whose posed bodies also train the regressor (0: rest bodies alone)")
      ->check(CLI::Range(0, 160));
  skel->add_option("--poses-per-person", skelFit.posesPerPerson, "Poses of each posed person")
      ->check(CLI::Range(1, 100));
  auto* faceLm =
      app.add_subcommand("face-landmarks", "Write the template's face landmarks as JSON");
  std::string faceLmOut;
  faceLm->add_option("--out", faceLmOut, "Output .json (assets/face_landmarks.json)")->required();
  faceLm->add_option("--template", templatePath, "Template file (.zae or .dae)");

  auto* expr = app.add_subcommand("expression", "Pose a face with the expression rig");
  std::vector<std::string> exprSettings;
  std::string exprRest, exprOut;
  expr->add_option("SETTING", exprSettings, "NAME=WEIGHT (WEIGHT 1 if left out), e.g. smile_L=0.5")
      ->required();
  expr->add_option("--rest", exprRest,
                   "Rest shape of the template (.obj/.ply/.off/.stl/.glb); default the template");
  expr->add_option("--out", exprOut, "Output mesh (.obj, .ply, .off, .stl or .glb)")->required();
  expr->add_option("--template", templatePath, "Template file (.zae or .dae)");

  auto* rla = app.add_subcommand("rla", "RL / RA vectors of POSE against REST (paper Eq. 1)");
  std::string restPath, posePath, rlaOut;
  rla->add_option("REST", restPath, "Rest mesh (.obj, .ply, .off, .stl or .glb)")->required();
  rla->add_option("POSE", posePath, "Pose of the same mesh")->required();
  rla->add_option("--out", rlaOut, "Output .npz with rl, ra (float64) and edges (int32)")
      ->required();

  auto* rec = app.add_subcommand("reconstruct", "g: a mesh from REST and RL / RA vectors");
  std::string recRest, recRla, recOut;
  rec->add_option("REST", recRest, "Rest mesh (.obj, .ply, .off, .stl or .glb)")->required();
  rec->add_option("RLA", recRla, ".npz written by `panoman rla`")->required();
  rec->add_option("--out", recOut, "Output mesh, same vertex order as REST")->required();

  auto* info = app.add_subcommand("info", "Summarise a model file (--json for one JSON object)");
  std::string infoModel;
  bool infoJson = false;
  info->add_option("MODEL", infoModel, "Model file (.npz); default the built-in model");
  info->add_flag("--json", infoJson, "Print one JSON object");

  auto* synth = app.add_subcommand(
      "synth", "Synthesise the built-in training data: identities, body, face and hand subsets");
  SynthOptions synthOptions;
  synth->add_option("--out", synthOptions.outDir, "Output folder")->required();
  synth->add_flag("--quick", synthOptions.quick, "A small dataset (seconds), for tests");
  synth->add_option("--seed", synthOptions.seed, "Random seed (same seed, same bytes)")
      ->check(CLI::NonNegativeNumber);
  synth->add_option("--threads", synthOptions.threads, "Worker threads")->check(CLI::Range(1, 64));
  synth->add_option("--bvh-dir", synthOptions.bvhDir,
                    "Folder with 01_01.bvh and Boxing_Toes.bvh (assimp-testmodels)");
  synth->add_option("--template", templatePath, "Template file (.zae or .dae)");
  synth
      ->add_option("--hold-out-units", synthOptions.holdOutUnits,
                   "Face units the face subset never shows (with their left / right partners), "
                   "e.g. mouth-open,JawDrop")
      ->delimiter(',');
  synth
      ->add_option("--face-rig-share", synthOptions.faceRigShare,
                   "Share of face samples from the synthetic face rig (0)")
      ->check(CLI::Range(0.0, 1.0));

  auto* build = app.add_subcommand(
      "build-model", "Synthesise data (or read --data) and train a model; default the built-in one");
  app::BuildModelArgs buildArgs;
  build->add_option("--data", buildArgs.dataDir,
                    "Dataset folder in `panoman synth`'s layout (your own registered meshes)");
  build->add_option("--out", buildArgs.out, "Output model (.npz); default the built-in model");
  build->add_flag("--quick", buildArgs.quick, "A small model in seconds, for tests");
  build->add_flag("--keep-data", buildArgs.keepData, "Keep the synthesised data beside the model");
  build->add_option("--components", buildArgs.components, "Counts body,face,hand (250,100,50)")
      ->delimiter(',');
  build->add_option("--mlp-coefficients", buildArgs.mlpCoefficients,
                    "Size of the MLP's compressed output head (256)")
      ->check(CLI::Range(1, 100000));
  build->add_option("--mlp-epochs", buildArgs.mlpEpochs, "MLP training epochs (400)")
      ->check(CLI::Range(0, 100000));
  build->add_option("--mlp-hidden", buildArgs.mlpHidden, "MLP hidden units (1500; 0: no MLP)")
      ->check(CLI::Range(0, 100000));
  build
      ->add_option("--mlp-weight-decay", buildArgs.mlpWeightDecay,
                   "The MLP's decoupled weight decay (AdamW)")
      ->check(CLI::Range(0.0, 10.0));
  build->add_option("--mlp-clip", buildArgs.mlpClip,
                    "Clip MLP targets at this many Huber thresholds (2; 0: no clipping)")
      ->check(CLI::Range(0.0, 1000.0));
  build->add_option("--mlp-loss", buildArgs.mlpLoss,
                    "MLP loss: vertex (squared vertex displacement through g, linearised) or rla")
      ->check(CLI::IsMember({"vertex", "rla"}));
  build->add_option("--mlp-vertex-ridge", buildArgs.mlpVertexRidge,
                    "With the vertex loss: ridge as a fraction of the metric's mean diagonal (0.01)")
      ->check(CLI::Range(0.0, 1000.0));
  build->add_option("--mlp-head-pool", buildArgs.mlpHeadPool,
                    "With the vertex loss: choose the head in the vertex metric from this many RL/RA "
                    "PCA directions (512; at most the coefficient count: the plain PCA head)")
      ->check(CLI::Range(0, 100000));
  build->add_option("--mlp-from", buildArgs.mlpFrom,
                    "Keep this model's shape and components, retrain only its MLP");
  build->add_option("--theta-mlp-from", buildArgs.thetaMlpFrom,
                    "Keep everything of this model, retrain only its theta -> beta MLP on --data");
  build
      ->add_option("--theta-mlp-hidden", buildArgs.thetaMlpHidden,
                   "Widths of the theta MLP's two hidden layers (400,600; 0: no theta MLP)")
      ->delimiter(',');
  build->add_option("--theta-mlp-epochs", buildArgs.thetaMlpEpochs, "Theta MLP training epochs")
      ->check(CLI::Range(0, 100000));
  build
      ->add_option("--theta-mlp-mirror", buildArgs.thetaMlpMirror,
                   "1: also train the theta MLP on mirrored samples, 0: not")
      ->check(CLI::Range(0, 1));
  build->add_option("--face-from", buildArgs.faceFrom,
                    "Keep this model's shape, body and hand components and MLP; retrain only its "
                    "face components (on a face-only synthesis, or --data); drops its theta MLP");
  build
      ->add_option("--hold-out-units", buildArgs.holdOutUnits,
                   "Face units the training never sees (with their left / right partners), e.g. "
                   "mouth-open,JawDrop; eval --hold-out-units reports them apart")
      ->delimiter(',');
  build
      ->add_option("--face-rig-share", buildArgs.faceRigShare,
                   "Share of face samples from the synthetic face rig (0)")
      ->check(CLI::Range(0.0, 1.0));
  build
      ->add_option("--face-support", buildArgs.faceSupport,
                   "Face components' adaptive support radii MIN,MAX in metres (0.01,0.25)")
      ->delimiter(',');
  build->add_option("--face-support-below-neck", buildArgs.faceSupportBelowNeck,
                    "Face components end this far (m) below the neck joint (0.045; <0: no limit)");
  build->add_option("--seed", buildArgs.seed, "Random seed")->check(CLI::NonNegativeNumber);
  build->add_option("--threads", buildArgs.threads, "Worker threads")->check(CLI::Range(1, 64));
  build->add_option("--template", templatePath, "Template file (.zae or .dae)");

  auto* pose = app.add_subcommand("pose", "Evaluate the model at alpha, beta and write the mesh");
  app::PoseArgs poseArgs;
  pose->add_option("MODEL", poseArgs.model, "Model file (.npz); default the built-in model");
  pose->add_option("--alpha", poseArgs.alpha, "Shape coefficients a0,a1,... (N(0,1) each)");
  pose->add_option("--shape", poseArgs.shape,
                   "Shape by gender=0..1,age=YEARS,muscle=0..1,weight=0..1,height=CM (any of "
                   "them), in place of --alpha");
  pose->add_option("--beta", poseArgs.betas, "GROUP.KIND.INDEX=VALUE, e.g. body.ra.3=0.8");
  pose->add_option("--face-preset", poseArgs.facePresets,
                   "A one-click expression NAME or NAME=STRENGTH (smile, smile-left, jaw-open, "
                   "blink-right, brows-up, ...); repeatable");
  pose->add_option("--out", poseArgs.out, "Output mesh (.obj, .ply, .off, .stl or .glb)");
  pose->add_option("--preset", poseArgs.preset,
                   "Apply a pose library preset first (--list-presets names them)");
  pose->add_option("--preset-amount", poseArgs.presetAmount,
                   "Blend towards the preset: 0 (none) .. 1 (all, the default)")
      ->check(CLI::Range(0.0, 1.0));
  pose->add_flag("--mirror", poseArgs.mirror, "Mirror the pose left <-> right");
  pose->add_option("--copy-side", poseArgs.copySide,
                   "L2R or R2L: copy one side's joint rotations, mirrored, onto the other");
  pose->add_flag("--no-fold-relax", poseArgs.noFoldRelax,
                 "With joints: keep PanoMan's mesh where it folds (no smoothing of folded skin)");
  pose->add_flag("--list-presets", poseArgs.listPresets, "Print the pose library and exit");
  pose->add_flag("--check", poseArgs.checkPresets,
                 "With --list-presets: pose every preset, count folded triangles");
  pose->add_option(
      "--sheet", poseArgs.sheet,
      "With --list-presets --check: render every preset into this PNG (and the rig-posed "
      "bodies into SHEET-rig.png)");
  pose->add_option("--save-preset", poseArgs.savePreset,
                   "Also save the joint pose to the user pose folder under this name");
  pose->add_option("--library", poseArgs.library,
                   "User pose folder (default $PANOMAN_POSES or ~/.local/share/panoman/poses)");
  pose->add_option("--joint", poseArgs.joints,
                   "NAME=x,y,z: rotate a joint by angles in degrees in its own frame (README, "
                   "Posing by joints), e.g. elbow_l=90,0,0; repeatable");
  pose->add_flag("--draft", poseArgs.draft,
                 "With --joint: the theta MLP's draft, not refined by fitting the rig's pose");
  pose->add_option("--template", templatePath, "Template file (.zae or .dae)");
  pose->add_option("--report", poseArgs.report,
                   "Also write a JSON report: height_cm, weight_kg and alpha of the body");

  auto* eval = app.add_subcommand("eval", "Held-out errors of a model (--json for one object)");
  app::EvalArgs evalArgs;
  eval->add_option("MODEL", evalArgs.model, "Model file (.npz); default the built-in model");
  eval->add_flag("--json", evalArgs.json, "Print one JSON object");
  eval->add_flag("--quick", evalArgs.quick, "A few samples per subset (tests)");
  eval->add_option("--seed", evalArgs.seed, "Seed of the held-out data")
      ->check(CLI::NonNegativeNumber);
  eval->add_option("--threads", evalArgs.threads, "Worker threads")->check(CLI::Range(1, 64));
  eval->add_option("--template", templatePath, "Template file (.zae or .dae)");
  eval->add_option("--hold-out-units", evalArgs.holdOutUnits,
                   "Face units to report apart (real_expression_held_out_*), with partners")
      ->delimiter(',')
      ->allow_extra_args(false);
  eval->add_option("--only", evalArgs.only,
                   "Measure only these parts: held-out, joint-posing, faces (default: all)")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->check(CLI::IsMember({"held-out", "joint-posing", "faces"}));
  const std::map<std::string, JointStage> jointStages = {
      {"none", JointStage::None}, {"bones", JointStage::Bones}, {"shell", JointStage::Shell}};
  eval->add_option("--joint-stage", evalArgs.jointPose.jointStage,
                   "How joint posing moves g's mesh onto the joints: bones (default), shell, none")
      ->transform(CLI::CheckedTransformer(jointStages, CLI::ignore_case));
  eval->add_option("--joint-iterations", evalArgs.jointPose.jointIterations,
                   "Passes (bones) or Gauss-Newton steps (shell) of joint posing's joint stage")
      ->check(CLI::Range(0, 100));
  eval->add_option("--joint-weight", evalArgs.jointPose.jointWeight,
                   "lambda of joint posing's joint stage (1/m^2)")
      ->check(CLI::Range(1e-3, 1e9));
  eval->add_option("--joint-ridge", evalArgs.jointPose.bonesRidge,
                   "The bones stage's ridge on its rotations (m^2/rad^2)")
      ->check(CLI::Range(1e-8, 1e3));
  double evalReachMm = -1;
  eval->add_option("--joint-reach-mm", evalReachMm,
                   "Joint stage targets at most this far from the skeleton's joints (0: the rig "
                   "body's regressed joints)")
      ->check(CLI::Range(0.0, 1e3));
  bool evalNoFoldRelax = false;
  eval->add_flag("--no-fold-relax", evalNoFoldRelax,
                 "Joint posing keeps PanoMan's mesh where it folds (no smoothing of folded skin)");

  auto* bench = app.add_subcommand("bench", "Benchmarks; prints one JSON object with --json");
  bool json = false;
  int runs = 30;
  bench->add_flag("--json", json, "Print one JSON object");
  bench->add_option("--runs", runs, "Repetitions per measurement")->check(CLI::Range(1, 100000));
  bench->add_option("--template", templatePath, "Template file (.zae or .dae)");
  std::string benchModel;
  bench->add_option("--model", benchModel, "Model for eval_ms; default the built-in model");
  std::string benchOnly;
  bench->add_option("--only", benchOnly,
                    "Comma-separated sections to run: g, eval, sploc, fit, drag (default all)");

  app::FitArgs fitArgs;
  auto* fit = app::addFitCommand(app, fitArgs);
  bool evalFit = false;
  eval->add_flag("--fit", evalFit, "Fit held-out poses from 127 feature points instead");
  FitOptions evalFitOptions;
  eval->add_option("--unobserved-prior", evalFitOptions.unobservedPriorWeight,
                   "With --fit: as fit's --unobserved-prior (0.3)")
      ->check(CLI::Range(0.0, 1e6));
  eval->add_option("--pose-prior", evalFitOptions.posePrior.neighbours,
                   "With --fit: as fit's --pose-prior (96)")
      ->check(CLI::Range(0, 100000));
  eval->add_option("--pose-prior-shrink", evalFitOptions.posePrior.shrink,
                   "With --fit: as fit's --pose-prior-shrink (100)")
      ->check(CLI::Range(0.0, 1e6));
  std::string evalSolver, evalShellSolver;
  eval->add_option("--solver", evalSolver,
                   "own or ceres: of the robust beta fits (own); with --fit, of IK (ceres)")
      ->check(CLI::IsMember({"own", "ceres"}));
  eval->add_option("--shell-solver", evalShellSolver,
                   "With --fit: own or ceres, of the fit's last Gauss-Newton step (own)")
      ->check(CLI::IsMember({"own", "ceres"}));
  app::ComponentCurveArgs curveArgs;
  auto* curve = app::addComponentCurveCommand(app, curveArgs);
  app::ImportMakeHumanArgs mhArgs;
  auto* importMh = app::addImportMakeHumanCommand(app, mhArgs);
  app::ShapesArgs shapesArgs;
  auto* shapes = app::addShapesCommand(app, shapesArgs);
  app::ExportRigArgs exportRigArgs;
  auto* exportRig = app::addExportRigCommand(app, exportRigArgs);
  app::AnimateArgs animateArgs;
  auto* animate = app::addAnimateCommand(app, animateArgs);
  app::ExpressionsArgs expressionsArgs;
  auto* expressions = app::addExpressionsCommand(app, expressionsArgs);
  app::ComponentsArgs componentsArgs;
  auto* components = app::addComponentsCommand(app, componentsArgs);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kBadInput;
  }
  try {
    if (*tmpl) runTemplate(templatePath, tmplOut);
    if (*skel) runSkeleton(templatePath, skelOut, skelObj, skelTable, skelGeometric, skelFit);
    if (*faceLm) runFaceLandmarks(templatePath, faceLmOut);
    if (*expr) runExpression(templatePath, exprRest, exprSettings, exprOut);
    if (*rla) runRla(restPath, posePath, rlaOut);
    if (*rec) runReconstruct(recRest, recRla, recOut);
    if (*info) runInfo(infoModel, infoJson);
    if (*synth) runSynth(templatePath, synthOptions);
    if (*build) {
      buildArgs.templatePath = templatePath;
      app::runBuildModel(buildArgs);
    }
    if (*pose) {
      poseArgs.templatePath = templatePath;
      app::runPose(poseArgs);
    }
    if (*eval) {
      evalArgs.templatePath = templatePath;
      evalArgs.jointPose.relaxFolds = !evalNoFoldRelax;
      if (evalReachMm >= 0) evalArgs.jointPose.targetReach_m = 1e-3 * evalReachMm;
      if (!evalSolver.empty()) {
        evalArgs.solver = parseSolver(evalSolver, "eval --solver");
        evalFitOptions.ik.solver = evalArgs.solver;
      }
      if (!evalShellSolver.empty())
        evalFitOptions.shellSolver = parseSolver(evalShellSolver, "eval --shell-solver");
      if (evalFit)
        app::runEvalFit(evalArgs.model, templatePath, evalArgs.json, evalArgs.quick, evalArgs.seed,
                        evalArgs.threads, evalFitOptions);
      else
        app::runEval(evalArgs);
    }
    if (*bench) runBench(templatePath, benchModel, runs, json, benchOnly);
    if (*curve) app::runComponentCurve(curveArgs);
    if (*fit) app::runFit(fitArgs);
    if (*importMh) app::runImportMakeHuman(mhArgs);
    if (*shapes) app::runShapes(shapesArgs);
    if (*exportRig) app::runExportRig(exportRigArgs);
    if (*animate) app::runAnimate(animateArgs);
    if (*expressions) app::runExpressions(expressionsArgs);
    if (*components) app::runComponents(componentsArgs);
  } catch (const Error& e) {
    std::fprintf(stderr, "panoman: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "panoman: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
