#include "core/rig/fold_free.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "core/base/error.h"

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

namespace {

// Compressed rows: for each of n items, the list of its entries.
struct Rows {
  std::vector<int> start, items;
  int begin(int i) const { return start[static_cast<std::size_t>(i)]; }
  int end(int i) const { return start[static_cast<std::size_t>(i) + 1]; }
  int at(int k) const { return items[static_cast<std::size_t>(k)]; }
};

// From (row, item) pairs.
Rows makeRows(int n, const std::vector<std::pair<int, int>>& pairs) {
  Rows r;
  r.start.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const auto& p : pairs) ++r.start[static_cast<std::size_t>(p.first) + 1];
  for (int i = 0; i < n; ++i)
    r.start[static_cast<std::size_t>(i) + 1] += r.start[static_cast<std::size_t>(i)];
  r.items.resize(pairs.size());
  std::vector<int> fill(r.start.begin(), r.start.end() - 1);
  for (const auto& p : pairs)
    r.items[static_cast<std::size_t>(fill[static_cast<std::size_t>(p.first)]++)] = p.second;
  return r;
}

}  // namespace

FoldRelaxReport relaxFolds(const Topology& topo, const Points& rest, Points& V,
                           const FoldRelaxOptions& o) {
  const int nv = topo.numVertices();
  if (V.rows() != nv || rest.rows() != nv)
    throw Error("fold relaxation: the mesh, its rest and the topology differ in vertex count");
  if (!(o.maxMove_m > 0)) throw Error("fold relaxation: maxMove_m must be positive");
  FoldRelaxReport r;
  const std::vector<int> first = foldedEdgeList(topo, rest, V);
  r.before = r.after = static_cast<int>(first.size());
  if (first.empty()) return r;
  const auto& E = topo.edges();
  const auto& EF = topo.edgeFaces();
  const Triangles& F = topo.faces();
  std::vector<std::pair<int, int>> pairs;
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    pairs.push_back({E(e, 0), E(e, 1)});
    pairs.push_back({E(e, 1), E(e, 0)});
  }
  const Rows nbr = makeRows(nv, pairs);
  pairs.clear();
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) pairs.push_back({F(f, c), static_cast<int>(f)});
  const Rows faces = makeRows(nv, pairs);
  // Which edges can fold at all: those that do not face apart at rest (foldedEdgeList's rule).
  const auto canFold = [&](int e) {
    const int f0 = EF(e, 0), f1 = EF(e, 1);
    return f0 >= 0 && f1 >= 0 && faceNormal(rest, F, f0).dot(faceNormal(rest, F, f1)) >= 0;
  };
  const auto isFolded = [&](int e) {
    return faceNormal(V, F, EF(e, 0)).dot(faceNormal(V, F, EF(e, 1))) < 0;
  };

  const Points original = V;
  std::vector<char> folded(static_cast<std::size_t>(E.rows()), 0), seen(folded.size(), 0);
  for (int e : first) folded[static_cast<std::size_t>(e)] = 1;
  std::vector<int> foldedList = first;
  std::vector<char> inRegion(static_cast<std::size_t>(nv), 0),
      ever(static_cast<std::size_t>(nv), 0);
  std::vector<int> region, touched;
  for (r.rounds = 0; r.rounds < o.maxRounds && !foldedList.empty(); ++r.rounds) {
    // The folded edges' triangles, and rings of neighbours around them.
    for (int v : region) inRegion[static_cast<std::size_t>(v)] = 0;
    region.clear();
    const auto add = [&](int v) {
      if (!inRegion[static_cast<std::size_t>(v)]) {
        inRegion[static_cast<std::size_t>(v)] = 1;
        region.push_back(v);
      }
    };
    for (int e : foldedList)
      for (int side = 0; side < 2; ++side)
        for (int c = 0; c < 3; ++c) add(F(EF(e, side), c));
    const int rings = o.rings + r.rounds / 10;
    for (int ring = 0; ring < rings; ++ring) {
      const std::size_t n = region.size();
      for (std::size_t i = 0; i < n; ++i)
        for (int k = nbr.begin(region[i]); k < nbr.end(region[i]); ++k) add(nbr.at(k));
    }
    // One umbrella step over the region, every vertex from the same positions.
    Points next(static_cast<Eigen::Index>(region.size()), 3);
    for (std::size_t i = 0; i < region.size(); ++i) {
      const int v = region[i], b = nbr.begin(v), e = nbr.end(v);
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (int k = b; k < e; ++k) mean += V.row(nbr.at(k));
      next.row(static_cast<Eigen::Index>(i)) =
          e > b ? (V.row(v) + o.step * (mean / (e - b) - V.row(v))).eval() : V.row(v);
    }
    for (std::size_t i = 0; i < region.size(); ++i) {
      const int v = region[i];
      Eigen::RowVector3d move = next.row(static_cast<Eigen::Index>(i)) - original.row(v);
      const double length = move.norm();
      if (length > o.maxMove_m) move *= o.maxMove_m / length;
      V.row(v) = original.row(v) + move;
      ever[static_cast<std::size_t>(v)] = 1;
    }
    // Only edges of triangles with a moved vertex can have changed.
    touched.clear();
    for (int v : region)
      for (int k = faces.begin(v); k < faces.end(v); ++k)
        for (int c = 0; c < 3; ++c) {
          const int e = topo.faceEdges()(faces.at(k), c);
          if (!seen[static_cast<std::size_t>(e)]) {
            seen[static_cast<std::size_t>(e)] = 1;
            touched.push_back(e);
          }
        }
    for (int e : touched) {
      seen[static_cast<std::size_t>(e)] = 0;
      folded[static_cast<std::size_t>(e)] = canFold(e) && isFolded(e);
    }
    foldedList.erase(std::remove_if(foldedList.begin(), foldedList.end(),
                                    [&](int e) { return !folded[static_cast<std::size_t>(e)]; }),
                     foldedList.end());
    for (int e : touched)
      if (folded[static_cast<std::size_t>(e)] &&
          std::find(foldedList.begin(), foldedList.end(), e) == foldedList.end())
        foldedList.push_back(e);
  }
  std::vector<int> left = foldedEdgeList(topo, rest, V);
  if (!left.empty() && o.revertUnopened) {
    // Each connected patch of moved skin that still holds a fold goes back to where it was.
    std::vector<int> patch(static_cast<std::size_t>(nv), -1), stack;
    std::vector<std::vector<int>> patches;
    for (int s = 0; s < nv; ++s) {
      if (!ever[static_cast<std::size_t>(s)] || patch[static_cast<std::size_t>(s)] >= 0) continue;
      const int id = static_cast<int>(patches.size());
      patches.emplace_back();
      stack = {s};
      patch[static_cast<std::size_t>(s)] = id;
      while (!stack.empty()) {
        const int v = stack.back();
        stack.pop_back();
        patches.back().push_back(v);
        for (int k = nbr.begin(v); k < nbr.end(v); ++k) {
          const int w = nbr.at(k);
          if (ever[static_cast<std::size_t>(w)] && patch[static_cast<std::size_t>(w)] < 0) {
            patch[static_cast<std::size_t>(w)] = id;
            stack.push_back(w);
          }
        }
      }
    }
    std::vector<char> revert(patches.size(), 0);
    for (int e : left)
      for (int c = 0; c < 2; ++c) {
        const int id = patch[static_cast<std::size_t>(E(e, c))];
        if (id >= 0) revert[static_cast<std::size_t>(id)] = 1;
      }
    for (std::size_t id = 0; id < patches.size(); ++id)
      if (revert[id])
        for (int v : patches[id]) {
          V.row(v) = original.row(v);
          ever[static_cast<std::size_t>(v)] = 0;
        }
    left = foldedEdgeList(topo, rest, V);
  }
  r.after = static_cast<int>(left.size());
  for (int v = 0; v < nv; ++v)
    if (ever[static_cast<std::size_t>(v)]) {
      ++r.moved;
      r.maxMove_m = std::max(r.maxMove_m, (V.row(v) - original.row(v)).norm());
    }
  return r;
}

FoldFreeReport makeFoldFree(std::vector<SkeletonPose>& poses, const Topology& topo,
                            const Points& rest, const SkinningRig& skin, const FoldFreeOptions& o) {
  const int nk = static_cast<int>(poses.size());
  const auto nj = static_cast<Eigen::Index>(skin.joints.names.size());
  FoldFreeReport r;
  r.frames = nk;
  // The folded edges of a pose, as the options ask.
  FoldRelaxOptions relax;
  relax.maxRounds = o.relaxRounds;
  const auto foldsOf = [&](const SkeletonPose& p) {
    Points V = skinMesh(skin, rest, p);
    if (o.relaxFirst) relaxFolds(topo, rest, V, relax);
    return foldedEdgeList(topo, rest, V, o.minRestCos);
  };
  // Per frame, the tone that unfolds it on its own.
  std::vector<JointTone> tones(static_cast<std::size_t>(nk), JointTone(nj));
  for (int k = 0; k < nk; ++k) {
    if (o.cancelled && o.cancelled()) {
      r.cancelled = true;
      return r;  // nothing written to the poses yet
    }
    JointTone& tone = tones[static_cast<std::size_t>(k)];
    for (int attempt = 0; attempt < o.maxAttempts; ++attempt) {
      const SkeletonPose p = attenuatedJoints(poses[static_cast<std::size_t>(k)], tone, skin);
      const std::vector<int> folded = foldsOf(p);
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
      if (!foldsOf(pose).empty()) ++r.stillFolded;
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
    if (!foldsOf(pose).empty()) ++r.stillFolded;
  }
  if (keptCount > 0) r.meanSwingKept = kept / keptCount;
  if (nk > 0) r.jointShiftMeanMm = 1000 * shift / nk;
  return r;
}

}  // namespace panoman
