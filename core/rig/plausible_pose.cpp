#include "core/rig/plausible_pose.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"

namespace panoman {

namespace {

Eigen::Matrix3d scaledRotation(const Eigen::Matrix3d& R, double s) {
  const Eigen::AngleAxisd a(R);
  return Eigen::AngleAxisd(s * a.angle(), a.axis()).toRotationMatrix();
}

/// One failed check's toning of joint j: 0.85 of its swing; its twist only once the swing is
/// down to 0.3 and the skin still fails, because bending is what creases a joint's skin and a
/// twisted forearm that keeps its cross-section is what the model must learn.
void toneDown(JointTone& tone, Eigen::Index j) {
  tone.swing[j] *= 0.85;
  if (tone.swing[j] < 0.3) tone.twist[j] *= 0.85;
}

}  // namespace

bool skinCanTake(const Topology& topo, const Points& rest, const Points& V) {
  if (!V.allFinite()) return false;
  const auto [lo, hi] = edgeLengthRatioRange(topo, rest, V);
  return invertedTriangleFraction(topo, rest, V) <= 1e-3 && lo >= 0.5 && hi <= 2.0;
}

SkeletonPose attenuatedJoints(const SkeletonPose& pose, const JointTone& tone,
                              const SkinningRig& skin) {
  SkeletonPose out = pose;
  for (std::size_t j = 0; j < pose.local.size(); ++j) {
    const Eigen::Index k = static_cast<Eigen::Index>(j);
    const int c = j < skin.twistChild.size() ? skin.twistChild[j] : -1;
    if (c < 0) {
      out.local[j] = scaledRotation(pose.local[j], tone.swing[k]);
      continue;
    }
    const Eigen::Vector3d axis =
        (skin.joints.rest.row(c) - skin.joints.rest.row(k)).normalized().transpose();
    const Eigen::Quaterniond q(pose.local[j]);
    const double angle = 2.0 * std::atan2(q.vec().dot(axis), q.w());
    const Eigen::Matrix3d twist = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const Eigen::Matrix3d swing = pose.local[j] * twist.transpose();
    out.local[j] = scaledRotation(swing, tone.swing[k]) *
                   Eigen::AngleAxisd(tone.twist[k] * angle, axis).toRotationMatrix();
  }
  return out;
}

std::vector<char> failingJoints(const Topology& topo, const Points& rest, const Points& V,
                                const SkinningRig& skin, const SkeletonPose& pose) {
  const Eigen::VectorXd r =
      computeEdgeLengths(topo, V).cwiseQuotient(computeEdgeLengths(topo, rest));
  std::vector<char> bad(static_cast<std::size_t>(V.rows()), 0);
  for (Eigen::Index e = 0; e < r.size(); ++e)
    if (!(r[e] >= 0.5 && r[e] <= 2.0)) bad[topo.edges()(e, 0)] = bad[topo.edges()(e, 1)] = 1;
  for (int f : flippedTriangles(topo, rest, V))
    for (int k = 0; k < 3; ++k) bad[topo.faces()(f, k)] = 1;
  const Eigen::Index nj = skin.weights.cols();
  std::vector<char> joints(static_cast<std::size_t>(nj), 0);
  auto rotated = [&](Eigen::Index j) {
    return Eigen::AngleAxisd(pose.local[static_cast<std::size_t>(j)]).angle() >
           0.5 * std::numbers::pi / 180;
  };
  bool any = false;
  for (int v = 0; v < skin.weights.outerSize(); ++v) {
    if (!bad[v]) continue;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skin.weights, v); it; ++it)
      if (it.value() >= 0.1)
        for (Eigen::Index j = it.col(), up = 0; j >= 0 && up < 2; j = skin.joints.parents[j], ++up)
          if (rotated(j)) joints[j] = any = true;
  }
  if (!any) std::fill(joints.begin(), joints.end(), 1);
  return joints;
}

PlausiblePose makePlausible(const Topology& topo, const Points& rest, const Points& posedRest,
                            const SkinningRig& skin, const SkeletonPose& drawn) {
  const Eigen::Index nj = static_cast<Eigen::Index>(drawn.local.size());
  JointTone tone(nj);
  PlausiblePose out;
  for (int attempt = 0;; ++attempt) {
    out.pose = attenuatedJoints(drawn, tone, skin);
    out.V = skinMesh(skin, posedRest, out.pose);
    out.attempts = attempt;
    out.ok = skinCanTake(topo, rest, out.V);
    if (out.ok || attempt >= kPlausibleMaxAttempts) return out;
    const std::vector<char> failing = failingJoints(topo, rest, out.V, skin, out.pose);
    for (Eigen::Index j = 0; j < nj; ++j)
      if (failing[static_cast<std::size_t>(j)] || 2 * attempt >= kPlausibleMaxAttempts)
        toneDown(tone, j);
  }
}

}  // namespace panoman
