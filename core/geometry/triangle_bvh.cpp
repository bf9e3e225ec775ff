#include "core/geometry/triangle_bvh.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace panoman {

TriangleBvh::TriangleBvh(const Points& V, const Triangles& F) : F_(F) {
  const int nf = static_cast<int>(F.rows());
  a_.resize(nf);
  e1_.resize(nf);
  e2_.resize(nf);
  boxes_.resize(nf);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d p = V.row(F(f, 0)), q = V.row(F(f, 1)), r = V.row(F(f, 2));
    a_[f] = p;
    e1_[f] = q - p;
    e2_[f] = r - p;
    boxes_[f] = Eigen::AlignedBox3d(p);
    boxes_[f].extend(q);
    boxes_[f].extend(r);
  }
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  nodes_.reserve(2 * static_cast<size_t>(nf));
  if (nf > 0) build(0, nf, 0);
}

int TriangleBvh::build(int first, int count, int depth) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box;
  for (int i = first; i < first + count; ++i) box.extend(boxes_[order_[i]]);
  nodes_[id].box = box;
  if (count <= 4 || depth > 40) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return id;
  }
  // Median split along the longest axis of the box.
  int axis;
  box.sizes().maxCoeff(&axis);
  const int mid = first + count / 2;
  std::nth_element(
      order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
      [&](int x, int y) { return boxes_[x].center()[axis] < boxes_[y].center()[axis]; });
  const int left = build(first, mid - first, depth + 1);
  const int right = build(mid, first + count - mid, depth + 1);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

namespace {

/// Slab test of the segment a + t d, t in [t0, t1], against a box.
bool segmentMeetsBox(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& d, double t0, double t1) {
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-300) {
      if (a[k] < box.min()[k] || a[k] > box.max()[k]) return false;
      continue;
    }
    double u = (box.min()[k] - a[k]) / d[k], v = (box.max()[k] - a[k]) / d[k];
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

template <typename Skip>
bool TriangleBvh::hits(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t0, double t1,
                       const Skip& skipTriangle) const {
  if (nodes_.empty()) return false;
  const Eigen::Vector3d d = b - a;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (!segmentMeetsBox(n.box, a, d, t0, t1)) continue;
    if (n.left >= 0) {
      stack[top++] = n.left;
      stack[top++] = n.right;
      continue;
    }
    for (int i = n.first; i < n.first + n.count; ++i) {
      const int f = order_[i];
      if (skipTriangle(f)) continue;
      // Moller-Trumbore.
      const Eigen::Vector3d p = d.cross(e2_[f]);
      const double det = e1_[f].dot(p);
      if (std::abs(det) < 1e-300) continue;
      const double inv = 1.0 / det;
      const Eigen::Vector3d s = a - a_[f];
      const double u = s.dot(p) * inv;
      if (u < 0 || u > 1) continue;
      const Eigen::Vector3d q = s.cross(e1_[f]);
      const double v = d.dot(q) * inv;
      if (v < 0 || u + v > 1) continue;
      const double t = e2_[f].dot(q) * inv;
      if (t > t0 && t < t1) return true;
    }
  }
  return false;
}

bool TriangleBvh::segmentHits(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              double skip) const {
  return hits(a, b, skip, 1.0 - skip, [](int) { return false; });
}

bool TriangleBvh::edgeCrossesSurface(int va, int vb, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b) const {
  return hits(a, b, 0.0, 1.0, [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (F_(f, k) == va || F_(f, k) == vb) return true;
    return false;
  });
}

int TriangleBvh::countSelfIntersections(
    const Points& V, const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edges) const {
  int count = 0;
  for (Eigen::Index e = 0; e < edges.rows(); ++e) {
    const int va = edges(e, 0), vb = edges(e, 1);
    count += edgeCrossesSurface(va, vb, V.row(va).transpose(), V.row(vb).transpose());
  }
  return count;
}

}  // namespace panoman
