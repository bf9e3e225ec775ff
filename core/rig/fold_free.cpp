#include "core/rig/fold_free.h"

#include <Eigen/Geometry>
#include <algorithm>

namespace panoman {
namespace {

using RowSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;

Eigen::Vector3d faceNormal(const Points& V, const Triangles& F, int f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a);
}

/// The rotated joints carrying the folds (weight >= 0.1 on a vertex of a folded edge's two
/// triangles), and with `withParents` their parents too. A joint turned by less than half a
/// degree changes nothing.
std::vector<char> foldingJoints(const Topology& topo, const std::vector<int>& folded,
                                const SkinningRig& skin, const SkeletonPose& pose,
                                bool withParents) {
  const int nj = static_cast<int>(skin.joints.names.size());
  std::vector<char> carries(static_cast<std::size_t>(nj), 0), out(static_cast<std::size_t>(nj), 0);
  const Triangles& F = topo.faces();
  for (int e : folded)
    for (int s = 0; s < 2; ++s) {
      const int f = topo.edgeFaces()(e, s);
      for (int k = 0; k < 3; ++k)
        for (RowSparse::InnerIterator it(skin.weights, F(f, k)); it; ++it)
          if (it.value() >= 0.1) carries[static_cast<std::size_t>(it.col())] = 1;
    }
  const double minAngle = 0.5 * 3.14159265358979323846 / 180;
  for (int j = 0; j < nj; ++j) {
    if (!carries[static_cast<std::size_t>(j)]) continue;
    for (int k : {j, withParents ? skin.joints.parents[static_cast<std::size_t>(j)] : -1})
      if (k >= 0 && Eigen::AngleAxisd(pose.local[static_cast<std::size_t>(k)]).angle() > minAngle)
        out[static_cast<std::size_t>(k)] = 1;
  }
  return out;
}

}  // namespace

std::vector<int> foldedEdgeList(const Topology& topo, const Points& rest, const Points& pose,
                                double minRestCos) {
  std::vector<int> out;
  const Triangles& F = topo.faces();
  for (int e = 0; e < topo.numEdges(); ++e) {
    const int f0 = topo.edgeFaces()(e, 0), f1 = topo.edgeFaces()(e, 1);
    if (f0 < 0 || f1 < 0) continue;
    if (faceNormal(pose, F, f0).dot(faceNormal(pose, F, f1)) >= 0) continue;
    const Eigen::Vector3d a = faceNormal(rest, F, f0), b = faceNormal(rest, F, f1);
    const double c = a.dot(b);
    if (c >= 0 && c >= minRestCos * a.norm() * b.norm()) out.push_back(e);
  }
  return out;
}

FoldFreeReport makeFoldFree(std::vector<SkeletonPose>& poses, const Topology& topo,
                            const Points& rest, const SkinningRig& skin, const FoldFreeOptions& o) {
  const int nk = static_cast<int>(poses.size());
  const auto nj = static_cast<Eigen::Index>(skin.joints.names.size());
  FoldFreeReport r;
  r.frames = nk;
  // Per frame, the tone that unfolds it on its own.
  std::vector<JointTone> tones(static_cast<std::size_t>(nk), JointTone(nj));
  for (int k = 0; k < nk; ++k) {
    JointTone& tone = tones[static_cast<std::size_t>(k)];
    for (int attempt = 0; attempt < o.maxAttempts; ++attempt) {
      const SkeletonPose p = attenuatedJoints(poses[static_cast<std::size_t>(k)], tone, skin);
      const std::vector<int> folded =
          foldedEdgeList(topo, rest, skinMesh(skin, rest, p), o.minRestCos);
      if (folded.empty()) break;
      // The carriers alone first (the least change to the clip); their parents too when that
      // has not unfolded the frame in half the attempts.
      const std::vector<char> joints =
          foldingJoints(topo, folded, skin, p, 2 * attempt >= o.maxAttempts);
      bool any = false;
      for (Eigen::Index j = 0; j < nj; ++j) {
        if (!joints[static_cast<std::size_t>(j)]) continue;
        any = true;
        // Swing first: bending is what creases a joint's skin; the twist only once the swing is
        // mostly gone (a twisted forearm that keeps its cross-section is the point of the model).
        if (tone.swing[j] > 0.3)
          tone.swing[j] *= 1 - o.step;
        else
          tone.twist[j] *= 1 - o.step;
      }
      if (!any) break;
    }
  }
  // The smallest tone over the window, per joint.
  std::vector<JointTone> smooth = tones;
  for (int k = 0; k < nk; ++k)
    for (int d = -o.window; d <= o.window; ++d) {
      const int q = std::clamp(k + d, 0, nk - 1);
      smooth[static_cast<std::size_t>(k)].swing =
          smooth[static_cast<std::size_t>(k)].swing.cwiseMin(
              tones[static_cast<std::size_t>(q)].swing);
      smooth[static_cast<std::size_t>(k)].twist =
          smooth[static_cast<std::size_t>(k)].twist.cwiseMin(
              tones[static_cast<std::size_t>(q)].twist);
    }
  double kept = 0, shift = 0;
  int keptCount = 0;
  for (int k = 0; k < nk; ++k) {
    const JointTone& t = smooth[static_cast<std::size_t>(k)];
    SkeletonPose& pose = poses[static_cast<std::size_t>(k)];
    const bool toned = (t.swing.array() < 1).any() || (t.twist.array() < 1).any();
    if (!toned) {
      if (!foldedEdgeList(topo, rest, skinMesh(skin, rest, pose), o.minRestCos).empty())
        ++r.stillFolded;
      continue;
    }
    ++r.toned;
    const SkeletonPose p = attenuatedJoints(pose, t, skin);
    shift += (posedJoints(skin.joints, p) - posedJoints(skin.joints, pose)).rowwise().norm().mean();
    for (Eigen::Index j = 0; j < nj; ++j)
      if (t.swing[j] < 1) {
        kept += t.swing[j];
        ++keptCount;
        r.minSwingKept = std::min(r.minSwingKept, t.swing[j]);
      }
    pose = p;
    if (!foldedEdgeList(topo, rest, skinMesh(skin, rest, pose), o.minRestCos).empty())
      ++r.stillFolded;
  }
  if (keptCount > 0) r.meanSwingKept = kept / keptCount;
  if (nk > 0) r.jointShiftMeanMm = 1000 * shift / nk;
  return r;
}

}  // namespace panoman
