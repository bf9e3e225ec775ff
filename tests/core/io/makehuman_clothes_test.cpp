// MakeHuman's .mhclo reader and fit (core/io/makehuman.h), and what the exports take from
// MakeHuman's assets (core/io/makehuman_body.h): the UV layout on the template's triangles and
// the eye meshes fitted at rest.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>
#include <utility>

#include "core/base/error.h"
#include "core/geometry/uv_seams.h"
#include "core/io/makehuman.h"
#include "core/io/makehuman_body.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"

using namespace panoman;

namespace {

const std::string kMhDir = std::string(PANOMAN_ASSETS_DIR) + "/makehuman";

const MhBaseMesh& base() {
  static const MhBaseMesh b = readMhBaseMesh(kMhDir + "/3dobjs/base.obj");
  return b;
}

void expectRejected(const std::string& text, const std::string& part, int vertexCount = 10) {
  testfiles::expectError([&] { parseMhClothes(text, "in.mhclo", vertexCount); },
                         {"in.mhclo", part});
}

const char* const kSmall =
    "# comment\nname Two\nuuid 1-2\nobj_file two.obj\ntag a b\n"
    "x_scale 0 1 2.0\ny_scale 0 2 1.0\n"
    "verts 0\n3\n0 1 2 0.5 0.25 0.25 1 2 -1\n"
    "delete_verts\n4 6 - 8 9\n";

}  // namespace

TEST(MhClothes, ParsesHeaderVerticesAndDeletedVertices) {
  const MhClothes c = parseMhClothes(kSmall, "in.mhclo", 10);
  EXPECT_EQ(c.name, "Two");
  EXPECT_EQ(c.uuid, "1-2");
  EXPECT_EQ(c.objFile, "two.obj");
  ASSERT_EQ(c.other.size(), 1u);
  EXPECT_EQ(c.other[0], (std::pair<std::string, std::string>{"tag", "a b"}));
  ASSERT_EQ(c.vertices.size(), 2u);
  EXPECT_EQ(c.vertices[0].ref[0], 3);
  EXPECT_EQ(c.vertices[0].weight[0], 1.0);
  EXPECT_EQ(c.vertices[0].offset, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.vertices[1].ref, (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(c.vertices[1].offset, Eigen::Vector3d(1, 2, -1));
  EXPECT_EQ(c.deleteVertices, (std::vector<int>{4, 6, 7, 8, 9}));
  EXPECT_EQ(c.scale[0].a, 0);
  EXPECT_EQ(c.scale[2].a, -1) << "no z_scale";
}

TEST(MhClothes, FitBlendsTheReferencesAndScalesTheOffsets) {
  const MhClothes c = parseMhClothes(kSmall, "in.mhclo", 10);
  Points V = Points::Random(10, 3);
  const Points P = fitMhClothes(c, V, "in.mhclo");
  ASSERT_EQ(P.rows(), 2);
  EXPECT_EQ(P.row(0), V.row(3)) << "a single-index vertex sits on its base vertex";
  const Eigen::Vector3d s(std::abs(V(0, 0) - V(1, 0)) / 2.0, std::abs(V(0, 1) - V(2, 1)), 1.0);
  const Eigen::Vector3d want = 0.5 * V.row(0).transpose() + 0.25 * V.row(1).transpose() +
                               0.25 * V.row(2).transpose() +
                               s.cwiseProduct(Eigen::Vector3d(1, 2, -1));
  EXPECT_LT((P.row(1).transpose() - want).norm(), 1e-12);
  // With a scale on every axis, scaling the base mesh scales the fit about the origin: the
  // offsets follow the body's size.
  const MhClothes all = parseMhClothes(std::string("z_scale 1 2 3.0\n") + kSmall, "in.mhclo", 10);
  const Points A = fitMhClothes(all, V, "in.mhclo");
  const Points A2 = fitMhClothes(all, Points(2.0 * V), "in.mhclo");
  EXPECT_LT((A2 - 2.0 * A).cwiseAbs().maxCoeff(), 1e-12);
  testfiles::expectError([&] { fitMhClothes(c, Points(V.topRows(3)), "in.mhclo"); },
                         {"in.mhclo", "outside"});
  V.row(1) = V.row(0);
  testfiles::expectError([&] { fitMhClothes(c, V, "in.mhclo"); }, {"in.mhclo", "degenerate"});
}

TEST(MhClothes, RejectsBadInput) {
  const std::string head = "obj_file a.obj\nverts 0\n";
  expectRejected(head + "1 2\n", "in.mhclo:3");
  expectRejected(head + "1 2\n", "1 or 9 fields");
  expectRejected(head + "-1\n", "negative");
  expectRejected(head + "10\n", "out of range");
  expectRejected(head + "1.5\n", "not an integer");
  expectRejected(head + "0 1 2 nan 0 0 0 0 0\n", "finite");
  expectRejected(head + "0 1 2 1 0 0 0 0 x\n", "finite");
  expectRejected("obj_file a.obj\nobj_file b.obj\nverts 0\n1\n", "twice");
  expectRejected("obj_file a.obj\n", "no 'verts'");
  expectRejected("obj_file a.obj\nverts 0\n", "lists no vertices");
  expectRejected("verts 0\n1\n", "obj_file");
  expectRejected("obj_file a.obj\nverts\n1\n", "verts N");
  expectRejected("obj_file a.obj\nx_scale 1 2\nverts 0\n1\n", "x_scale A B SIZE");
  expectRejected("obj_file a.obj\nx_scale 1 2 0\nverts 0\n1\n", "> 0");
  expectRejected("obj_file a.obj\nx_scale 1 2 -1\nverts 0\n1\n", "> 0");
  expectRejected("5\nobj_file a.obj\nverts 0\n1\n", "outside");
  expectRejected(head + "1\ndelete_verts\n5 - 3\n", "empty");
  // A range expands to its vertices: never beyond the mesh, and without a mesh not to gigabytes.
  expectRejected(head + "1\ndelete_verts\n2 - 9 0 - 9\n", "more than 10");
  expectRejected(head + "1\ndelete_verts\n0 - 999999999\n", "more than", -1);
  expectRejected(head + "1\ndelete_verts\n- 3\n", "a - b");
  expectRejected(head + "1\ndelete_verts\n3 -\n", "a - b");
  testfiles::expectError([] { readMhClothes("/nonexistent/eyes.mhclo"); },
                         {"/nonexistent/eyes.mhclo"});
}

TEST(MhClothes, TheEyesOfTheAssetsFitTheirMeshes) {
  for (const char* name : {"high-poly", "low-poly"}) {
    SCOPED_TRACE(name);
    const std::string path = kMhDir + "/eyes/" + name + "/" + name + ".mhclo";
    const MhClothes c = readMhClothes(path, kMhBaseVertexCount);
    EXPECT_EQ(c.objFile, std::string(name) + ".obj");
    const MhFittedMesh eyes = loadMhFittedMesh(path, base());
    EXPECT_EQ(static_cast<std::size_t>(eyes.V.rows()), c.vertices.size());
    EXPECT_TRUE(eyes.V.allFinite());
    ASSERT_FALSE(eyes.uv.empty());
    EXPECT_EQ(eyes.uv.corner.rows(), eyes.F.rows());
    EXPECT_GE(eyes.uv.uv.minCoeff(), 0.0);
    EXPECT_LE(eyes.uv.uv.maxCoeff(), 1.0);
    // Both eyes, on either side of the midline, near the template's eye sockets: between the
    // template's chin and crown, in front of its ears.
    int left = 0;
    for (Eigen::Index i = 0; i < eyes.V.rows(); ++i) left += eyes.V(i, 0) > 0;
    EXPECT_GT(left, 0);
    EXPECT_LT(left, eyes.V.rows());
    const TriMesh t = loadTemplate(kTemplatePath);
    EXPECT_LT(eyes.V.col(1).maxCoeff(), t.V.col(1).maxCoeff());
    EXPECT_GT(eyes.V.col(1).minCoeff(), t.V.col(1).maxCoeff() - 0.25);
  }
}

TEST(MhTemplateUvs, EveryTriangleOfTheTemplateGetsMakeHumansUvs) {
  const TriMesh t = loadTemplate(kTemplatePath);
  const UvCorners uv = mhTemplateUvs(base(), t.F, "base.obj");
  ASSERT_EQ(uv.corner.rows(), t.F.rows());
  std::set<int> used;
  std::set<std::pair<int, int>> pairs;
  for (Eigen::Index f = 0; f < t.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int c = uv.corner(f, k);
      ASSERT_GE(c, 0);
      ASSERT_LT(c, uv.uv.rows());
      used.insert(c);
      pairs.emplace(t.F(f, k), c);
    }
  }
  for (int c : used) {
    EXPECT_GE(uv.uv.row(c).minCoeff(), 0.0);
    EXPECT_LE(uv.uv.row(c).maxCoeff(), 1.0);
  }
  // Split at the seams: one vertex per (vertex, UV) pair; MakeHuman's README counts 14517 for
  // the body (assets/makehuman/README.md, /work/shared/makehuman/README.md).
  const UvSplit s = splitUvSeams(static_cast<int>(t.V.rows()), t.F, uv);
  EXPECT_EQ(s.source.size(), pairs.size());
  EXPECT_EQ(s.source.size(), 14517u);
  // A triangle that is not MakeHuman's is refused.
  Triangles bad = t.F;
  bad.row(0) << 0, 5000, 10000;
  testfiles::expectError([&] { mhTemplateUvs(base(), bad, "base.obj"); },
                         {"base.obj", "triangle 0"});
}
