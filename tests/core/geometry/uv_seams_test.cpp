// splitUvSeams (core/geometry/uv_seams.h): every corner keeps its vertex and its UV, the first
// #V vertices stay in place, each (vertex, UV) pair becomes exactly one vertex.
#include "core/geometry/uv_seams.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

/// Checks the invariants of a split of (numVertices, F, uv).
void expectSplitInvariants(int numVertices, const Triangles& F, const UvCorners& uv,
                           const UvSplit& s) {
  ASSERT_EQ(s.F.rows(), F.rows());
  ASSERT_EQ(s.uv.rows(), static_cast<Eigen::Index>(s.source.size()));
  ASSERT_GE(static_cast<int>(s.source.size()), numVertices);
  for (int i = 0; i < numVertices; ++i) EXPECT_EQ(s.source[static_cast<std::size_t>(i)], i);
  std::map<int, std::pair<int, int>> pairOf;  // output vertex -> (vertex, UV index)
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int out = s.F(f, k);
      ASSERT_GE(out, 0);
      ASSERT_LT(out, static_cast<int>(s.source.size()));
      EXPECT_EQ(s.source[static_cast<std::size_t>(out)], F(f, k));
      EXPECT_EQ(s.uv.row(out), uv.uv.row(uv.corner(f, k)));
      const auto [it, added] = pairOf.try_emplace(out, F(f, k), uv.corner(f, k));
      EXPECT_EQ(it->second, std::make_pair(F(f, k), uv.corner(f, k))) << "one UV per output vertex";
    }
  }
  std::set<std::pair<int, int>> distinct;
  for (const auto& [out, pair] : pairOf) distinct.insert(pair);
  EXPECT_EQ(distinct.size(), pairOf.size()) << "no (vertex, UV) pair is split twice";
  for (std::size_t out = static_cast<std::size_t>(numVertices); out < s.source.size(); ++out)
    EXPECT_TRUE(pairOf.count(static_cast<int>(out))) << "every copy is used";
}

}  // namespace

TEST(UvSeams, WithoutSeamsNothingIsSplit) {
  const TriMesh m = testmesh::icosphere(1);
  UvCorners uv;
  uv.uv = Uvs::Random(m.V.rows(), 2);
  uv.corner = m.F;  // the UV of a vertex is its own
  const UvSplit s = splitUvSeams(static_cast<int>(m.V.rows()), m.F, uv);
  EXPECT_EQ(static_cast<Eigen::Index>(s.source.size()), m.V.rows());
  EXPECT_EQ(s.F, m.F);
  expectSplitInvariants(static_cast<int>(m.V.rows()), m.F, uv, s);
}

TEST(UvSeams, EveryCornerKeepsItsVertexAndUv) {
  const TriMesh m = testmesh::icosphere(2);
  std::mt19937 rng(3);
  // Each triangle picks, per corner, one of two UVs of its vertex: seams everywhere.
  UvCorners uv;
  uv.uv = Uvs::Random(2 * m.V.rows(), 2);
  uv.corner.resize(m.F.rows(), 3);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) uv.corner(f, k) = 2 * m.F(f, k) + static_cast<int>(rng() % 2);
  const UvSplit s = splitUvSeams(static_cast<int>(m.V.rows()), m.F, uv);
  EXPECT_GT(static_cast<Eigen::Index>(s.source.size()), m.V.rows());
  EXPECT_LE(static_cast<Eigen::Index>(s.source.size()), 2 * m.V.rows());
  expectSplitInvariants(static_cast<int>(m.V.rows()), m.F, uv, s);
}

TEST(UvSeams, AnUnusedVertexKeepsItsPlaceWithUvZero) {
  Triangles F(1, 3);
  F << 0, 2, 3;
  UvCorners uv;
  uv.uv = Uvs::Constant(3, 2, 0.5);
  uv.corner.resize(1, 3);
  uv.corner << 0, 1, 2;
  const UvSplit s = splitUvSeams(4, F, uv);
  ASSERT_EQ(s.source.size(), 4u);
  EXPECT_EQ(s.uv.row(1), Eigen::RowVector2d(0, 0));
  expectSplitInvariants(4, F, uv, s);
}
