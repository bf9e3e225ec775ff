#include "core/geometry/triangle_bvh.h"

#include <gtest/gtest.h>

#include "core/geometry/topology.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

TEST(TriangleBvh, SegmentsThroughASphereHitItAndOutsideOnesDoNot) {
  const TriMesh s = testmesh::icosphere(3);
  const TriangleBvh bvh(s.V, s.F);
  EXPECT_TRUE(bvh.segmentHits({0, 0, 0}, {2, 0.1, 0.2}));
  EXPECT_FALSE(bvh.segmentHits({0, 0, 0}, {0.5, 0.1, 0.2}));
  EXPECT_FALSE(bvh.segmentHits({2, 2, 2}, {3, 2, 2}));
  EXPECT_TRUE(bvh.segmentHits({-3, 0.05, 0}, {3, 0.05, 0}));
}

TEST(TriangleBvh, CountsSelfIntersectionsOfOverlappingPieces) {
  const TriMesh s = testmesh::icosphere(2);
  const Topology t(s.F, static_cast<int>(s.V.rows()));
  EXPECT_EQ(TriangleBvh(s.V, s.F).countSelfIntersections(s.V, t.edges()), 0);
  // Two copies, the second shifted by half a radius: their surfaces cross.
  const Eigen::Index n = s.V.rows();
  Points V(2 * n, 3);
  V << s.V, (s.V.rowwise() + Eigen::RowVector3d(0.5, 0, 0));
  Triangles F(2 * s.F.rows(), 3);
  F << s.F, (s.F.array() + static_cast<int>(n)).matrix();
  const Topology both(F, static_cast<int>(V.rows()));
  EXPECT_GT(TriangleBvh(V, F).countSelfIntersections(V, both.edges()), 0);
}
