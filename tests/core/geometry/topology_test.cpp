#include "core/geometry/topology.h"

#include <gtest/gtest.h>

#include "core/base/error.h"
#include "tests/support/test_meshes.h"

using panoman::Error;
using panoman::Topology;
using panoman::Triangles;

TEST(Topology, ClosedSphereSatisfiesEuler) {
  const auto m = panoman::testmesh::icosphere(3);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  EXPECT_TRUE(t.isClosed());
  EXPECT_EQ(t.numVertices() - t.numEdges() + t.numFaces(), 2);
  EXPECT_EQ(2 * t.numEdges(), 3 * t.numFaces());
  EXPECT_EQ(t.numComponents(), 1);
  EXPECT_NO_THROW(t.requireClosedConnected("sphere"));
}

TEST(Topology, EdgeFacesRunTheEdgeInTheDocumentedDirection) {
  const auto m = panoman::testmesh::icosphere(2);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  for (int e = 0; e < t.numEdges(); ++e) {
    const int a = t.edges()(e, 0), b = t.edges()(e, 1);
    ASSERT_LT(a, b);
    for (int s = 0; s < 2; ++s) {
      const int f = t.edgeFaces()(e, s);
      const int from = s == 0 ? a : b, to = s == 0 ? b : a;
      bool runs = false, hasOpposite = false;
      for (int k = 0; k < 3; ++k) {
        runs |= m.F(f, k) == from && m.F(f, (k + 1) % 3) == to;
        hasOpposite |= m.F(f, k) == t.edgeOpposite()(e, s);
      }
      EXPECT_TRUE(runs) << "edge " << e << " side " << s;
      EXPECT_TRUE(hasOpposite);
      EXPECT_NE(t.edgeOpposite()(e, s), a);
      EXPECT_NE(t.edgeOpposite()(e, s), b);
    }
  }
}

TEST(Topology, FaceEdgesAndNeighboursAgree) {
  const auto m = panoman::testmesh::icosphere(2);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  for (int f = 0; f < t.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = t.faceEdges()(f, k), g = t.faceNeighbors()(f, k);
      const int a = std::min(m.F(f, k), m.F(f, (k + 1) % 3));
      EXPECT_EQ(t.edges()(e, 0), a);
      EXPECT_TRUE(t.edgeFaces()(e, 0) == f || t.edgeFaces()(e, 1) == f);
      bool back = false;
      for (int j = 0; j < 3; ++j) back |= t.faceNeighbors()(g, j) == f;
      EXPECT_TRUE(back);
    }
}

TEST(Topology, NumberingDependsOnlyOnTriangles) {
  const auto m = panoman::testmesh::icosphere(1);
  const Topology a(m.F, static_cast<int>(m.V.rows())), b(m.F, static_cast<int>(m.V.rows()));
  EXPECT_EQ(a.edges(), b.edges());
  EXPECT_EQ(a.edgeFaces(), b.edgeFaces());
}

TEST(Topology, OpenMeshIsDetectedAndRejectedForReconstruction) {
  const auto m = panoman::testmesh::icosphere(1);
  const Triangles open = m.F.topRows(m.F.rows() - 1);
  const Topology t(open, static_cast<int>(m.V.rows()));
  EXPECT_FALSE(t.isClosed());
  EXPECT_EQ(t.numBoundaryEdges(), 3);
  EXPECT_THROW(t.requireClosedConnected("open"), Error);
}

TEST(Topology, RejectsNonManifoldEdge) {
  Triangles F(3, 3);
  F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_THROW(Topology(F, 5), Error);
}

TEST(Topology, RejectsInconsistentOrientation) {
  Triangles F(2, 3);
  F << 0, 1, 2, 0, 1, 3;
  try {
    Topology t(F, 4, "bad.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.obj"), std::string::npos);
  }
}

TEST(Topology, RejectsOutOfRangeAndRepeatedIndices) {
  Triangles F(1, 3);
  F << 0, 1, 7;
  EXPECT_THROW(Topology(F, 3), Error);
  F << 0, 1, -1;
  EXPECT_THROW(Topology(F, 3), Error);
  F << 0, 1, 1;
  EXPECT_THROW(Topology(F, 3), Error);
  EXPECT_THROW(Topology(Triangles(0, 3), 3), Error);
}

TEST(Topology, CountsPiecesAndUnusedVertices) {
  const auto m = panoman::testmesh::icosphere(1);
  const int n = static_cast<int>(m.V.rows());
  Triangles two(2 * m.F.rows(), 3);
  two << m.F, (m.F.array() + n).matrix();
  const Topology t(two, 2 * n + 1);
  EXPECT_EQ(t.numComponents(), 2);
  EXPECT_EQ(t.numIsolatedVertices(), 1);
  EXPECT_THROW(t.requireClosedConnected("two spheres"), Error);
}
