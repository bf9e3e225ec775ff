#pragma once
// A bounding-volume hierarchy over a triangle mesh for segment-intersection queries (visibility
// tests while computing skinning weights). Built once; queries are const and thread-safe.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

#include "core/mesh.h"

namespace panoman {

class TriangleBvh {
 public:
  /// V  #V by 3 positions;  F  #F by 3 triangles. Precondition: indices in range.
  TriangleBvh(const Points& V, const Triangles& F);

  /// Whether the open segment from a to b crosses any triangle, ignoring hits within `skip`
  /// (a fraction of the segment's length in [0, 1)) of a and of b — so a segment that starts or
  /// ends on the surface does not hit the triangles it starts or ends on.
  bool segmentHits(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double skip = 1e-6) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int first = 0, count = 0;   // leaf: triangles order_[first, first + count)
  };
  int build(int first, int count, int depth);

  std::vector<Eigen::Vector3d> a_, e1_, e2_;  // per triangle: corner 0 and two edge vectors
  std::vector<Eigen::AlignedBox3d> boxes_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

}  // namespace panoman
