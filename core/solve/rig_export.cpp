#include "core/solve/rig_export.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "core/base/error.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/skeleton.h"

namespace panoman {
namespace {

using RowSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// "GROUP.KIND.INDEX" -> (kind, group, index), checked against the model.
std::array<int, 3> parseComponent(const PanoManModel& model, const std::string& name) {
  const auto d1 = name.find('.');
  const auto d2 = d1 == std::string::npos ? d1 : name.find('.', d1 + 1);
  if (d1 == std::string::npos || d2 == std::string::npos)
    throw Error("--components '" + name + "': expected GROUP.KIND.INDEX, e.g. body.ra.3, or all");
  const std::string group = name.substr(0, d1), kind = name.substr(d1 + 1, d2 - d1 - 1),
                    index = name.substr(d2 + 1);
  int g = -1, k = -1;
  for (int i = 0; i < kModelGroups; ++i)
    if (group == kModelGroupNames[i]) g = i;
  for (int i = 0; i < kModelKinds; ++i)
    if (kind == kModelKindNames[i]) k = i;
  if (g < 0)
    throw Error("--components '" + name + "': unknown group '" + group + "' (body, face, hand)");
  if (k < 0) throw Error("--components '" + name + "': unknown kind '" + kind + "' (rl, ra)");
  const bool digits =
      !index.empty() && index.size() < 7 &&
      std::all_of(index.begin(), index.end(), [](char c) { return c >= '0' && c <= '9'; });
  const int count = model.numComponents(k, g);
  const int i = digits ? std::stoi(index) : -1;
  if (i < 0 || i >= count)
    throw Error("--components '" + name + "': index out of range, " + group + "." + kind + " has " +
                std::to_string(count) + " components (0.." + std::to_string(count - 1) + ")");
  return {k, g, i};
}

/// The rotation and translation that best map P onto Q (least squares, Kabsch): Q ~ R P + t.
std::pair<Eigen::Matrix3d, Eigen::Vector3d> rigidFit(const Points& P, const Points& Q) {
  const Eigen::RowVector3d cp = P.colwise().mean(), cq = Q.colwise().mean();
  const Eigen::Matrix3d H = (P.rowwise() - cp).transpose() * (Q.rowwise() - cq);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  return {R, cq.transpose() - R * cp.transpose()};
}

}  // namespace

RowSparse limitInfluences(const RowSparse& weights, int most) {
  std::vector<Eigen::Triplet<double>> kept;
  std::vector<std::pair<int, double>> row;
  for (Eigen::Index v = 0; v < weights.rows(); ++v) {
    row.clear();
    for (RowSparse::InnerIterator it(weights, v); it; ++it)
      if (it.value() > 0) row.emplace_back(static_cast<int>(it.col()), it.value());
    if (row.empty()) throw Error("skin weights: vertex " + std::to_string(v) + " has no weight");
    std::stable_sort(row.begin(), row.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    if (row.size() > static_cast<std::size_t>(most)) row.resize(static_cast<std::size_t>(most));
    double sum = 0;
    for (const auto& [j, w] : row) sum += w;
    for (const auto& [j, w] : row) kept.emplace_back(static_cast<int>(v), j, w / sum);
  }
  RowSparse out(weights.rows(), weights.cols());
  out.setFromTriplets(kept.begin(), kept.end());
  return out;
}

Points gltfSkin(const Joints& joints, const RowSparse& weights, const Points& restV,
                const SkeletonPose& pose) {
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> t;
  skeletonTransforms(joints, pose, R, t);
  Points out = Points::Zero(restV.rows(), 3);
  for (Eigen::Index v = 0; v < restV.rows(); ++v) {
    const Eigen::Vector3d x = restV.row(v).transpose();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (RowSparse::InnerIterator it(weights, v); it; ++it)
      y += it.value() *
           (R[static_cast<std::size_t>(it.col())] * x + t[static_cast<std::size_t>(it.col())]);
    out.row(v) = y.transpose();
  }
  return out;
}

RiggedAvatar makeRiggedAvatar(const PanoManModel& model, const Eigen::VectorXd& alpha,
                              const RowSparse& weights, const RigExportOptions& options,
                              const PoseMesher& mesher) {
  const int nv = model.numVertices(), nj = model.numJoints();
  if (weights.rows() != nv || weights.cols() != nj)
    throw Error("export-rig: the skin weights are " + std::to_string(weights.rows()) + " by " +
                std::to_string(weights.cols()) + ", the model has " + std::to_string(nv) +
                " vertices and " + std::to_string(nj) + " joints");
  if (options.correctives < 0) throw Error("--correctives: must be 0 or more");
  if (options.correctives > 0 && !mesher)
    throw Error("--correctives: this build has no joint posing to make them from");

  // Components first, so a bad name fails before any work.
  std::vector<std::array<int, 3>> chosen;
  for (const std::string& name : options.components) {
    if (name == "all") {
      for (int k = 0; k < kModelKinds; ++k)
        for (int g = 0; g < kModelGroups; ++g)
          for (int i = 0; i < model.numComponents(k, g); ++i) chosen.push_back({k, g, i});
    } else {
      chosen.push_back(parseComponent(model, name));
    }
  }

  RiggedAvatar a;
  a.F = model.faces;
  ModelEvaluator evaluator(model);
  ModelParams p = neutralParams(model);
  p.alpha = alpha;
  a.rest = modelRestShape(model, alpha);
  // The neutral evaluation, not the rest shape itself: g places its output at face 0 and
  // reproduces the rest shape only up to the model's own error, so each component's target is
  // the rest shape plus that component's change alone (Eq. 3-5 at beta_neutral + e_i).
  const Points neutral = evaluator.evaluate(p);
  for (const auto& [k, g, i] : chosen) {
    ModelParams q = p;
    q.beta[k][g][i] += 1.0;
    const Points posed = evaluator.evaluate(q);
    a.morphTargets.emplace_back(
        std::string(kModelGroupNames[g]) + "." + kModelKindNames[k] + "." + std::to_string(i),
        a.rest + (posed - neutral));
  }

  a.skin.jointNames = model.jointNames;
  a.skin.parents = model.jointParents;
  a.skin.restJoints = model.jointRegressor * a.rest;
  a.skin.weights = limitInfluences(weights, GlbSkin::kMaxInfluences);

  if (options.correctives > 0) {
    Joints joints{model.jointNames, model.jointParents, a.skin.restJoints};
    const std::vector<JointFrame> frames = anatomicalFrames(joints);
    std::mt19937_64 rng(options.seed);
    nlohmann::json drivers = nlohmann::json::array();
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> t;
    for (int c = 0; c < options.correctives; ++c) {
      const SkeletonPose pose = sampleBodyPose(joints, frames, rng, options.poseAmount);
      const Points skinned = gltfSkin(joints, a.skin.weights, a.rest, pose);
      Points target = mesher(pose);
      if (target.rows() != nv)
        throw Error("export-rig: the joint posing gave another vertex count");
      const auto [Rf, tf] = rigidFit(target, skinned);  // wherever the mesher places its mesh
      target = ((target * Rf.transpose()).rowwise() + tf.transpose()).eval();
      // glTF adds a morph target before skinning: v' = sum_j w_j (R_j (v + d) + t_j), so the
      // offset d = M_v^-1 (target - skinned), M_v = sum_j w_j R_j (a rotation blend; lightly
      // regularised where opposite rotations make it nearly singular).
      skeletonTransforms(joints, pose, R, t);
      Points d(nv, 3);
      for (Eigen::Index v = 0; v < nv; ++v) {
        Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
        for (RowSparse::InnerIterator it(a.skin.weights, v); it; ++it)
          M += it.value() * R[static_cast<std::size_t>(it.col())];
        const Eigen::Vector3d r = (target.row(v) - skinned.row(v)).transpose();
        const Eigen::Matrix3d MtM = M.transpose() * M + 1e-4 * Eigen::Matrix3d::Identity();
        d.row(v) = MtM.ldlt().solve(M.transpose() * r).transpose();
      }
      const std::string name = "corrective." + std::to_string(c);
      nlohmann::json angles = nlohmann::json::object();
      for (int j = 0; j < nj; ++j) {
        const Eigen::AngleAxisd aa(pose.local[static_cast<std::size_t>(j)]);
        if (std::abs(aa.angle()) < 1e-6) continue;
        const Eigen::Vector3d w = aa.angle() * aa.axis();
        angles[model.jointNames[static_cast<std::size_t>(j)]] = {w.x(), w.y(), w.z()};
      }
      drivers.push_back({{"name", name},
                         {"target", static_cast<int>(a.morphTargets.size())},
                         {"joints", angles}});
      a.morphTargets.emplace_back(name, a.rest + d);
    }
    a.extrasJson =
        nlohmann::json{{"correctives", drivers},
                       {"correctiveAngles", "axis-angle (rad), rest-world axes, per joint node"}}
            .dump();
  }
  return a;
}

}  // namespace panoman
