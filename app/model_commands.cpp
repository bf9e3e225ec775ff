#include "app/model_commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>

#include "app/body_export.h"
#include "app/progress.h"
#include "core/base/error.h"
#include "core/data/synth.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"
#include "core/io/atomic_file.h"
#include "core/io/dataset.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_image.h"
#include "core/io/mesh_io.h"
#include "core/io/template_mesh.h"
#include "core/model/face_eval.h"
#include "core/model/face_labels.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/model/shape_semantic.h"
#include "core/model/sploc.h"
#include "core/model/train.h"
#include "core/rig/articulation.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/face_rig.h"
#include "core/rig/joint_angles.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/skeleton.h"
#include "core/rig/template_rig.h"
#include "core/solve/joint_pose.h"
#include "core/solve/joint_pose_eval.h"
#include "core/solve/pose_library.h"
#include "core/solve/pose_mirror.h"

namespace panoman::app {

namespace {

namespace fs = std::filesystem;

/// Fails early, before minutes of work, if `path`'s folder cannot take the file.
void requireWritableFolder(const std::string& path) {
  fs::path folder = fs::path(path).parent_path();
  if (folder.empty()) folder = ".";
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder))
    throw Error(path + ": cannot create the folder " + folder.string() + " (" +
                (ec ? ec.message() : "not a folder") + ")");
  if (::access(folder.c_str(), W_OK) != 0)
    throw Error(path + ": the folder " + folder.string() + " is not writable");
}

/// Removes a folder when the scope ends (the synthesised data of a build).
struct RemoveOnExit {
  std::string dir;
  ~RemoveOnExit() {
    if (dir.empty()) return;
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

std::string withoutExtension(const std::string& path) {
  const fs::path p(path);
  return (p.parent_path() / p.stem()).string();
}

double parseNumber(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v))
    throw Error(what + ": '" + text + "' is not a finite number");
  return v;
}

}  // namespace

std::string modelPathOrBuiltin(const std::string& path) {
  if (!path.empty()) return path;
  const std::string builtin = builtinModelPath();
  if (!fs::exists(builtin))
    throw Error(builtin + ": the built-in model is not built yet; build it with `panoman "
                          "build-model` (or ./run.sh), or give a model file");
  return builtin;
}

void runBuildModel(const BuildModelArgs& a) {
  const std::string out = a.out.empty() ? builtinModelPath() : a.out;
  if (fs::path(out).extension() != ".npz") throw Error(out + ": the model file must end in .npz");
  requireWritableFolder(out);
  TrainOptions options = a.quick ? quickTrainOptions() : TrainOptions{};
  options.threads = a.threads;
  options.seed = a.seed;
  if (!a.components.empty()) {
    if (a.components.size() != 3)
      throw Error("--components: give three counts, body,face,hand (e.g. 250,100,50)");
    for (int g = 0; g < 3; ++g) options.groups[static_cast<std::size_t>(g)].components =
        a.components[static_cast<std::size_t>(g)];
  }
  if (a.mlpCoefficients >= 0) options.mlpCoefficients = a.mlpCoefficients;
  if (a.mlpEpochs >= 0) options.mlpEpochs = a.mlpEpochs;
  if (a.mlpHidden >= 0) options.mlpHidden = a.mlpHidden;
  if (a.mlpClip >= 0) options.mlpClip = a.mlpClip;
  if (a.mlpWeightDecay >= 0) options.mlpWeightDecay = a.mlpWeightDecay;
  if (!a.mlpLoss.empty()) options.mlpVertexLoss = a.mlpLoss == "vertex";
  if (a.mlpVertexRidge >= 0) options.mlpVertexRidge = a.mlpVertexRidge;
  if (a.mlpHeadPool >= 0) options.mlpHeadPool = a.mlpHeadPool;
  if (!a.thetaMlpHidden.empty()) options.thetaMlpHidden = a.thetaMlpHidden;
  if (a.thetaMlpEpochs >= 0) options.thetaMlpEpochs = a.thetaMlpEpochs;
  if (a.thetaMlpMirror >= 0) options.thetaMlpMirror = a.thetaMlpMirror != 0;
  if (a.faceSupportBelowNeck < 1e9) options.faceSupportBelowNeck_m = a.faceSupportBelowNeck;
  if (!a.faceSupport.empty()) {
    if (a.faceSupport.size() != 2 ||
        !(a.faceSupport[0] > 0 && a.faceSupport[1] >= a.faceSupport[0]))
      throw Error("--face-support: give MIN,MAX radii in metres, 0 < MIN <= MAX (e.g. 0.01,0.12)");
    options.groups[kGroupFace].minSupport_m = a.faceSupport[0];
    options.groups[kGroupFace].maxSupport_m = a.faceSupport[1];
  }
  if (int(!a.mlpFrom.empty()) + int(!a.thetaMlpFrom.empty()) + int(!a.faceFrom.empty()) > 1)
    throw Error(
        "--mlp-from, --theta-mlp-from and --face-from: give one of them (retrain one part "
        "at a time)");
  const std::string& from =
      !a.faceFrom.empty() ? a.faceFrom : (a.mlpFrom.empty() ? a.thetaMlpFrom : a.mlpFrom);
  if (!a.thetaMlpFrom.empty() && a.dataDir.empty())
    throw Error("--theta-mlp-from: give the dataset to train on with --data DIR");
  std::optional<PanoManModel> base;
  if (!from.empty()) base = loadModel(from);  // fail on a bad file before any work

  ProgressBar bar;
  options.progress = std::ref(bar);
  const TriMesh templ = loadTemplate(a.templatePath);
  const Topology topo(templ.F, static_cast<int>(templ.V.rows()), a.templatePath);
  std::string dataDir = a.dataDir;
  RemoveOnExit cleanup;
  if (dataDir.empty()) {
    const TemplateRig rig = buildTemplateRig(a.templatePath, defaultAssetsDir());
    SynthOptions so;
    so.outDir = withoutExtension(out) + ".data";
    so.quick = a.quick;
    so.seed = a.seed;
    so.threads = a.threads;
    so.holdOutUnits = a.holdOutUnits;
    so.faceRigShare = a.faceRigShare;
    so.faceOnly = !a.faceFrom.empty();
    checkSynthInputs(rig, so);
    if (!a.keepData) cleanup.dir = so.outDir;
    so.progress = std::ref(bar);
    synthesiseDataset(rig, so);
    dataDir = so.outDir;
  }
  const Skeleton skeleton =
      readSkeleton(defaultAssetsDir() + "/skeleton.json", static_cast<int>(templ.V.rows()));
  const Dataset data = readDataset(dataDir, topo);
  if (!base) checkTrainable(data, options);
  if (!a.thetaMlpFrom.empty()) checkThetaMlpTrainable(*base, data, topo, options);
  checkDatasetRegistered(data, topo, a.threads, std::ref(bar));
  TrainReport report;
  PanoManModel model;
  if (base) {
    model = std::move(*base);
    if (!a.faceFrom.empty())
      retrainFace(model, data, topo, skeleton, options, &report);
    else if (!a.thetaMlpFrom.empty())
      retrainThetaMlp(model, data, topo, options, &report);
    else
      retrainCorrection(model, data, topo, options, &report);
  } else {
    model = trainModel(data, topo, templ.V, skeleton, options, &report);
  }
  saveModel(out, model);
  const nlohmann::json j = toJson(report);
  writeFileAtomically(withoutExtension(out) + ".train.json", j.dump(2) + "\n");

  std::printf("model %s (trained in %.1f s)\n", out.c_str(), report.seconds);
  std::printf("%-5s %-3s %8s %7s %5s %10s %8s %8s %9s\n", "group", "kind", "samples", "frames",
              "K", "nnz/E", "s/iter", "total s", "residual");
  for (const auto& d : report.decompositions)
    std::printf("%-5s %-3s %8d %7d %5d %10.3f %8.3f %8.1f %9.4f\n", d.group.c_str(),
                d.kind.c_str(), d.samples, d.frames, d.components,
                static_cast<double>(d.nonzeros) / model.numEdges(), d.secondsPerIteration,
                d.seconds, d.relativeResidual);
  const MlpReport& m = report.mlp;
  if (m.hidden > 0)
    std::printf(
        "mlp: %d -> %d -> %d coefficients -> %d; best epoch %d of %d; validation residual %.4g, "
        "with the MLP %.4g (head floor %.4g) in %.1f s\n",
        m.inputs, m.hidden, m.coefficients, m.outputs, m.bestEpoch, m.epochs,
        m.validationResidual, m.validationWithMlp, m.validationProjected, m.seconds);
  if (m.hidden > 0)
    std::printf(
        "mlp loss %s: the head's share of the validation residual moves vertices by %.3f mm rms "
        "(linearised at rest), the MLP's error in it by %.3f mm\n",
        m.vertexLoss ? "vertex" : "rla", 1e3 * std::sqrt(m.validationVertexHead),
        1e3 * std::sqrt(m.validationVertexWithMlp));
  if (m.hidden > 0 && m.headPool > 0)
    std::printf("mlp head: chosen in the vertex metric from %d RL/RA directions, which move "
                "vertices by %.3f mm rms\n",
                m.headPool, 1e3 * std::sqrt(m.validationVertexPool));
  const ThetaMlpReport& t = report.thetaMlp;
  const ThetaMlpVertexFigures& tv = t.validationBodyVertices;
  if (t.trained) {
    std::printf(
        "theta mlp: %d -> %d -> %d -> %d; best epoch %d of %d; validation MSE of beta %.4g "
        "(predicting the mean %.4g, zero %.4g) in %.1f s (beta fits %.1f s)\n",
        t.inputs, t.hidden[0], t.hidden[1], t.outputs, t.bestEpoch, t.epochs, t.validation.mse,
        t.validation.mseMean, t.validation.mseZero, t.seconds, t.fitSeconds);
    std::printf(
        "theta mlp on %d validation body samples: %.2f mm from the fitted beta's vertices (max "
        "%.1f mm; the mean beta %.2f mm)\n",
        tv.samples, tv.meanMm, tv.maxMm, tv.meanMmMeanBeta);
  } else if (!t.note.empty()) {
    std::printf("theta mlp: %s\n", t.note.c_str());
  }
}

namespace {

PoseLibrary poseLibrary(const TemplateRig& rig, const std::string& folder) {
  PoseLibrary lib = builtinPoseLibrary(rig);
  addUserPoses(lib, folder.empty() ? userPoseFolder() : folder);
  return lib;
}

/// `panoman pose --list-presets [--check]`: the library, and with --check how many triangles
/// each joint preset folds on the rig-posed body and on the model's (flippedTriangles against
/// the rest), and how long applying it takes.
void listPresets(const PanoManModel& model, const PoseArgs& a) {
  const TemplateRig rig = buildTemplateRig(a.templatePath, defaultAssetsDir());
  const PoseLibrary lib = poseLibrary(rig, a.library);
  if (!a.checkPresets) {
    for (const PosePreset& p : lib.presets)
      std::printf("%-8s %s\n", p.category.c_str(), p.name.c_str());
    return;
  }
  JointPoser poser(model, rig);
  const Topology& topo = rig.topo;
  int clean = 0, cleanRig = 0, n = 0;
  JointPoseOptions options;
  options.relaxFolds = !a.noFoldRelax;
  std::printf("%-8s %-32s %10s %10s %8s %8s %8s\n", "category", "preset", "rig folds",
              "model folds", "apply s", "relaxed", "moved mm");
  std::vector<Image> tiles, rigTiles;
  RenderView view;
  view.width = 160;
  view.height = 240;
  view.yaw_rad = 0.5;
  for (const PosePreset& p : lib.presets) {
    if (p.jointsDeg.empty()) continue;
    const SkeletonPose pose = applyPreset(poser.joints(), poser.axes(), p, {});
    const JointPoseResult r = poser.pose(pose, options);
    if (!a.sheet.empty()) {
      tiles.push_back(renderMesh(r.V, model.faces, view));
      rigTiles.push_back(renderMesh(r.rigV, model.faces, view));
    }
    const auto rigFolds = flippedTriangles(topo, poser.rest(), r.rigV).size();
    const auto folds = flippedTriangles(topo, poser.rest(), r.V).size();
    ++n;
    clean += folds == 0;
    cleanRig += rigFolds == 0;
    // relaxed: the folded edges the relaxation found and left (before -> after); moved: its
    // largest vertex move (core/rig/fold_free.h).
    const std::string relaxed =
        std::to_string(r.folds.before) + "->" + std::to_string(r.folds.after);
    std::printf("%-8s %-32s %10zu %10zu %8.3f %8s %8.2f\n", p.category.c_str(), p.name.c_str(),
                rigFolds, folds, r.seconds, relaxed.c_str(), 1000 * r.folds.maxMove_m);
  }
  std::printf("%d of %d presets fold-free on the model, %d on the rig-posed body\n", clean, n,
              cleanRig);
  if (!tiles.empty()) {
    writePng(a.sheet, contactSheet(tiles, 11));
    // The rig-posed bodies the model's were fitted to, beside it: SHEET-rig.png.
    const std::filesystem::path sheet(a.sheet);
    writePng((sheet.parent_path() / (sheet.stem().string() + "-rig.png")).string(),
             contactSheet(rigTiles, 11));
  }
}

}  // namespace

void runPose(const PoseArgs& a) {
  const std::string path = modelPathOrBuiltin(a.model);
  const PanoManModel model = loadModel(path);
  if (a.listPresets) {
    listPresets(model, a);
    return;
  }
  if (a.out.empty()) throw Error("--out is required: the mesh file to write");
  if (!a.copySide.empty() && a.copySide != "L2R" && a.copySide != "R2L")
    throw Error("--copy-side '" + a.copySide + "': expected L2R or R2L");
  ModelParams p = neutralParams(model);
  if (!a.shape.empty() && !a.alpha.empty())
    throw Error("--shape and --alpha both set the shape: give one of them");
  std::optional<SemanticAlpha> semantic;
  if (!a.shape.empty()) {
    semantic = alphaFromSemantic(model, parseSemanticShape(a.shape, "--shape"));
    p.alpha = semantic->alpha;
  }
  if (!a.alpha.empty()) {
    std::vector<double> values;
    std::stringstream ss(a.alpha);
    for (std::string item; std::getline(ss, item, ',');)
      values.push_back(parseNumber(item, "--alpha"));
    if (values.size() > static_cast<std::size_t>(kModelShapeComponents))
      throw Error("--alpha: " + std::to_string(values.size()) + " values, the model has " +
                  std::to_string(kModelShapeComponents) + " shape components");
    for (std::size_t i = 0; i < values.size(); ++i) p.alpha[static_cast<Eigen::Index>(i)] = values[i];
  }
  for (const std::string& b : a.betas) {
    const auto eq = b.find('=');
    const std::string key = b.substr(0, eq);
    const auto d1 = key.find('.'), d2 = key.find('.', d1 == std::string::npos ? d1 : d1 + 1);
    if (eq == std::string::npos || d1 == std::string::npos || d2 == std::string::npos)
      throw Error("--beta '" + b + "': expected GROUP.KIND.INDEX=VALUE, e.g. body.rl.17=0.5");
    const std::string group = key.substr(0, d1), kind = key.substr(d1 + 1, d2 - d1 - 1);
    int g = -1, k = -1;
    for (int i = 0; i < kModelGroups; ++i)
      if (group == kModelGroupNames[i]) g = i;
    for (int i = 0; i < kModelKinds; ++i)
      if (kind == kModelKindNames[i]) k = i;
    if (g < 0) throw Error("--beta '" + b + "': unknown group '" + group + "' (body, face, hand)");
    if (k < 0) throw Error("--beta '" + b + "': unknown kind '" + kind + "' (rl, ra)");
    const double index = parseNumber(key.substr(d2 + 1), "--beta '" + b + "' index");
    const int count = model.numComponents(k, g);
    if (index != std::floor(index) || index < 0 || index >= count)
      throw Error("--beta '" + b + "': index out of range, " + group + "." + kind + " has " +
                  std::to_string(count) + " components (0.." + std::to_string(count - 1) + ")");
    p.beta[k][g][static_cast<Eigen::Index>(index)] = parseNumber(b.substr(eq + 1), "--beta '" + b + "' value");
  }
  if (!a.facePresets.empty()) {
    const Topology topo(model.faces, model.numVertices(), path);
    const std::vector<BetaPreset> presets =
        faceExpressionPresets(model, topo, loadMakeHumanAssets(defaultAssetsDir() + "/makehuman"));
    for (const std::string& item : a.facePresets) {
      const auto eq = item.find('=');
      const double strength = eq == std::string::npos ? 1.0
                                                      : parseNumber(item.substr(eq + 1),
                                                                    "--face-preset '" + item + "'");
      applyBetaPreset(model, findBetaPreset(presets, item.substr(0, eq)), strength, p);
    }
  }
  if (!a.report.empty()) {  // before the mesh is written, so a bad --report leaves no mesh
    const std::filesystem::path dir = std::filesystem::path(a.report).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw Error(a.report + ": cannot write the report, folder " + dir.string() +
                  " does not exist");
  }
  Points V;
  nlohmann::json jointReport;
  const bool byJoints =
      !a.joints.empty() || !a.preset.empty() || !a.copySide.empty() || !a.savePreset.empty();
  if (byJoints) {
    // Posing by joints: beta from the rotations (core/solve/joint_pose.h), not from --beta.
    if (!a.betas.empty())
      throw Error("--beta and --joint / --preset both set the pose: give one of them");
    std::map<std::string, Eigen::Vector3d> angles;
    for (const std::string& item : a.joints) {
      const auto [name, degrees] = parseJointAngles(item, "--joint");
      if (std::find(model.jointNames.begin(), model.jointNames.end(), name) ==
          model.jointNames.end())
        throw Error("--joint '" + item + "': unknown joint '" + name +
                    "' (the joints are listed in README.md, Posing by joints)");
      angles[name] = degrees;
    }
    const TemplateRig rig = buildTemplateRig(a.templatePath, defaultAssetsDir());
    JointPoser poser(model, rig, p.alpha);
    SkeletonPose pose;
    pose.local.assign(poser.joints().names.size(), Eigen::Matrix3d::Identity());
    if (!a.preset.empty()) {
      const PoseLibrary lib = poseLibrary(rig, a.library);
      const PosePreset* preset = lib.find(a.preset);
      if (!preset)
        throw Error("--preset '" + a.preset +
                    "': no such preset (`panoman pose --list-presets` lists them)");
      pose = applyPreset(poser.joints(), poser.axes(), *preset, pose, a.presetAmount);
    }
    pose = poseFromAngles(poser.joints(), poser.axes(), angles, pose);
    if (!a.copySide.empty()) {
      // One side's rotations, mirrored, onto the other side; the midline keeps its own.
      const std::vector<int> partner = jointMirrorMap(poser.joints().names);
      const std::string from = a.copySide == "L2R" ? "_l" : "_r";
      const SkeletonPose mirrored = mirrorSkeletonPose(pose, poser.joints().names);
      for (std::size_t j = 0; j < partner.size(); ++j) {
        const std::string& n = poser.joints().names[j];
        if (partner[j] != static_cast<int>(j) && n.compare(n.size() - 2, 2, from) != 0)
          pose.local[j] = mirrored.local[j];
      }
    }
    if (a.mirror) pose = mirrorSkeletonPose(pose, poser.joints().names);
    if (!a.savePreset.empty()) {
      const std::string saved =
          saveUserPose(a.library.empty() ? userPoseFolder() : a.library,
                       presetFromPose(a.savePreset, "user", poser.joints(), poser.axes(), pose));
      std::fprintf(stderr, "saved the pose as %s\n", saved.c_str());
    }
    JointPoseOptions options;
    options.refine = !a.draft;
    options.relaxFolds = !a.noFoldRelax;
    const JointPoseResult r = poser.pose(pose, options);
    V = r.V;
    p = r.params;
    for (const auto& [name, degrees] : angles) {
      const auto j = static_cast<std::size_t>(
          std::find(model.jointNames.begin(), model.jointNames.end(), name) -
          model.jointNames.begin());
      const Eigen::Vector3d d = anglesFromRotation(poser.axes()[j], pose.local[j]);
      jointReport[name] = {d.x(), d.y(), d.z()};
    }
  } else {
    if (a.mirror) {
      // A pose of beta alone: mirrored in the components (core/solve/pose_mirror.h).
      const TemplateRig rig = buildTemplateRig(a.templatePath, defaultAssetsDir());
      p = BetaMirror(model, mirrorMap(rig.mesh.V)).mirror(p);
    }
    V = evaluateModel(model, p);
  }
  writeModelBody(a.out, V, model);
  if (!a.report.empty()) {
    // Height and weight are the body's, measured on its rest shape (a pose does not change them).
    const Points rest = modelRestShape(model, p.alpha);
    nlohmann::json j = {{"height_cm", bodyHeightCm(rest)},
                        {"weight_kg", bodyWeightKg(rest, model.faces)},
                        {"weight_density_kg_m3", kBodyDensity_kgm3},
                        {"alpha", std::vector<double>(p.alpha.data(), p.alpha.data() + p.alpha.size())}};
    if (semantic) j["height_modifier"] = semantic->heightModifier;
    if (!jointReport.is_null()) j["joints_deg"] = jointReport;  // as applied, within the limits
    writeFileAtomically(a.report, j.dump(2) + "\n");
  }
}

}  // namespace panoman::app

namespace panoman::app {

void runEval(const EvalArgs& a) {
  const std::string path = modelPathOrBuiltin(a.model);
  const PanoManModel model = loadModel(path);
  const TemplateRig rig = buildTemplateRig(a.templatePath, defaultAssetsDir());
  HeldOutOptions o;
  o.quick = a.quick;
  o.seed = a.seed;
  o.threads = a.threads;
  o.betaSolver = a.solver;
  ProgressBar bar;
  o.progress = std::ref(bar);
  const auto wanted = [&](const std::string& part) {
    return a.only.empty() || std::find(a.only.begin(), a.only.end(), part) != a.only.end();
  };
  nlohmann::json j = nlohmann::json::object();
  std::optional<HeldOutReport> r;
  std::optional<JointPosingReport> jp;
  std::optional<RealExpressionReport> faces;
  if (wanted("held-out")) {
    r = evaluateHeldOut(model, rig, o);
    j.update(toJson(*r));
  }
  if (wanted("joint-posing")) {
    JointPosingOptions jo;
    jo.quick = a.quick;
    jo.seed = a.seed;
    jo.refine = a.jointPose;
    jo.refine.betaSolver = a.solver;
    jo.progress = std::ref(bar);
    jp = evaluateJointPosing(model, rig, jo);
    j.update(toJson(*jp));
  }
  if (wanted("faces")) {
    faces =
        evaluateRealExpressions(model, rig, loadMakeHumanAssets(defaultAssetsDir() + "/makehuman"),
                                a.holdOutUnits, a.quick);
    j.update(toJson(*faces));
  }
  j["model"] = path;
  j["solver"] = solverName(a.solver);
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("held-out errors of %s (mm, after rigid alignment)\n", path.c_str());
  if (r) {
    std::printf("%-28s %8s %10s %10s %14s %12s\n", "subset", "samples", "mean", "max",
                "mean (no MLP)", "region mean");
    for (const SubsetErrors* e :
         {&r->body, &r->bodyGenerator, &r->face, &r->hand, &r->motion, &r->composite})
      std::printf("%-28s %8d %10.3f %10.3f %14.3f %12.3f\n", e->name.c_str(), e->samples, e->meanMm,
                  e->maxMm, e->meanMmComponentsOnly, e->regionMeanMm);
    for (const TwistResult& t : r->twist)
      std::printf(
          "forearm twist %3.0f deg: min section area %.3f (PanoMan), %.3f (LBS), %.3f (rig)\n",
          t.degrees, t.areaRatio, t.areaRatioLbs, t.areaRatioRig);
  }
  if (jp) {
    std::printf(
        "posing by joints, %d poses: refined joints %.2f mm mean, %.2f max (%s), vertices %.2f "
        "mm mean (the rest mesh's joints %.2f mm; the rig's own body %.2f mm, %.2f max (%s))\n",
        jp->poses, jp->refined.jointMeanMm, jp->refined.jointMaxMm,
        jp->refined.jointMaxName.c_str(), jp->refined.vertexMeanMm, jp->restJointMeanMm,
        jp->rigJointMeanMm, jp->rigJointMaxMm, jp->rigJointMaxName.c_str());
    if (jp->hasDraft)
      std::printf(
          "posing by joints, draft (theta MLP): joints %.2f mm mean, %.2f max, vertices "
          "%.2f mm mean\n",
          jp->draft.jointMeanMm, jp->draft.jointMaxMm, jp->draft.vertexMeanMm);
  }
  if (faces) {
    std::printf(
        "real expressions (MakeHuman's units, mm on the moved vertices): given %.3f (%.0f %% "
        "of %.3f), pose units %.3f (%.0f %%)",
        faces->given.meanMm, 100 * faces->given.relative, faces->given.displacementMm,
        faces->poses.meanMm, 100 * faces->poses.relative);
    if (!faces->heldOutNames.empty())
      std::printf(", held out %.3f (%.0f %%)", faces->heldOut.meanMm,
                  100 * faces->heldOut.relative);
    std::printf("; face locality %.3f mm (%s)\n", faces->localityMaxMm,
                faces->localityWorst.c_str());
  }
  if (jp)
    std::printf(
        "mirroring: by theta %.2f mm, by beta %.2f mm from the reflected mesh; beta "
        "mirrored twice %.4f mm at most\n",
        jp->mirrorThetaMeanMm, jp->mirrorBetaMeanMm, jp->mirrorTwiceMaxMm);
  if (r) std::printf("non-zeros per edge %.2f; %.1f s\n", r->nonzerosPerEdge, r->seconds);
}

}  // namespace panoman::app

namespace panoman::app {

nlohmann::json benchEval(const std::string& modelPath, const std::string& templatePath, int runs) {
  const std::string path = modelPath.empty() ? builtinModelPath() : modelPath;
  if (!fs::exists(path))
    return {{"eval_ms", nullptr},
            {"eval_note", path + " does not exist; build it with `panoman build-model`"}};
  const PanoManModel model = loadModel(path);
  const TemplateRig rig = buildTemplateRig(templatePath, defaultAssetsDir());
  std::mt19937_64 rng(11);
  const auto frames = anatomicalFrames(rig.skin.joints);
  SkeletonPose pose = sampleBodyPose(rig.skin.joints, frames, rng, 0.7);
  const SkeletonPose gesture = sampleHandPose(rig.skin.joints, frames, rng);
  // Fingers (the joints below the wrists) from the gesture.
  std::vector<char> finger(pose.local.size(), 0);
  for (std::size_t j = 0; j < pose.local.size(); ++j) {
    const int parent = rig.skin.joints.parents[j];
    if (parent < 0) continue;
    const auto pj = static_cast<std::size_t>(parent);
    finger[j] = finger[pj] || rig.skin.joints.names[pj].rfind("wrist", 0) == 0;
    if (finger[j]) pose.local[j] = gesture.local[j];
  }
  std::vector<double> w(expressionNames().size(), 0.0);
  w[0] = 0.6;
  const FaceRig face =
      buildFaceRig(rig.mesh.V, rig.mesh.F, readFaceLandmarks(defaultAssetsDir() + "/face_landmarks.json"));
  const Points target = skinMesh(rig.skin, applyExpressions(face, rig.mesh.V, w), pose);
  const Rla r = computeRla(rig.topo, rig.mesh.V, target);
  ModelParams p = fitBeta(model, r.rl, r.ra);
  // The editor's evaluator (warm-started frames, incremental blend) and, interleaved in the same
  // run so that both see the same load, a cold one (every call from the tree-propagated frames,
  // as fits and training evaluate) for comparison.
  ModelEvaluator evaluator(model, interactiveReconstructorOptions());
  ModelEvaluator cold(model, modelReconstructorOptions());
  ModelEvaluator draft(model, draftReconstructorOptions());  // the editor's while a slider moves
  evaluator.evaluate(p);  // builds the rest shape once, as the editor does on start
  cold.evaluate(p);
  draft.evaluate(p);
  std::vector<double> total, blend, mlp, g, iterations, coldTotal, coldG, coldIterations;
  std::vector<double> gConnection, gFrames, gOrthonormal, gPoisson, draftTotal;
  double draftMaxM = 0;
  const double start = p.beta[kKindRa][kGroupBody][0];
  for (int i = 0; i < runs; ++i) {
    p.beta[kKindRa][kGroupBody][0] = start + 0.3 * std::sin(0.2 * i);
    evaluator.evaluate(p);
    const ModelTimings& t = evaluator.lastTimings();
    total.push_back(t.total_ms);
    blend.push_back(t.blend_ms);
    mlp.push_back(t.mlp_ms);
    g.push_back(t.g_ms);
    iterations.push_back(t.g.frame_iterations);
    gConnection.push_back(t.g.connection_ms);
    gFrames.push_back(t.g.frames_ms);
    gOrthonormal.push_back(t.g.orthonormal_ms);
    gPoisson.push_back(t.g.poisson_ms);
    const Points& converged = cold.evaluate(p);
    draftMaxM = std::max(draftMaxM, (draft.evaluate(p) - converged).rowwise().norm().maxCoeff());
    draftTotal.push_back(draft.lastTimings().total_ms);
    const ModelTimings& c = cold.lastTimings();
    coldTotal.push_back(c.total_ms);
    coldG.push_back(c.g_ms);
    coldIterations.push_back(c.g.frame_iterations);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  // The output head alone: the compressed one the model has against a full H x 2#E layer (the
  // paper's), both float32 matrix-vector products of the built-in sizes on random values.
  const int H = model.mlp.numHidden(), P = model.mlp.numCoefficients();
  const int outputs = 2 * model.numEdges();
  double fullMs = 0, compressedMs = 0;
  if (H > 0) {
    const Eigen::MatrixXf full = Eigen::MatrixXf::Random(outputs, H);
    const Eigen::MatrixXf head = Eigen::MatrixXf::Random(P, outputs);
    const Eigen::VectorXf h = Eigen::VectorXf::Random(H), c = Eigen::VectorXf::Random(P);
    Eigen::VectorXf out(outputs);
    std::vector<double> tf, tc;
    for (int i = 0; i < std::max(3, std::min(runs, 15)); ++i) {
      auto t0 = std::chrono::steady_clock::now();
      out.noalias() = full * h;
      auto t1 = std::chrono::steady_clock::now();
      out.noalias() = head.transpose() * c;
      auto t2 = std::chrono::steady_clock::now();
      tf.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      tc.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    }
    fullMs = median(tf);
    compressedMs = median(tc);
  }
  return {{"eval_ms", median(total)},
          {"mlp_head_ms", {{"compressed", compressedMs}, {"full", fullMs}}},
          {"eval_parts_ms", {{"blend", median(blend)}, {"mlp", median(mlp)}, {"g", median(g)}}},
          {"eval_g_parts_ms",
           {{"connection", median(gConnection)},
            {"frames", median(gFrames)},
            {"orthonormal", median(gOrthonormal)},
            {"poisson", median(gPoisson)}}},
          {"eval_frame_iterations", median(iterations)},
          {"eval_cold_ms", median(coldTotal)},
          {"eval_draft_ms", median(draftTotal)},
          {"eval_draft_max_mm", 1e3 * draftMaxM},
          {"eval_draft_frame_iterations", kDraftFrameIterations},
          {"eval_cold_parts_ms", {{"g", median(coldG)}}},
          {"eval_cold_frame_iterations", median(coldIterations)},
          {"eval_model", path},
          {"eval_pose",
           "template; sampled body pose, hand gesture and an expression, projected; "
           "beta.body.ra.0 swept like a dragged slider; eval_ms warm-started as in the editor, "
           "eval_cold_ms from scratch every call, eval_draft_ms warm-started with the frame "
           "solve capped (the editor's while a control moves), eval_draft_max_mm its largest "
           "vertex distance from the cold mesh"}};
}

}  // namespace panoman::app

namespace panoman::app {

nlohmann::json benchSploc(const std::string& templatePath) {
  const TriMesh mesh = loadTemplate(templatePath);
  const Topology topo(mesh.F, static_cast<int>(mesh.V.rows()), templatePath);
  constexpr int kFrames = 100;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> bend(0.0, 2.0), twist(-1.5, 1.5);
  Eigen::MatrixXd X(kFrames, topo.numEdges());
  for (int f = 0; f < kFrames; ++f)
    X.row(f) = computeRla(topo, mesh.V, articulateLimb(mesh.V, templateLeftArm(), bend(rng),
                                                       twist(rng)))
                   .ra.transpose();
  const EdgeGeodesicDistance distance(topo, mesh.V);
  nlohmann::json perIteration;
  for (int k : {20, 50}) {
    SplocOptions o;
    o.components = k;
    o.iterations = 5;
    o.threads = 2;
    std::string key = "k";
    key += std::to_string(k);
    perIteration[key] = computeSplocs(X, distance, o).secondsPerIteration;
  }
  return {{"sploc_s_per_iteration", perIteration}, {"sploc_frames", kFrames}};
}

}  // namespace panoman::app
