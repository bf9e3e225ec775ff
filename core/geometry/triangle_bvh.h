#pragma once
// A bounding-volume hierarchy over a triangle mesh for segment-intersection queries (visibility
// tests while computing skinning weights). Built once; queries are const and thread-safe.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

class TriangleBvh {
 public:
  /// V  #V by 3 positions;  F  #F by 3 triangles. Precondition: indices in range.
  TriangleBvh(const Points& V, const Triangles& F);

  /// Whether the open segment from a to b crosses any triangle, ignoring hits within `skip`
  /// (a fraction of the segment's length in [0, 1)) of a and of b — so a segment that starts or
  /// ends on the surface does not hit the triangles it starts or ends on.
  bool segmentHits(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double skip = 1e-6) const;

  /// Whether the mesh edge between vertices va and vb (positions a, b) crosses a triangle that
  /// does not contain va or vb: a self-intersection of the surface.
  bool edgeCrossesSurface(int va, int vb, const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

  /// Number of edges of `topo`-style list (#E by 2 vertex indices) crossing the surface.
  int countSelfIntersections(
      const Points& V, const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edges) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int first = 0, count = 0;   // leaf: triangles order_[first, first + count)
  };
  int build(int first, int count, int depth);
  template <typename Skip>
  bool hits(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t0, double t1,
            const Skip& skipTriangle) const;

  Triangles F_;
  std::vector<Eigen::Vector3d> a_, e1_, e2_;  // per triangle: corner 0 and two edge vectors
  std::vector<Eigen::AlignedBox3d> boxes_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

}  // namespace panoman
