#include "core/solve/joint_pose_eval.h"

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <random>

#include "core/model/model_eval.h"
#include "core/model/theta_mlp.h"
#include "core/rig/plausible_pose.h"
#include "core/rig/pose_sampler.h"
#include "core/solve/joint_pose.h"
#include "core/solve/pose_mirror.h"

namespace panoman {
namespace {

// Streams of their own (the held-out evaluation uses 101-106 and 301 with the same seed).
constexpr std::uint64_t kIdentityStream = 401, kPoseStream = 402;

std::mt19937_64 rngFor(std::uint64_t seed, std::uint64_t purpose, std::uint64_t index) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(purpose), static_cast<std::uint32_t>(index)};
  return std::mt19937_64(seq);
}

void add(JointPosingErrors& e, const JointPoseResult& r, const PanoManModel& model,
         const Points& rigV) {
  const Eigen::VectorXd dj = (model.jointRegressor * r.V - r.joints).rowwise().norm();
  e.jointMeanMm += 1e3 * dj.mean();
  Eigen::Index worst = 0;
  if (1e3 * dj.maxCoeff(&worst) > e.jointMaxMm) {
    e.jointMaxMm = 1e3 * dj[worst];
    e.jointMaxName = model.jointNames[static_cast<std::size_t>(worst)];
  }
  const AlignedError a = rigidAlignedError(r.V, rigV);
  e.vertexMeanMm += 1e3 * a.mean;
  e.vertexMaxMm = std::max(e.vertexMaxMm, 1e3 * a.max);
  e.secondsPerPose += r.seconds;
}

void average(JointPosingErrors& e, int n) {
  e.jointMeanMm /= n;
  e.vertexMeanMm /= n;
  e.secondsPerPose /= n;
}

}  // namespace

JointPosingReport evaluateJointPosing(const PanoManModel& model, const TemplateRig& rig,
                                      const JointPosingOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  JointPosingReport rep;
  rep.identities = o.quick ? 2 : 8;
  rep.poses = o.quick ? 3 : 40;
  rep.hasDraft = hasThetaMlp(model);
  JointPoser poser(model, rig);
  const std::vector<int> vertexMirror = mirrorMap(rig.mesh.V);
  const BetaMirror betaMirror(model, vertexMirror);
  ModelEvaluator evaluator(model);
  for (int i = 0; i < rep.poses; ++i) {
    // Poses cycle through the identities; each identity's alpha from its own stream.
    auto idRng = rngFor(o.seed, kIdentityStream, static_cast<std::uint64_t>(i % rep.identities));
    std::normal_distribution<double> normal(0.0, 1.0);
    Eigen::VectorXd alpha(kModelShapeComponents);
    for (Eigen::Index k = 0; k < alpha.size(); ++k) alpha[k] = std::clamp(normal(idRng), -2.5, 2.5);
    poser.setAlpha(alpha);
    auto rng = rngFor(o.seed, kPoseStream, static_cast<std::uint64_t>(i));
    const SkeletonPose drawn =
        sampleBodyPose(poser.joints(), anatomicalFrames(poser.joints()), rng);
    const PlausiblePose p =
        makePlausible(rig.topo, poser.rest(), poser.rest(), poser.skin(), drawn);

    JointPoseOptions refine = o.refine;
    refine.refine = true;
    const JointPoseResult r = poser.pose(p.pose, refine);
    add(rep.refined, r, model, p.V);
    const Eigen::VectorXd d0 =
        (model.jointRegressor * placeOnJoints(model, poser.rest(), r.joints) - r.joints)
            .rowwise()
            .norm();
    rep.restJointMeanMm += 1e3 * d0.mean();
    const Eigen::VectorXd dr = (model.jointRegressor * p.V - r.joints).rowwise().norm();
    rep.rigJointMeanMm += 1e3 * dr.mean();
    Eigen::Index rigWorst = 0;
    if (1e3 * dr.maxCoeff(&rigWorst) > rep.rigJointMaxMm) {
      rep.rigJointMaxMm = 1e3 * dr[rigWorst];
      rep.rigJointMaxName = model.jointNames[static_cast<std::size_t>(rigWorst)];
    }
    // Mirroring, both routes, against the refined mesh reflected.
    const Points reflected = mirrorMesh(r.V, vertexMirror);
    JointPoseOptions mirrorRefine = refine;
    const JointPoseResult m =
        poser.pose(mirrorSkeletonPose(p.pose, poser.joints().names), mirrorRefine);
    rep.mirrorThetaMeanMm += 1e3 * rigidAlignedError(m.V, reflected).mean;
    const ModelParams once = betaMirror.mirror(r.params);
    rep.mirrorBetaMeanMm += 1e3 * rigidAlignedError(evaluator.evaluate(once), reflected).mean;
    const Points back = evaluator.evaluate(betaMirror.mirror(once));
    const Points& original = evaluator.evaluate(r.params);
    rep.mirrorTwiceMaxMm =
        std::max(rep.mirrorTwiceMaxMm, 1e3 * (back - original).rowwise().norm().maxCoeff());
    if (rep.hasDraft) {
      JointPoseOptions draft;
      draft.refine = false;
      add(rep.draft, poser.pose(p.pose, draft), model, p.V);
    }
    if (o.progress) o.progress("joint posing", i + 1, rep.poses);
  }
  average(rep.refined, rep.poses);
  average(rep.draft, rep.poses);
  rep.restJointMeanMm /= rep.poses;
  rep.rigJointMeanMm /= rep.poses;
  rep.mirrorThetaMeanMm /= rep.poses;
  rep.mirrorBetaMeanMm /= rep.poses;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

nlohmann::json toJson(const JointPosingReport& r) {
  nlohmann::json j = {{"joint_pose_joint_mm", r.refined.jointMeanMm},
                      {"joint_pose_joint_max_mm", r.refined.jointMaxMm},
                      {"joint_pose_joint_max_name", r.refined.jointMaxName},
                      {"joint_pose_vertex_mm", r.refined.vertexMeanMm},
                      {"joint_pose_vertex_max_mm", r.refined.vertexMaxMm},
                      {"joint_pose_s", r.refined.secondsPerPose},
                      {"joint_pose_rest_joint_mm", r.restJointMeanMm},
                      {"joint_pose_rig_joint_mm", r.rigJointMeanMm},
                      {"joint_pose_rig_joint_max_mm", r.rigJointMaxMm},
                      {"joint_pose_rig_joint_max_name", r.rigJointMaxName},
                      {"joint_pose_poses", r.poses},
                      {"mirror_theta_mm", r.mirrorThetaMeanMm},
                      {"mirror_beta_mm", r.mirrorBetaMeanMm},
                      {"mirror_twice_max_mm", r.mirrorTwiceMaxMm}};
  const auto draftValue = [&](double v) { return r.hasDraft ? nlohmann::json(v) : nullptr; };
  j["joint_pose_draft_joint_mm"] = draftValue(r.draft.jointMeanMm);
  j["joint_pose_draft_joint_max_mm"] = draftValue(r.draft.jointMaxMm);
  j["joint_pose_draft_vertex_mm"] = draftValue(r.draft.vertexMeanMm);
  j["joint_pose_draft_s"] = draftValue(r.draft.secondsPerPose);
  return j;
}

}  // namespace panoman
