#include "core/geometry/winding.h"

#include <gtest/gtest.h>

#include "tests/support/test_meshes.h"

using namespace panoman;

TEST(Winding, OneInsideZeroOutsideAClosedSurface) {
  const TriMesh m = testmesh::icosphere(2);
  EXPECT_NEAR(windingNumber(m.V, m.F, Eigen::Vector3d::Zero()), 1.0, 1e-12);
  EXPECT_NEAR(windingNumber(m.V, m.F, Eigen::Vector3d(0.3, -0.5, 0.6)), 1.0, 1e-12);
  EXPECT_NEAR(windingNumber(m.V, m.F, Eigen::Vector3d(1.5, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(windingNumber(m.V, m.F, Eigen::Vector3d(0, 40, -3)), 0.0, 1e-12);
  // Reversed orientation counts inside as -1.
  Triangles flipped = m.F;
  flipped.col(1).swap(flipped.col(2));
  EXPECT_NEAR(windingNumber(m.V, flipped, Eigen::Vector3d::Zero()), -1.0, 1e-12);
}

TEST(Winding, NestedSurfacesAddUp) {
  const TriMesh a = testmesh::icosphere(1);
  TriMesh both{Points(2 * a.V.rows(), 3), Triangles(2 * a.F.rows(), 3)};
  both.V << a.V, 0.5 * a.V;
  both.F << a.F, (a.F.array() + static_cast<int>(a.V.rows())).matrix();
  Points P(3, 3);
  P << 0, 0, 0, 0.7, 0.2, 0, 2, 0, 0;
  const Eigen::VectorXd w = windingNumbers(both.V, both.F, P);
  EXPECT_NEAR(w[0], 2.0, 1e-12);
  EXPECT_NEAR(w[1], 1.0, 1e-12);
  EXPECT_NEAR(w[2], 0.0, 1e-12);
}
