#include "core/geometry/vertex_normals.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/support/test_meshes.h"

namespace {

using panoman::Points;
using panoman::TriMesh;
using panoman::vertexNormals;

TEST(VertexNormals, UnitAndOutwardOnAClosedConvexMesh) {
  TriMesh m = panoman::testmesh::limb(2);
  m.V.rowwise() += Eigen::RowVector3d(-2.0, 0.5, 3.0);
  const Points N = vertexNormals(m.V, m.F);
  ASSERT_EQ(N.rows(), m.V.rows());
  const Eigen::RowVector3d centroid = m.V.colwise().mean();
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    EXPECT_NEAR(N.row(i).norm(), 1.0, 1e-12) << i;
    EXPECT_GT(N.row(i).dot(m.V.row(i) - centroid), 0.0) << i;
  }
}

TEST(VertexNormals, FollowRigidMotionsAndIgnoreScale) {
  const TriMesh m = panoman::testmesh::limb(1);
  std::mt19937 rng(3);
  const Eigen::Isometry3d T = panoman::testmesh::randomRigidMotion(rng);
  const Points N = vertexNormals(m.V, m.F);
  const Points moved = vertexNormals(panoman::testmesh::transformed(m.V, T), m.F);
  const Points rotated = (N * T.linear().transpose()).eval();
  EXPECT_LE((moved - rotated).cwiseAbs().maxCoeff(), 1e-12);
  for (const double s : {1e-8, 1e8}) {
    EXPECT_LE((vertexNormals(m.V * s, m.F) - N).cwiseAbs().maxCoeff(), 1e-12) << s;
  }
}

TEST(VertexNormals, OneTriangleGivesItsFaceNormalAndAnUnusedVertexUnitZ) {
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 7, 7, 7;
  panoman::Triangles F(1, 3);
  F << 0, 2, 1;  // clockwise seen from +z: the normal is -z
  const Points N = vertexNormals(V, F);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(N.row(i), Eigen::RowVector3d(0, 0, -1)) << i;
  EXPECT_EQ(N.row(3), Eigen::RowVector3d(0, 0, 1));
}

}  // namespace
