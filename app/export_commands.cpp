#include "app/export_commands.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include "app/body_export.h"
#include "app/model_commands.h"
#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/io/atomic_file.h"
#include "core/io/bvh.h"
#include "core/io/gltf_io.h"
#include "core/io/template_mesh.h"
#include "core/model/component_names.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/model/shape_semantic.h"
#include "core/rig/eyes.h"
#include "core/rig/fold_free.h"
#include "core/rig/joint_angles.h"
#include "core/rig/skeleton.h"
#include "core/rig/template_rig.h"
#include "core/solve/animation.h"
#include "core/solve/frame_poser.h"
#include "core/solve/rig_export.h"

namespace panoman::app {
namespace {

/// The shape of --shape or --alpha (at most one of them), 10 entries.
Eigen::VectorXd shapeAlpha(const PanoManModel& model, const std::string& shape,
                           const std::string& alpha) {
  if (!shape.empty() && !alpha.empty())
    throw Error("--shape and --alpha both set the shape: give one of them");
  Eigen::VectorXd a = Eigen::VectorXd::Zero(kModelShapeComponents);
  if (!shape.empty()) return alphaFromSemantic(model, parseSemanticShape(shape, "--shape")).alpha;
  std::stringstream ss(alpha);
  int i = 0;
  for (std::string item; std::getline(ss, item, ',');) {
    if (i >= kModelShapeComponents)
      throw Error("--alpha: more than the model's " + std::to_string(kModelShapeComponents) +
                  " shape components");
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || !std::isfinite(value))
      throw Error("--alpha: '" + item + "' is not a number");
    a[i++] = value;
  }
  return a;
}

/// Throws unless the folder `path` would be written in exists (before any work is done).
void checkWritablePath(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw Error(path + ": cannot be written, folder " + dir.string() + " does not exist");
}

}  // namespace

CLI::App* addExportRigCommand(CLI::App& app, ExportRigArgs& args) {
  auto* cmd = app.add_subcommand(
      "export-rig",
      "A skinned avatar (.glb): skeleton, artist skin weights, UVs, eyes, components "
      "and pose correctives as morph targets");
  cmd->add_option("MODEL", args.model, "Model file (.npz); default the built-in model");
  cmd->add_option("--out", args.out, "Output avatar (.glb)")->required();
  cmd->add_option("--shape", args.shape,
                  "Shape by gender=0..1,age=YEARS,muscle=0..1,weight=0..1,height=CM");
  cmd->add_option("--alpha", args.alpha, "Shape coefficients a0,a1,... in place of --shape");
  cmd->add_option("--components", args.components,
                  "Components as morph targets: GROUP.KIND.INDEX,... (body.ra.3) or all")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--correctives", args.correctives,
                  "Pose correctives at this many sampled poses (morph targets)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--seed", args.seed, "Seed of the correctives' poses (1)");
  cmd->add_option("--pose", args.pose,
                  "NAME=x,y,z: a joint's angles (degrees, its own frame, as pose --joint, not "
                  "limited), kept in the file as a one-key animation; repeat for more joints");
  cmd->add_option("--posed-mesh", args.posedMesh,
                  "With --pose: also write PanoMan's own mesh at that pose (.glb, .obj, .ply)");
  return cmd;
}

void runExportRig(const ExportRigArgs& args) {
  const std::string path = modelPathOrBuiltin(args.model);
  const PanoManModel model = loadModel(path);
  const Eigen::VectorXd alpha = shapeAlpha(model, args.shape, args.alpha);
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  if (rig.mesh.V.rows() != model.numVertices() || rig.skeleton.names != model.jointNames)
    throw Error(path +
                ": the model is not on the template's mesh and skeleton, which the artist "
                "skin weights belong to");
  RigExportOptions o;
  o.components = args.components;
  o.correctives = args.correctives;
  o.seed = args.seed;
  // The pose of --pose: each joint's rotation from its angles in its own frame
  // (rotationFromAngles, core/rig/joint_angles.h), not limited, so a forearm can be twisted past
  // what the limits allow to show what skinning does to it.
  const Points rest = modelRestShape(model, alpha);
  const Joints joints{model.jointNames, model.jointParents, model.jointRegressor * rest};
  SkeletonPose pose;
  pose.local.assign(joints.names.size(), Eigen::Matrix3d::Identity());
  std::vector<int> posed;
  if (!args.pose.empty()) {
    const std::vector<JointAxes> axes = jointAxes(joints);
    for (const std::string& item : args.pose) {
      const auto [name, degrees] = parseJointAngles(item, "--pose");
      const auto it = std::find(joints.names.begin(), joints.names.end(), name);
      if (it == joints.names.end()) throw Error("--pose '" + item + "': no joint '" + name + "'");
      const auto j = static_cast<std::size_t>(it - joints.names.begin());
      pose.local[j] = rotationFromAngles(axes[j], degrees);
      posed.push_back(static_cast<int>(j));
    }
  } else if (!args.posedMesh.empty()) {
    throw Error("--posed-mesh: give the pose with --pose NAME=x,y,z");
  }
  if (!args.posedMesh.empty()) checkWritablePath(args.posedMesh);
  std::optional<FramePoser> poser;
  if (args.correctives > 0 || !args.posedMesh.empty()) poser = makeFramePoser(model, alpha, rig);
  const RiggedAvatar avatar =
      makeRiggedAvatar(model, alpha, rig.skin.weights, o, poser ? poser->mesh : PoseMesher{});

  GlbOptions glb;
  glb.morphTargets = avatar.morphTargets;
  glb.skin = avatar.skin;
  glb.bodyExtrasJson = avatar.extrasJson;
  const std::optional<BodyDressing> d = loadBodyDressing(
      defaultAssetsDir(), model.faces, model.shapeMean, model.jointRegressor, model.jointNames);
  if (d) {
    glb.uv = d->uv;
    GlbPart eyes = eyePart(*d, avatar.rest);
    const int eyeL = rig.skeleton.index("eye_l"), eyeR = rig.skeleton.index("eye_r");
    for (int side : d->eyes.side) eyes.skinJoint.push_back(side == 0 ? eyeL : eyeR);
    glb.parts.push_back(std::move(eyes));
  }
  if (!posed.empty()) {
    // One key holding the pose, so a client shows the rig posed as it imports it.
    GlbAnimation a;
    a.name = "pose";
    a.times_s = {0};
    a.jointRotations.resize(joints.names.size());
    for (int j : posed)
      a.jointRotations[static_cast<std::size_t>(j)] = {
          Eigen::Quaterniond(pose.local[static_cast<std::size_t>(j)])};
    glb.animation = a;
  }
  writeGlb(args.out, avatar.rest, avatar.F, glb);
  std::printf("%s: %d vertices, %d joints, %zu morph targets\n", args.out.c_str(),
              model.numVertices(), model.numJoints(), avatar.morphTargets.size());
  if (!args.posedMesh.empty()) {
    // PanoMan's own mesh at the pose, with the root joint where the rig's is (both at rest).
    Points V = (*poser)(pose);
    const Points J = model.jointRegressor * V;
    V.rowwise() += joints.rest.row(0) - J.row(0);
    writeModelBody(args.posedMesh, V, model);
    const Points skinned = gltfSkin(joints, avatar.skin.weights, avatar.rest, pose);
    const Points asked = posedJoints(joints, pose);
    const Points got = model.jointRegressor * V;
    std::printf(
        "%s: PanoMan's mesh at the pose; its joints %.2f mm mean from the posed "
        "skeleton\n",
        args.posedMesh.c_str(), 1000 * (got - asked).rowwise().norm().mean());
    for (const char* side : {"_l", "_r"}) {
      const auto find = [&](const std::string& name) {
        return static_cast<int>(std::find(joints.names.begin(), joints.names.end(), name + side) -
                                joints.names.begin());
      };
      const int elbow = find("elbow"), wrist = find("wrist");
      if (std::find(posed.begin(), posed.end(), elbow) == posed.end()) continue;
      const auto ratio = [&](const Points& P, const Points& at) {
        return forearmAreaRatio(avatar.rest, P, model.faces, joints.rest.row(elbow).transpose(),
                                joints.rest.row(wrist).transpose(), at.row(elbow).transpose(),
                                at.row(wrist).transpose());
      };
      std::printf("forearm%s cross-section kept: %.3f by the glTF skinning, %.3f by PanoMan\n",
                  side, ratio(skinned, asked), ratio(V, asked));
    }
  }
}

}  // namespace panoman::app

namespace panoman::app {
namespace {

/// The elbow's twist (degrees) in a local rotation: the angle about the forearm of its
/// swing-twist split (twist about `axis`, the rest forearm direction).
double twistDegrees(const Eigen::Matrix3d& local, const Eigen::Vector3d& axis) {
  const Eigen::Quaterniond q(local);
  const Eigen::Vector3d v(q.x(), q.y(), q.z());
  const Eigen::Vector3d p = v.dot(axis) * axis;
  Eigen::Quaterniond twist(q.w(), p.x(), p.y(), p.z());
  if (twist.norm() < 1e-12) return 180;
  twist.normalize();
  return std::abs(2 *
                  std::atan2(Eigen::Vector3d(twist.x(), twist.y(), twist.z()).norm(), twist.w())) *
         180 / std::numbers::pi;
}

}  // namespace

CLI::App* addAnimateCommand(CLI::App& app, AnimateArgs& args) {
  auto* cmd = app.add_subcommand(
      "animate", "A BVH clip as a glTF animation of PanoMan's meshes (morph targets, .glb)");
  cmd->add_option("MODEL", args.model, "Model file (.npz); default the built-in model");
  cmd->add_option("--clip", args.clip, "Motion clip (.bvh): CMU or MakeHuman joint names")
      ->required();
  cmd->add_option("--out", args.out, "Output animation (.glb)")->required();
  cmd->add_option("--shape", args.shape,
                  "Shape by gender=0..1,age=YEARS,muscle=0..1,weight=0..1,height=CM");
  cmd->add_option("--alpha", args.alpha, "Shape coefficients a0,a1,... in place of --shape");
  cmd->add_option("--frames", args.frames, "Clip frames A:B (B excluded); default all");
  cmd->add_option("--fps", args.fps, "Frames per second of the output; default the clip's")
      ->check(CLI::Range(0.001, 1000.0));
  cmd->add_option("--tolerance-mm", args.toleranceMm,
                  "Leave out of a frame what moves less than this (mm); 0 keeps everything")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_flag("--no-root-motion", args.noRootMotion,
                "Keep the root in place (drop the clip's root rotation and travel)");
  cmd->add_option("--threads", args.threads, "Frames posed at once (2)")->check(CLI::Range(1, 64));
  cmd->add_flag("--no-fold-relax", args.noFoldRelax,
                "Keep PanoMan's mesh where it folds (no smoothing of folded skin)");
  cmd->add_flag("--tone-relaxed", args.toneRelaxed,
                "Tone the clip only where the fold relaxation cannot open the folds (closer to "
                "the clip; more skin relaxed)");
  cmd->add_flag("--raw-retarget", args.rawRetarget,
                "Keep the clip's poses as retargeted, also where they fold the skin");
  cmd->add_option("--report", args.report,
                  "Also write the figures as JSON: time, bytes, folds, joint error, twist");
  return cmd;
}

void runAnimate(const AnimateArgs& args) {
  const auto start = std::chrono::steady_clock::now();
  if (args.toneRelaxed && (args.noFoldRelax || args.rawRetarget))
    throw Error(std::string("--tone-relaxed: tones the clip where the relaxed skinning folds, so "
                            "it needs the toning and the fold relaxation (not with ") +
                (args.noFoldRelax ? "--no-fold-relax" : "--raw-retarget") + ")");
  const std::string path = modelPathOrBuiltin(args.model);
  const PanoManModel model = loadModel(path);
  const Eigen::VectorXd alpha = shapeAlpha(model, args.shape, args.alpha);
  ClipOptions co;
  if (!args.frames.empty()) parseFrameRange(args.frames, "--frames", co);
  co.fps = args.fps;
  co.rootMotion = !args.noRootMotion;
  BvhReadOptions bo;
  bo.keepRowsBeyondFrameCount = true;
  const BvhMotion motion = readBvh(args.clip, bo);
  checkWritablePath(args.out);
  if (!args.report.empty()) checkWritablePath(args.report);

  const Points rest = modelRestShape(model, alpha);
  const Joints joints{model.jointNames, model.jointParents, model.jointRegressor * rest};
  Clip clip = retargetClip(motion, joints, args.clip, co);
  const int nk = static_cast<int>(clip.poses.size());
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  JointPoseOptions poseOptions;
  poseOptions.relaxFolds = !args.noFoldRelax;
  const FramePoser poser = makeFramePoser(model, alpha, rig, poseOptions);
  std::printf("%s: %d frames at %g fps from %s frames %g..%g\n", args.out.c_str(), nk, clip.fps,
              args.clip.c_str(), clip.sourceFrame.front(), clip.sourceFrame.back());
  std::fflush(stdout);

  const Topology topo(model.faces, model.numVertices(), path);
  const SkinningRig identityRig = rigForIdentity(rig, rest, joints.rest);
  // The clip as recorded folds our skin where its limbs go through our body (core/rig/
  // fold_free.h): toned where the rig's skinning folds, unless asked for as it is.
  const std::vector<SkeletonPose> raw = clip.poses;
  int rigFoldedFrames = 0;  // the retargeted poses under the rig's skinning: what toning fixes
  for (const SkeletonPose& pose : raw)
    rigFoldedFrames += foldedEdges(topo, rest, skinMesh(identityRig, rest, pose)) > 0 ? 1 : 0;
  FoldFreeReport toning;
  if (!args.rawRetarget) {
    FoldFreeOptions toneOptions;
    toneOptions.relaxFirst = args.toneRelaxed;
    toning = makeFoldFree(clip.poses, topo, rest, identityRig, toneOptions);
    std::printf(
        "toned %d of %d frames where the rig's skinning folds (%d fold before, %d after); "
        "joints moved %.1f mm on average\n",
        toning.toned, nk, rigFoldedFrames, toning.stillFolded, toning.jointShiftMeanMm);
    std::fflush(stdout);
  }

  const int pelvis = 0;
  const Skeleton skeleton{model.jointNames, model.jointParents,
                          Eigen::SparseMatrix<double, Eigen::RowMajor>(model.jointRegressor)};
  const int elbowL = skeleton.index("elbow_l"), elbowR = skeleton.index("elbow_r");
  const int wristL = skeleton.index("wrist_l"), wristR = skeleton.index("wrist_r");
  std::vector<Points> frames;
  frames.reserve(static_cast<std::size_t>(nk));
  int folds = 0, foldedFrames = 0, flatFolds = 0, flatFoldedFrames = 0;
  std::map<std::string, int> foldRegions;  // folded edges over all frames, by region
  double jointMean = 0, jointWorstFrame = 0, jointRawMean = 0, twistMax = 0, twistRatio = 1,
         twistRatioAt = 0;
  // The frames, posed on `threads` workers, each with its own poser and a contiguous share of
  // the clip (neighbouring frames are alike, and each worker's evaluator starts from the last).
  std::vector<Points> posedFrames(static_cast<std::size_t>(nk));
  std::vector<FoldRelaxReport> relaxed(static_cast<std::size_t>(nk));  // per frame
  {
    const int threads = std::max(1, std::min(args.threads, nk));
    std::vector<FramePoser> posers;
    posers.push_back(poser);
    for (int t = 1; t < threads; ++t)
      posers.push_back(makeFramePoser(model, alpha, rig, poseOptions));
    std::atomic<int> done{0};
    std::mutex print;
    std::exception_ptr failure;
    auto work = [&](int t) {
      try {
        for (int k = t * nk / threads; k < (t + 1) * nk / threads; ++k) {
          const FramePoser& framePoser = posers[static_cast<std::size_t>(t)];
          posedFrames[static_cast<std::size_t>(k)] =
              framePoser(clip.poses[static_cast<std::size_t>(k)]);
          if (framePoser.lastRelax) relaxed[static_cast<std::size_t>(k)] = *framePoser.lastRelax;
          const int n = ++done;
          if (n % std::max(1, nk / 10) == 0 || n == nk) {
            const std::lock_guard<std::mutex> lock(print);
            std::printf(
                "frame %d/%d  %.1f s\n", n, nk,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
            std::fflush(stdout);
          }
        }
      } catch (...) {
        const std::lock_guard<std::mutex> lock(print);
        failure = std::current_exception();
      }
    };
    std::vector<std::thread> workers;
    for (int t = 1; t < threads; ++t) workers.emplace_back(work, t);
    work(0);
    for (std::thread& w : workers) w.join();
    if (failure) std::rethrow_exception(failure);
  }
  for (int k = 0; k < nk; ++k) {
    const SkeletonPose& pose = clip.poses[static_cast<std::size_t>(k)];
    Points mesh = std::move(posedFrames[static_cast<std::size_t>(k)]);
    // With the root joint where it is at rest: the root's motion is the node's.
    const Points J = regressJoints(skeleton, mesh);
    mesh.rowwise() += joints.rest.row(pelvis) - J.row(pelvis);
    const Points Jm = regressJoints(skeleton, mesh), Jp = posedJoints(joints, pose);
    const double err = (Jm - Jp).rowwise().norm().mean();
    jointMean += err / nk;
    jointWorstFrame = std::max(jointWorstFrame, err);
    jointRawMean +=
        (Jm - posedJoints(joints, raw[static_cast<std::size_t>(k)])).rowwise().norm().mean() / nk;
    const std::vector<int> folded = foldedEdgeList(topo, rest, mesh);
    const int f = static_cast<int>(folded.size());
    folds += f;
    foldedFrames += f > 0 ? 1 : 0;
    // Where they are: each folded edge's region by the skin weights of its two ends.
    for (const int e : folded) {
      Eigen::VectorXd ends = Eigen::VectorXd::Zero(rest.rows());
      ends[topo.edges()(e, 0)] = ends[topo.edges()(e, 1)] = 1;
      ++foldRegions[regionOf(model, identityRig, ends)];
    }
    // Of them, the folds of skin that is flat at rest (not a crease already, fold_free.h).
    const auto flat = foldedEdgeList(topo, rest, mesh, FoldFreeOptions{}.minRestCos).size();
    flatFolds += static_cast<int>(flat);
    flatFoldedFrames += flat > 0 ? 1 : 0;
    for (const auto& [elbow, wrist] : {std::pair{elbowL, wristL}, std::pair{elbowR, wristR}}) {
      const Eigen::Vector3d axis =
          (joints.rest.row(wrist) - joints.rest.row(elbow)).transpose().normalized();
      const double twist = twistDegrees(pose.local[static_cast<std::size_t>(elbow)], axis);
      if (twist > 30) {
        const double ratio =
            forearmAreaRatio(rest, mesh, model.faces, joints.rest.row(elbow).transpose(),
                             joints.rest.row(wrist).transpose(), Jp.row(elbow).transpose(),
                             Jp.row(wrist).transpose());
        if (ratio < twistRatio) {
          twistRatio = ratio;
          twistRatioAt = twist;
        }
      }
      twistMax = std::max(twistMax, twist);
    }
    frames.push_back(std::move(mesh));
  }

  // What the fold relaxation of the frames did (JointPoseOptions::relaxFolds).
  int relaxedFrames = 0, relaxFoldsBefore = 0, relaxStillFolded = 0;
  double relaxMaxMove = 0, relaxMovedVertices = 0;
  for (const FoldRelaxReport& r : relaxed) {
    if (r.before == 0) continue;
    ++relaxedFrames;
    relaxFoldsBefore += r.before;
    relaxStillFolded += r.after > 0 ? 1 : 0;
    relaxMaxMove = std::max(relaxMaxMove, r.maxMove_m);
    relaxMovedVertices += r.moved;
  }
  if (relaxedFrames > 0) relaxMovedVertices /= relaxedFrames;

  AnimationStats stats;
  const std::optional<BodyDressing> d = loadBodyDressing(
      defaultAssetsDir(), model.faces, model.shapeMean, model.jointRegressor, model.jointNames);
  const GlbOptions glb = animationGlb(rest, frames, clip, joints.rest.row(pelvis).transpose(),
                                      args.toleranceMm / 1000, d ? &*d : nullptr, &stats);
  writeGlb(args.out, rest, model.faces, glb);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto bytes = static_cast<double>(std::filesystem::file_size(args.out));
  std::printf(
      "%d frames in %.1f s (%.2f frames/s), %.0f bytes (%.0f per frame, %.0f %% of the "
      "vertices stored per frame, within %.3f mm)\n",
      nk, seconds, nk / seconds, bytes, bytes / nk, 100 * stats.movedFraction,
      1000 * stats.maxError_m);
  std::printf(
      "folds: %d edges in %d of %d frames, %d of them on skin flat at rest (in %d "
      "frames); the rig's skinning of the clip as retargeted folds in %d frames\n",
      folds, foldedFrames, nk, flatFolds, flatFoldedFrames, rigFoldedFrames);
  if (!args.noFoldRelax)
    std::printf(
        "fold relaxation: %d frames folded after g (%d edges), %d still folded after it; it "
        "moved %.0f vertices a frame, at most %.2f mm\n",
        relaxedFrames, relaxFoldsBefore, relaxStillFolded, relaxMovedVertices, 1000 * relaxMaxMove);
  if (!foldRegions.empty()) {
    std::vector<std::pair<int, std::string>> worst;
    for (const auto& [region, n] : foldRegions) worst.emplace_back(n, region);
    std::sort(worst.rbegin(), worst.rend());
    std::printf("folds by region:");
    for (std::size_t i = 0; i < worst.size() && i < 6; ++i)
      std::printf("%s %s %d", i ? "," : "", worst[i].second.c_str(), worst[i].first);
    std::printf("\n");
  }
  std::printf(
      "joints %.2f mm mean from the retargeted skeleton (worst frame %.2f mm; %.2f mm from "
      "the clip before toning); forearm twist up to %.0f deg, cross-section kept %.3f "
      "(at %.0f deg)\n",
      1000 * jointMean, 1000 * jointWorstFrame, 1000 * jointRawMean, twistMax, twistRatio,
      twistRatioAt);
  if (!args.report.empty()) {
    const nlohmann::json j = {{"frames", nk},
                              {"fps", clip.fps},
                              {"seconds", seconds},
                              {"frames_per_second", nk / seconds},
                              {"bytes", bytes},
                              {"bytes_per_frame", bytes / nk},
                              {"stored_vertex_fraction", stats.movedFraction},
                              {"max_stored_error_mm", 1000 * stats.maxError_m},
                              {"folded_edges", folds},
                              {"folded_frames", foldedFrames},
                              {"flat_folded_edges", flatFolds},
                              {"flat_folded_frames", flatFoldedFrames},
                              {"folded_edges_by_region", foldRegions},
                              {"rig_skinning_folded_frames", rigFoldedFrames},
                              {"fold_relax", !args.noFoldRelax},
                              {"fold_relaxed_frames", relaxedFrames},
                              {"folded_edges_before_relax", relaxFoldsBefore},
                              {"fold_relax_still_folded_frames", relaxStillFolded},
                              {"fold_relax_moved_vertices_per_frame", relaxMovedVertices},
                              {"fold_relax_max_move_mm", 1000 * relaxMaxMove},
                              {"toned_frames", toning.toned},
                              {"tone_relaxed", args.toneRelaxed},
                              {"toned_rig_still_folded_frames", toning.stillFolded},
                              {"toning_joint_shift_mean_mm", toning.jointShiftMeanMm},
                              {"toning_min_swing_kept", toning.minSwingKept},
                              {"joint_mean_mm_from_clip_as_recorded", 1000 * jointRawMean},
                              {"joint_mean_mm", 1000 * jointMean},
                              {"joint_worst_frame_mm", 1000 * jointWorstFrame},
                              {"twist_max_deg", twistMax},
                              {"twist_area_ratio", twistRatio},
                              {"twist_area_ratio_at_deg", twistRatioAt},
                              {"poser", poser.name}};
    writeFileAtomically(args.report, j.dump(2) + "\n");
  }
}

}  // namespace panoman::app
