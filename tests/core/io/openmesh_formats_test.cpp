// OFF and STL through OpenMesh (core/io/openmesh_formats.h), as readMesh / parseMesh / writeMesh
// see them: the vertex order kept (OFF) or the corners welded (STL), polygons split by our rule,
// and bad files refused with one line instead of OpenMesh's silent repairs; .om refused.
#include "core/io/openmesh_formats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/base/error.h"
#include "core/io/mesh_io.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"

namespace {

using namespace panoman;
using namespace panoman::testfiles;
namespace fs = std::filesystem;

fs::path scratch() { return freshScratch("openmesh_formats"); }

const TriMesh& templateMesh() {
  static const TriMesh mesh = panoman::loadTemplate();
  return mesh;
}

/// Positions as a float32 format stores them.
Points roundedToFloat(const Points& V) { return V.cast<float>().cast<double>(); }

/// True if `stl` has `m`'s triangles in order, each corner at its position rounded to float32
/// (STL is welded and renumbered, so only the corners' positions can be compared).
void expectSameCorners(const TriMesh& stl, const TriMesh& m) {
  ASSERT_EQ(stl.F.rows(), m.F.rows());
  const Points rounded = roundedToFloat(m.V);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(stl.V.row(stl.F(f, k)), rounded.row(m.F(f, k))) << "triangle " << f;
    }
  }
}

/// A tetrahedron, closed and manifold, with positions no float holds exactly.
TriMesh tetrahedron() {
  TriMesh m{Points(4, 3), panoman::Triangles(4, 3)};
  m.V << 0.1, 0.2, 0.3, 1.0 / 3.0, 0.0, 0.0, 0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 1e-7;
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

/// OFF text with the vertices of the unit square plus one more, and `faces` (0-based corners).
std::string offWith(const std::vector<std::vector<int>>& faces, const std::string& extra = "") {
  std::string s = "OFF\n5 " + std::to_string(faces.size()) + " 0\n";
  s += "0 0 0\n1 0 0\n3 1 0\n0 1 0\n0 0 1\n";
  for (const auto& f : faces) {
    s += std::to_string(f.size());
    for (int v : f) {
      s += ' ';
      s += std::to_string(v);
    }
    s += "\n";
  }
  return s + extra;
}

// --- Round trips: the vertex order is the template's

TEST(OpenMeshFormats, TemplateKeepsItsVertexOrderThroughOff) {
  const fs::path path = scratch() / "t.off";
  const TriMesh& t = templateMesh();
  writeMesh(path.string(), t);
  const TriMesh off = readMesh(path.string());
  EXPECT_EQ(off.F, t.F);  // same triangles with the same corners: the order is kept
  ASSERT_EQ(off.V.rows(), t.V.rows());
  EXPECT_EQ(off.V, roundedToFloat(t.V));  // OFF is written and read as float32, exactly
}

TEST(OpenMeshFormats, TemplateKeepsItsVertexOrderThroughObjAndPly) {
  // OBJ and PLY keep the project's readers and writers (docs/formats.md): bit-exact.
  const fs::path dir = scratch();
  const TriMesh& t = templateMesh();
  for (const char* name : {"t.obj", "t.ply"}) {
    writeMesh((dir / name).string(), t);
    const TriMesh back = readMesh((dir / name).string());
    EXPECT_EQ(back.F, t.F) << name;
    EXPECT_EQ(back.V, t.V) << name;
  }
}

TEST(OpenMeshFormats, StlWeldsTheTemplateIntoTheSameSurface) {
  const fs::path path = scratch() / "t.stl";
  const TriMesh& t = templateMesh();
  writeMesh(path.string(), t);
  const TriMesh stl = readMesh(path.string());
  // Every corner lands on its own position (as float32); equal positions are one vertex.
  expectSameCorners(stl, t);
  const Points rounded = roundedToFloat(t.V);
  std::set<std::array<double, 3>> distinct;
  for (Eigen::Index f = 0; f < t.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto p = rounded.row(t.F(f, k));
      distinct.insert({p(0), p(1), p(2)});
    }
  }
  EXPECT_EQ(static_cast<std::size_t>(stl.V.rows()), distinct.size());
  // Welded vertices are numbered in order of first appearance.
  EXPECT_EQ(stl.F.row(0), Eigen::RowVector3i(0, 1, 2));
}

TEST(OpenMeshFormats, ParseMeshMatchesReadMeshWhateverTheExtensionsCase) {
  const fs::path dir = scratch();
  for (const char* name : {"m.off", "m.stl", "u.OFF", "u.Stl"}) {
    writeMesh((dir / name).string(), tetrahedron());
    const TriMesh a = readMesh((dir / name).string());
    const TriMesh b = parseMesh(readFile(dir / name), name);
    EXPECT_EQ(a.V, b.V) << name;
    EXPECT_EQ(a.F, b.F) << name;
    expectSameCorners(a, tetrahedron());
  }
  EXPECT_EQ(readMesh((dir / "u.OFF").string()).F, tetrahedron().F);
}

// --- Polygons are split by our rule, not OpenMesh's fan

TEST(OpenMeshFormats, OffQuadsSplitAlongTheShorterDiagonal) {
  // Quad 1: |v0-v2| = sqrt(10) > |v1-v3| = sqrt(2), so it is cut along v1-v3, where OpenMesh's
  // fan would cut along v0-v2. Quad 2 is the same shape (moved up by 1 in z) listed from its
  // second corner, so its shorter diagonal starts at its first corner.
  const TriMesh m = parseMesh(
      "OFF\n9 3 0\n0 0 0\n1 0 0\n3 1 0\n0 1 0\n0 0 1\n1 0 1\n3 1 1\n0 1 1\n0 0 2\n"
      "4 0 1 2 3\n4 5 6 7 4\n3 5 4 8\n",
      "quads.off");
  ASSERT_EQ(m.F.rows(), 5);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(5, 6, 7));
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(5, 7, 4));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(5, 4, 8));
}

TEST(OpenMeshFormats, OffBlankLinesAndSpacingAreFreeButCommentsAreRefused) {
  const TriMesh m =
      parseMesh("OFF\r\n\n3\t1 0\n 0 0  0\n1 0 0\n\n0 1 0\n\n3 0 1 2   \n\n", "c.off");
  ASSERT_EQ(m.V.rows(), 3);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));
  // OpenMesh's reader takes a comment for numbers and drops the face after it.
  for (const char* text : {"# by hand\nOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                           "OFF\n3 1 0\n0 0 0\n1 0 0 # x\n0 1 0\n3 0 1 2\n"}) {
    expectError([&] { parseMesh(text, "comment.off"); }, {"comment.off", "comments"});
  }
}

// --- Bad input is refused, where OpenMesh would repair or drop

TEST(OpenMeshFormats, OffErrorsNameTheLine) {
  // A good file (lines 1 to 6) with one line replaced; the error names that line.
  const std::vector<std::string> good = {"OFF", "3 1 0", "0 0 0", "1 0 0", "0 1 0", "3 0 1 2"};
  const std::vector<std::tuple<std::size_t, std::string, std::string>> damages = {
      {1, "COFF", "not a plain OFF"},
      {1, "OFF 3 1 0", "stand alone"},
      {2, "3 1", "counts"},
      {2, "3000000 1 0", "cannot fit"},
      {3, "0 abc 0", "'abc'"},
      {3, "0 0", "exactly 3"},
      {3, "0 nan 0", "not finite"},
      {3, "0 1e39 0", "float32"},
      {6, "3 0 1 3", "out of range"},
      {6, "3 0 -1 2", "out of range"},
      {6, "2 0 1", "at least 3"},
      {6, "3 0 1 2 255 0 0", "colours"},
      {6, "3 0 1", "indices after its count"},
  };
  for (const auto& damage : damages) {
    const std::size_t line = std::get<0>(damage);
    std::string text;
    for (std::size_t k = 0; k < good.size(); ++k) {
      text += (k + 1 == line ? std::get<1>(damage) : good[k]) + "\n";
    }
    const std::string at = ":" + std::to_string(line) + ":";
    expectError([&] { parseMesh(text, "bad.off"); }, {"bad.off", at, std::get<2>(damage)});
  }
  expectError([] { parseMesh("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\n3 0 1 2\n", "e.off"); },
              {"e.off:8:", "after the last face"});
  expectError([] { parseMesh("", "e.off"); }, {"e.off", "empty file"});
  expectError([] { parseMesh("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "e.off"); }, {"no faces"});
  expectError([] { parseMesh("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "e.off"); },
              {"e.off", "ends after 1 of 2 faces"});
}

TEST(OpenMeshFormats, OffFacesOpenMeshWouldDropOrSplitAreRefused) {
  // A face repeating a corner: OpenMesh drops it.
  expectError(
      [] {
        parseMesh(offWith({{0, 1, 2}, {0, 0, 4}}), "repeat.off");
      },
      {"repeat.off", "1 of 2 faces", "repeats a vertex"});
  // A third face on edge 0-1: OpenMesh gives it copies of its corners.
  expectError(
      [] {
        parseMesh(offWith({{0, 1, 3}, {1, 0, 4}, {0, 1, 2}}), "fin.off");
      },
      {"fin.off", "non-manifold", "refused"});
  // Two faces with opposite orientations on one edge: OpenMesh cannot link them.
  expectError(
      [] {
        parseMesh(offWith({{0, 1, 3}, {0, 1, 4}}), "flip.off");
      },
      {"flip.off", "non-manifold", "refused"});
}

TEST(OpenMeshFormats, StlErrors) {
  const std::string facet =
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
      "endfacet\n";
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"", {"not an STL file"}},
      {"solid x\nendsolid x\n", {"no triangles"}},
      {"solid x\n" + facet, {"without 'endsolid'"}},
      {"solid x\nfacet normal 0 0\n", {":2:", "facet normal"}},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n",
       {":6:", "'vertex'"}},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 x 0\n", {":4:", "'x'"}},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 inf 0\n", {":4:", "not finite"}},
      {"solid x\n" + facet + "endsolid x\nsolid y\n", {"after 'endsolid'"}},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 1 0 0\n"
       "endloop\nendfacet\nendsolid x\n",
       {"1 of 1 faces", "repeats a vertex"}},
  };
  for (const Case& c : cases) {
    std::vector<std::string> parts = c.parts;
    parts.push_back("bad.stl");
    expectError([&] { parseMesh(c.text, "bad.stl"); }, parts);
  }
}

TEST(OpenMeshFormats, AsciiStlIsWeldedLikeBinary) {
  const TriMesh t = tetrahedron();
  std::string text = "solid tetrahedron\n";
  char number[32];
  for (Eigen::Index f = 0; f < t.F.rows(); ++f) {
    text += "  facet normal 0 0 0\n    outer loop\n";
    for (int k = 0; k < 3; ++k) {
      text += "      vertex";
      for (int c = 0; c < 3; ++c) {
        std::snprintf(number, sizeof number, " %.9g", t.V(t.F(f, k), c));
        text += number;
      }
      text += "\n";
    }
    text += "    endloop\n  endfacet\n";
  }
  text += "endsolid tetrahedron\n";
  const TriMesh ascii = parseMesh(text, "t.stl");
  EXPECT_EQ(ascii.V.rows(), 4);  // 12 corners, 4 positions
  expectSameCorners(ascii, t);
}

TEST(OpenMeshFormats, StlThreeTrianglesOnAnEdgeAreRefusedAfterWelding) {
  // Written as separate files' worth of corners, welding joins them on edge (0,0,0)-(1,0,0).
  std::string text = "solid fin\n";
  for (const char* apex : {"0 1 0", "0 0 1", "0 -1 1"}) {
    text += std::string("facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex ") +
            apex + "\nendloop\nendfacet\n";
  }
  text += "endsolid fin\n";
  expectError([&] { parseMesh(text, "fin.stl"); }, {"fin.stl", "non-manifold", "refused"});
}

TEST(OpenMeshFormats, BinaryStlMustHaveItsCountsSize) {
  const fs::path path = scratch() / "m.stl";
  writeMesh(path.string(), tetrahedron());
  std::string bytes = readFile(path);
  ASSERT_EQ(bytes.size(), 84u + 50u * 4u);  // the binary layout
  ASSERT_NE(bytes.compare(0, 5, "solid"), 0);
  // One byte short or one too many is neither binary nor ASCII STL.
  expectError([&] { parseMesh(bytes.substr(0, bytes.size() - 1), "cut.stl"); },
              {"cut.stl", "not an STL file"});
  expectError([&] { parseMesh(bytes + "x", "long.stl"); }, {"long.stl", "not an STL file"});
  // A binary header may begin with "solid" too (many exporters write one): the size decides.
  std::string solid = bytes;
  solid.replace(0, 6, "solid ");
  expectSameCorners(parseMesh(solid, "solid.stl"), tetrahedron());
  // A NaN corner.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bytes.data() + 84 + 12 + 4, &nan, 4);
  expectError([&] { parseMesh(bytes, "nan.stl"); }, {"nan.stl", "triangle 0", "NaN"});
}

TEST(OpenMeshFormats, OmIsRefusedWithTheReason) {
  // OpenMesh's OM reader copies the file's connectivity unchecked (a cut file fails an assertion
  // inside OpenMesh), so .om is neither read nor written.
  const fs::path dir = scratch();
  writeFile(dir / "m.om", "OMP\x02");
  expectError([&] { readMesh((dir / "m.om").string()); }, {"m.om", "not read", ".off"});
  expectError([&] { parseMesh("OM", "m.OM"); }, {"m.OM", "not read"});
  expectError([&] { writeMesh((dir / "out.om").string(), tetrahedron()); }, {"out.om", "not read"});
  EXPECT_FALSE(fs::exists(dir / "out.om"));
}

// --- Writing

TEST(OpenMeshFormats, WritersRefuseWhatOpenMeshCannotHoldBeforeWriting) {
  const fs::path dir = scratch();
  TriMesh fin = tetrahedron();
  fin.F.conservativeResize(5, 3);
  fin.F.row(4) << 0, 2, 1;  // a second copy of face 0: edge 0-2 is used three times
  TriMesh degenerate = tetrahedron();
  degenerate.F.row(1) << 0, 0, 3;
  TriMesh far = tetrahedron();
  far.V(2, 1) = 1e39;  // beyond float32
  for (const char* name : {"m.off", "m.stl"}) {
    const std::string path = (dir / name).string();
    expectError([&] { writeMesh(path, fin); }, {path, "not written", "triangle 4", "non-manifold"});
    expectError([&] { writeMesh(path, degenerate); },
                {path, "not written", "triangle 1", "repeats a vertex"});
    expectError([&] { writeMesh(path, far); }, {path, "not written", "vertex 2", "float32"});
    EXPECT_FALSE(fs::exists(dir / name));
  }
}

TEST(OpenMeshFormats, OffIsTextStlIsBinaryAndNothingIsPrinted) {
  const fs::path dir = scratch();
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  writeMesh((dir / "m.off").string(), tetrahedron());
  writeMesh((dir / "m.stl").string(), tetrahedron());
  EXPECT_THROW(parseMesh(offWith({{0, 1, 3}, {0, 1, 4}}), "flip.off"), panoman::Error);
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");  // OpenMesh's own messages are off
  EXPECT_EQ(readFile(dir / "m.off").rfind("OFF\n4 4 ", 0), 0u);
  EXPECT_EQ(readFile(dir / "m.stl").size(), 84u + 50u * 4u);
}

}  // namespace
