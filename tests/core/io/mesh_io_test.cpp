#include "core/io/mesh_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"

namespace {

using panoman::testfiles::expectError;
using panoman::testfiles::readFile;
using panoman::testfiles::writeFile;

namespace fs = std::filesystem;
using panoman::Error;
using panoman::Points;
using panoman::readMesh;
using panoman::Triangles;
using panoman::TriMesh;
using panoman::writeMesh;

fs::path scratch(const std::string& test) {
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "mesh_io" / test;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Bit-for-bit equality of positions (tells -0.0 from 0.0) and equality of triangles.
void expectIdentical(const TriMesh& a, const TriMesh& b) {
  ASSERT_EQ(a.V.rows(), b.V.rows());
  ASSERT_EQ(a.F.rows(), b.F.rows());
  for (Eigen::Index i = 0; i < a.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(std::bit_cast<std::uint64_t>(a.V(i, k)), std::bit_cast<std::uint64_t>(b.V(i, k)))
          << "vertex " << i << " coordinate " << k << ": " << a.V(i, k) << " vs " << b.V(i, k);
    }
  }
  EXPECT_EQ(a.F, b.F);
}

/// Doubles of every magnitude and full mantissas, including -0, subnormals and extremes;
/// triangles including non-manifold and repeated ones.
TriMesh awkwardMesh() {
  std::mt19937_64 rng(20240601);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  TriMesh m;
  m.V.resize(200, 3);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) m.V(i, k) = std::ldexp(unit(rng), exponent(rng) % 40);
  }
  m.V.row(0) << -0.0, 0.0, std::numeric_limits<double>::denorm_min();
  m.V.row(1) << std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
      std::numeric_limits<double>::min();
  m.V.row(2) << 0.1, 1.0 / 3.0, -2.0 / 3.0;
  m.V.row(3) << 1e-300 * unit(rng), 1e300 * unit(rng), std::nextafter(1.0, 2.0);
  std::uniform_int_distribution<int> vertex(0, static_cast<int>(m.V.rows()) - 1);
  m.F.resize(300, 3);
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) m.F.row(t) << vertex(rng), vertex(rng), vertex(rng);
  m.F.row(0) << 0, 1, 2;  // three triangles on one edge and a duplicate: non-manifold
  m.F.row(1) << 1, 0, 3;
  m.F.row(2) << 0, 1, 4;
  m.F.row(3) << 0, 1, 2;
  m.F.row(4) << 5, 5, 6;  // degenerate
  return m;
}

const TriMesh& templateMesh() {
  static const TriMesh mesh = panoman::loadTemplate();
  return mesh;
}

// --- Round trips

TEST(MeshIo, ObjRoundTripIsBitExact) {
  const fs::path path = scratch("obj_round_trip") / "mesh.obj";
  const TriMesh m = awkwardMesh();
  writeMesh(path.string(), m);
  expectIdentical(readMesh(path.string()), m);
}

TEST(MeshIo, PlyRoundTripIsBitExact) {
  const fs::path path = scratch("ply_round_trip") / "mesh.ply";
  const TriMesh m = awkwardMesh();
  writeMesh(path.string(), m);
  expectIdentical(readMesh(path.string()), m);
  EXPECT_NE(readFile(path).find("property double x\n"), std::string::npos);
  EXPECT_NE(readFile(path).find("format binary_little_endian 1.0\n"), std::string::npos);
}

TEST(MeshIo, TemplateRoundTripsThroughBothFormats) {
  const fs::path dir = scratch("template_round_trip");
  for (const char* name : {"template.obj", "template.ply"}) {
    writeMesh((dir / name).string(), templateMesh());
    expectIdentical(readMesh((dir / name).string()), templateMesh());
  }
}

TEST(MeshIo, ExtensionsAreCaseInsensitive) {
  const fs::path dir = scratch("case");
  const TriMesh m = awkwardMesh();
  for (const char* name : {"a.OBJ", "b.Ply"}) {
    writeMesh((dir / name).string(), m);
    expectIdentical(readMesh((dir / name).string()), m);
  }
}

TEST(MeshIo, KeepsAKnownVertexPermutation) {
  const fs::path dir = scratch("permutation");
  const TriMesh& original = templateMesh();
  const auto n = static_cast<int>(original.V.rows());
  std::vector<int> order(static_cast<std::size_t>(n));  // new row r holds old vertex order[r]
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  std::vector<int> where(order.size());
  for (int r = 0; r < n; ++r)
    where[static_cast<std::size_t>(order[static_cast<std::size_t>(r)])] = r;
  TriMesh permuted{Points(n, 3), Triangles(original.F.rows(), 3)};
  for (int r = 0; r < n; ++r)
    permuted.V.row(r) = original.V.row(order[static_cast<std::size_t>(r)]);
  for (Eigen::Index t = 0; t < original.F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      permuted.F(t, k) = where[static_cast<std::size_t>(original.F(t, k))];
    }
  }
  for (const char* name : {"permuted.obj", "permuted.ply"}) {
    writeMesh((dir / name).string(), permuted);
    const TriMesh back = readMesh((dir / name).string());
    expectIdentical(back, permuted);
    for (int r = 0; r < n; r += 997) {
      EXPECT_EQ(back.V.row(r), original.V.row(order[static_cast<std::size_t>(r)]));
    }
  }
}

TEST(MeshIo, KeepsUnusedVerticesAndNonManifoldFaces) {
  const fs::path path = scratch("non_manifold") / "fan.obj";
  // Vertex 5 is used by no face; edge 1-2 is shared by three faces; the last face repeats one.
  writeFile(path,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\nv 9 9 9\n"
            "f 1 2 3\nf 2 1 4\nf 1 2 5\nf 1 2 3\n");
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.V.rows(), 6);
  ASSERT_EQ(m.F.rows(), 4);
  EXPECT_EQ(m.V.row(5), Eigen::RowVector3d(9, 9, 9));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 0, 3));
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(0, 1, 2));
}

// --- OBJ syntax

TEST(MeshIo, ObjQuadsSplitAlongTheShorterDiagonal) {
  const fs::path path = scratch("obj_quads") / "quads.obj";
  // Quad 1: |v1-v3| = sqrt(10) > |v2-v4| = sqrt(2). Quad 2 is the same shape started at v2.
  writeFile(path, "v 0 0 0\nv 1 0 0\nv 3 1 0\nv 0 1 0\nf 1 2 3 4\nf 2 3 4 1\nf 1 2 3 4 1\n");
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.F.rows(), 7);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(1, 2, 3));
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(1, 3, 0));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(0, 1, 2));  // pentagon: fan from its first corner
  EXPECT_EQ(m.F.row(6), Eigen::RowVector3i(0, 3, 0));
}

TEST(MeshIo, ObjSlashFormsNegativeIndicesAndIgnoredStatements) {
  const fs::path path = scratch("obj_syntax") / "syntax.obj";
  writeFile(path,
            "# a comment\r\n"
            "mtllib x.mtl\r\n"
            "o body\r\n"
            "g group1\r\n"
            "v 0 0 0\r\n"
            "v +1 0 0 1.0   # w is ignored\r\n"
            "v 0 1 0 0.5 0.5 0.5\r\n"
            "vt 0 0\r\nvt 1 0\r\nvt 0 1\r\n"
            "vn 0 0 1\r\n"
            "usemtl skin\r\ns 1\r\n"
            "f 1/1/1 2/2/1 3/3/1\r\n"
            "f 1//1 2//1 3//1\r\n"
            "f 1/1 2/2 3/3\r\n"
            "v 1e0 1E0 -0.0\r\n"
            "f -4 -3 \\\r\n"
            "  -1/-1/-1\r\n"
            "l 1 2\r\n"
            "f\t2\t4\t3\r\n");
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 5);
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(1, 1, 0));
  EXPECT_TRUE(std::signbit(m.V(3, 2)));
  for (Eigen::Index t = 0; t < 3; ++t) EXPECT_EQ(m.F.row(t), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(1, 3, 2));
}

TEST(MeshIo, ObjFacesMayReferToLaterVertices) {
  const fs::path path = scratch("obj_forward") / "forward.obj";
  writeFile(path, "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  const TriMesh m = readMesh(path.string());
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
}

// --- PLY syntax

TEST(MeshIo, ReadsAsciiPlyWithExtraPropertiesAndElements) {
  const fs::path path = scratch("ply_ascii") / "extra.ply";
  writeFile(path,
            "ply\r\n"
            "format ascii 1.0\r\n"
            "comment made by hand\r\n"
            "obj_info test\r\n"
            "element vertex 4\r\n"
            "property uchar red\r\n"
            "property float z\r\n"
            "property double y\r\n"
            "property list uchar float junk\r\n"
            "property int x\r\n"
            "element face 2\r\n"
            "property uchar flags\r\n"
            "property list uchar uint vertex_index\r\n"
            "element edge 1\r\n"
            "property int vertex1\r\n"
            "property int vertex2\r\n"
            "end_header\r\n"
            "255 0.5 0.25 2 1.5 2.5 1\r\n"
            "0 0 1 0 0\r\n"
            "7 3 0 0 -1\r\n"
            "0 0 0 0 5\r\n"
            "0 4 0 1 3 2\r\n"
            "1 3 3 1 0\r\n"
            "0 1\r\n");
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(1, 0.25, 0.5));
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(0, 1, 0));
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(-1, 0, 3));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(5, 0, 0));
  ASSERT_EQ(m.F.rows(), 3);
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(3, 1, 0));
}

std::string bigEndianPly() {
  std::string out =
      "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  auto put = [&](std::uint32_t bits) {
    for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((bits >> s) & 0xff));
  };
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.5f, -2.f})
    put(std::bit_cast<std::uint32_t>(v));
  out.push_back(3);
  for (std::uint32_t i : {0u, 1u, 2u}) put(i);
  return out;
}

TEST(MeshIo, ReadsBigEndianPly) {
  const fs::path path = scratch("ply_big_endian") / "be.ply";
  writeFile(path, bigEndianPly());
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.V.rows(), 3);
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(0, 0.5, -2));
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
}

TEST(MeshIo, PlyQuadsSplitAlongTheShorterDiagonal) {
  const fs::path path = scratch("ply_quads") / "quad.ply";
  writeFile(path,
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
            "property double z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n3 1 0\n0 1 0\n4 0 1 2 3\n");
  const TriMesh m = readMesh(path.string());
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 2, 3));
}

// Fuzzing regression: an element without properties holds no data, so its count (here 10^18)
// is not looped over; the reader used to hang on it.
TEST(MeshIo, PlyElementWithoutPropertiesIsSkippedWhateverItsCount) {
  const fs::path dir = scratch("ply_empty_element");
  const std::string header =
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element nothing 1000000000000000000\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  writeFile(dir / "ascii.ply", "ply\nformat ascii 1.0\n" + header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  std::string binary = bigEndianPly();
  binary.insert(binary.find("element face"), "element nothing 1000000000000000000\n");
  writeFile(dir / "binary.ply", binary);
  for (const char* name : {"ascii.ply", "binary.ply"}) {
    const TriMesh m = readMesh((dir / name).string());
    EXPECT_EQ(m.V.rows(), 3) << name;
    EXPECT_EQ(m.F.rows(), 1) << name;
  }
}

// --- Errors

TEST(MeshIo, MissingFile) {
  const std::string path = (scratch("missing") / "nothing.obj").string();
  expectError([&] { readMesh(path); }, {path, "not found"});
}

TEST(MeshIo, UnknownExtension) {
  const fs::path dir = scratch("extension");
  writeFile(dir / "mesh.3ds", "solid x\n");
  expectError([&] { readMesh((dir / "mesh.3ds").string()); },
              {"mesh.3ds", "'.3ds'", ".obj, .ply, .off, .stl or .glb"});
  expectError([&] { readMesh((dir / "mesh").string()); }, {"mesh", "no extension"});
  expectError([&] { writeMesh((dir / "out.dxf").string(), awkwardMesh()); }, {"out.dxf", "'.dxf'"});
  EXPECT_FALSE(fs::exists(dir / "out.dxf"));
}

TEST(MeshIo, ObjParseErrorsNameTheLine) {
  const fs::path dir = scratch("obj_errors");
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"v 0 0 0\nv 1 0 0\nv 0 x 0\nf 1 2 3\n", {":3:", "'x'", "number"}},
      {"v 0 0 0\nv 1 0\n", {":2:", "3 coordinates"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", {":4:", "at least 3"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", {":4:", "'0'"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 a\n", {":4:", "'a'"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", {":4:", "more than 3 parts"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/x 2 3\n", {":4:", "texture/normal"}},
      {"v 0 0 0\ncurv 0 1 1 2\n", {":2:", "unknown statement 'curv'"}},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n",
       {":5:", "face index 4 out of range", "3 vertices"}},
      {"v 0 0 0\nv 1 0 0\nf 1 -2 -3\n", {":3:", "face index -3", "2 vertices"}},
      {"v 0 0 0\nv nan 0 0\n", {":2:", "'nan'", "not finite"}},
      {"v 0 0 0\nv 0 0 -inf\n", {":2:", "'-inf'", "not finite"}},
      {"v 0 0 0\nv 0 1e999 0\n", {":2:", "'1e999'"}},
      {"# only vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", {"no faces"}},
      {"", {"no faces"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string path = (dir / ("case" + std::to_string(i) + ".obj")).string();
    writeFile(path, cases[i].text);
    std::vector<std::string> parts = cases[i].parts;
    parts.push_back(path);
    SCOPED_TRACE(path);
    expectError([&] { readMesh(path); }, parts);
  }
}

std::string plyHeader(const std::string& format, int vertices, int faces) {
  return "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
         std::to_string(faces) + "\nproperty list uchar int vertex_indices\nend_header\n";
}

TEST(MeshIo, PlyErrors) {
  const fs::path dir = scratch("ply_errors");
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const std::string tri = "0 0 0\n1 0 0\n0 1 0\n";
  const std::vector<Case> cases = {
      {"plx\n", {":1:", "not a PLY file"}},
      {"ply\nformat ascii 1.0\nelement vertex 3\n", {"end_header"}},
      {"ply\nformat ascii 2.0\nend_header\n", {":2:", "format"}},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
       {":4:", "unknown PLY type 'quad'"}},
      {"ply\nformat ascii 1.0\nproperty float x\nend_header\n", {":3:", "before any element"}},
      {"ply\nformat ascii 1.0\nbogus line\nend_header\n", {":3:", "'bogus'"}},
      {plyHeader("ascii", 3, 1) + tri + "3 0 1 3\n", {":13:", "face index 3 out of range"}},
      {plyHeader("ascii", 3, 1) + tri + "3 0 -1 2\n", {":13:", "face index -1 out of range"}},
      {plyHeader("ascii", 3, 1) + tri + "2 0 1\n", {":13:", "2 corners"}},
      {plyHeader("ascii", 3, 1) + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", {":11:", "not finite"}},
      {plyHeader("ascii", 3, 1) + "0 0 0\n1 y 0\n0 1 0\n3 0 1 2\n", {":11:", "'y'"}},
      {plyHeader("ascii", 3, 1) + tri, {"ends inside element 'face' 0 of 1"}},
      {plyHeader("ascii", 3, 1) + tri + "3 0 1 2\n3 0 1 2\n", {":14:", "data after"}},
      {plyHeader("ascii", 3, 0) + tri, {"no faces"}},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n"
       "0 0\n",
       {"x, y and z"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string path = (dir / ("case" + std::to_string(i) + ".ply")).string();
    writeFile(path, cases[i].text);
    std::vector<std::string> parts = cases[i].parts;
    parts.push_back(path);
    SCOPED_TRACE(path);
    expectError([&] { readMesh(path); }, parts);
  }
}

TEST(MeshIo, BinaryPlyErrors) {
  const fs::path dir = scratch("binary_errors");
  const fs::path good = dir / "good.ply";
  TriMesh m{Points(3, 3), Triangles(1, 3)};
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F << 0, 1, 2;
  writeMesh(good.string(), m);
  const std::string bytes = readFile(good);
  const std::size_t body = bytes.find("end_header\n") + 11;
  ASSERT_EQ(bytes.size(), body + 3 * 24 + 13);

  const fs::path shortVertices = dir / "short_vertices.ply";
  writeFile(shortVertices, bytes.substr(0, body + 50));
  expectError([&] { readMesh(shortVertices.string()); },
              {shortVertices.string(), "truncated binary PLY", "element 'vertex' 2 of 3"});

  const fs::path shortFaces = dir / "short_faces.ply";
  writeFile(shortFaces, bytes.substr(0, bytes.size() - 1));
  expectError([&] { readMesh(shortFaces.string()); },
              {shortFaces.string(), "truncated binary PLY", "element 'face' 0 of 1"});

  const fs::path trailing = dir / "trailing.ply";
  writeFile(trailing, bytes + "xyz");
  expectError([&] { readMesh(trailing.string()); }, {trailing.string(), "3 bytes after"});

  std::string badIndex = bytes;
  badIndex[body + 72 + 1 + 8] = 3;  // third index 2 -> 3 (little endian low byte)
  const fs::path outOfRange = dir / "out_of_range.ply";
  writeFile(outOfRange, badIndex);
  expectError([&] { readMesh(outOfRange.string()); },
              {outOfRange.string(), "element 'face' 0", "face index 3 out of range"});

  std::string nan = bytes;
  const double q = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(nan.data() + body + 8, &q, 8);  // vertex 0, y (host byte order: little on x86)
  const fs::path nanPath = dir / "nan.ply";
  writeFile(nanPath, nan);
  expectError([&] { readMesh(nanPath.string()); },
              {nanPath.string(), "element 'vertex' 0", "coordinate y is not finite"});

  const fs::path hugeList = dir / "huge_list.ply";
  std::string huge = bytes;
  huge[body + 72] = static_cast<char>(255);
  writeFile(hugeList, huge);
  expectError([&] { readMesh(hugeList.string()); },
              {hugeList.string(), "truncated binary PLY", "element 'face' 0 of 1"});
}

// --- Writing

TEST(MeshIo, WriteRejectsInvalidMeshesBeforeWriting) {
  const fs::path dir = scratch("write_invalid");
  TriMesh m{Points::Zero(3, 3), Triangles(1, 3)};
  m.F << 0, 1, 3;
  expectError([&] { writeMesh((dir / "a.obj").string(), m); },
              {"a.obj", "vertex 3", "not written"});
  m.F << 0, 1, 2;
  m.V(1, 1) = std::numeric_limits<double>::infinity();
  expectError([&] { writeMesh((dir / "b.ply").string(), m); },
              {"b.ply", "vertex 1", "not written"});
  const TriMesh noFaces{Points::Zero(3, 3), Triangles(0, 3)};
  expectError([&] { writeMesh((dir / "c.obj").string(), noFaces); }, {"c.obj", "no faces"});
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(MeshIo, FailedWriteKeepsThePreviousFile) {
  const fs::path dir = scratch("atomic");
  for (const char* name : {"keep.obj", "keep.ply"}) {
    const fs::path path = dir / name;
    writeMesh(path.string(), awkwardMesh());
    const std::string before = readFile(path);
    TriMesh broken = awkwardMesh();
    broken.F(7, 1) = -1;
    EXPECT_THROW(writeMesh(path.string(), broken), Error);
    EXPECT_EQ(readFile(path), before);

    // A successful write replaces the file completely.
    writeMesh(path.string(), templateMesh());
    expectIdentical(readMesh(path.string()), templateMesh());
  }
  // Nothing but the two targets is left in the folder: no temporaries.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 2);
}

TEST(MeshIo, WriteIntoAMissingFolderFails) {
  const fs::path path = scratch("no_folder") / "absent" / "mesh.obj";
  expectError([&] { writeMesh(path.string(), awkwardMesh()); },
              {path.string(), "temporary file", "exists and is writable"});
  EXPECT_FALSE(fs::exists(path.parent_path()));
}

TEST(MeshIo, FailedRenameRemovesTheTemporary) {
  const fs::path dir = scratch("rename_fails");
  const fs::path target = dir / "occupied.ply";
  fs::create_directories(target / "child");  // a non-empty folder cannot be replaced by a file
  expectError([&] { writeMesh(target.string(), awkwardMesh()); },
              {target.string(), "cannot replace", "previous file is unchanged"});
  EXPECT_TRUE(fs::is_directory(target / "child"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(MeshIo, ObjTextIsPlainAndExact) {
  const fs::path path = scratch("obj_text") / "tiny.obj";
  TriMesh m{Points(3, 3), Triangles(1, 3)};
  m.V << 0.1, -0.0, 1e-300, 1.0 / 3.0, 2, 3, 4, 5, 6;
  m.F << 2, 0, 1;
  writeMesh(path.string(), m);
  const std::string text = readFile(path);
  EXPECT_NE(text.find("\nv 0.1 -0 1e-300\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nv 0.3333333333333333 2 3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nf 3 1 2\n"), std::string::npos) << text;
}

}  // namespace
