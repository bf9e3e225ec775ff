#include "core/io/template_mesh.h"

#include <gtest/gtest.h>
#include <zip.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/base/error.h"
#include "tests/support/files.h"

namespace {

using panoman::testfiles::expectError;
using panoman::testfiles::writeFile;

namespace fs = std::filesystem;
using panoman::Error;
using panoman::loadTemplate;
using panoman::Points;
using panoman::Triangles;
using panoman::TriMesh;

fs::path scratch() {
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "template_mesh" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::create_directories(dir);
  return dir;
}

// --- An independent reader of the template: libzip for the archive, plain string search and
// --- strtod for the text. It shares no code with core/io/template_mesh.cpp.

std::string daeText() {
  int code = 0;
  zip_t* archive = zip_open(panoman::kTemplatePath, ZIP_RDONLY, &code);
  if (archive == nullptr) return {};
  zip_stat_t st;
  zip_stat_init(&st);
  std::string text;
  if (zip_stat(archive, "human.dae", 0, &st) == 0) {
    text.resize(static_cast<std::size_t>(st.size));
    zip_file_t* file = zip_fopen(archive, "human.dae", 0);
    if (file == nullptr ||
        zip_fread(file, text.data(), st.size) != static_cast<zip_int64_t>(st.size)) {
      text.clear();
    }
    if (file != nullptr) zip_fclose(file);
  }
  zip_discard(archive);
  return text;
}

/// The text between the first `open` after `from` and the next '<'.
std::string textAfter(const std::string& dae, std::size_t from, const std::string& open) {
  const std::size_t at = dae.find(open, from);
  if (at == std::string::npos) return {};
  const std::size_t start = dae.find('>', at) + 1;
  return dae.substr(start, dae.find('<', start) - start);
}

struct FileData {
  std::vector<double> positions;  // the float_array, in file order
  std::vector<int> vcount;
  std::vector<long> p;
  long stride = 0;
  long vertexOffset = -1;
};

const FileData& fileData() {
  static const FileData data = [] {
    FileData d;
    const std::string dae = daeText();
    const std::size_t geometry = dae.find("<geometry id=\"human-baseMesh\"");
    if (geometry == std::string::npos) return d;
    const std::string floats = textAfter(dae, geometry, "id=\"human-base-Position-array\"");
    for (const char* s = floats.c_str();;) {
      char* end = nullptr;
      const double v = std::strtod(s, &end);
      if (end == s) break;
      d.positions.push_back(v);
      s = end;
    }
    const std::size_t polylist = dae.find("<polylist", geometry);
    const std::size_t vcountAt = dae.find("<vcount>", polylist);
    const std::string inputs = dae.substr(polylist, vcountAt - polylist);
    const std::regex input(R"re(<input offset="(\d+)" semantic="(\w+)")re");
    for (std::sregex_iterator it(inputs.begin(), inputs.end(), input), last; it != last; ++it) {
      const long offset = std::stol((*it)[1]);
      d.stride = std::max(d.stride, offset + 1);
      if ((*it)[2] == "VERTEX") d.vertexOffset = offset;
    }
    const std::string vcount = textAfter(dae, polylist, "<vcount>");
    for (const char* s = vcount.c_str();;) {
      char* end = nullptr;
      const long v = std::strtol(s, &end, 10);
      if (end == s) break;
      d.vcount.push_back(static_cast<int>(v));
      s = end;
    }
    const std::string p = textAfter(dae, polylist, "<p>");
    for (const char* s = p.c_str();;) {
      char* end = nullptr;
      const long v = std::strtol(s, &end, 10);
      if (end == s) break;
      d.p.push_back(v);
      s = end;
    }
    return d;
  }();
  return data;
}

const TriMesh& templateMesh() {
  static const TriMesh mesh = loadTemplate();
  return mesh;
}

// --- The template itself

TEST(TemplateMesh, HasTheExpectedCounts) {
  const TriMesh& m = templateMesh();
  EXPECT_EQ(m.V.rows(), 13380);
  EXPECT_EQ(m.F.rows(), 26756);
}

TEST(TemplateMesh, VertexOrderIsTheFilesPositionArray) {
  const FileData& file = fileData();
  const TriMesh& m = templateMesh();
  ASSERT_EQ(file.positions.size(), 40140u);  // the independent reader found the array
  ASSERT_EQ(static_cast<std::size_t>(m.V.size()), file.positions.size());
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(m.V(i, k), file.positions[static_cast<std::size_t>(3 * i + k)])
          << "vertex " << i << " coordinate " << k;
    }
  }
}

TEST(TemplateMesh, TrianglesUseEveryVertex) {
  const TriMesh& m = templateMesh();
  std::vector<bool> used(static_cast<std::size_t>(m.V.rows()), false);
  for (Eigen::Index i = 0; i < m.F.size(); ++i)
    used[static_cast<std::size_t>(m.F.data()[i])] = true;
  EXPECT_EQ(std::count(used.begin(), used.end(), false), 0);
}

TEST(TemplateMesh, IsClosedConsistentlyOrientedGenusZero) {
  const TriMesh& m = templateMesh();
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) ++directed[{m.F(t, k), m.F(t, (k + 1) % 3)}];
  }
  std::set<std::pair<int, int>> undirected;
  for (const auto& [edge, count] : directed) {
    // Each directed edge once and its reverse once: every edge in exactly two triangles, which
    // traverse it in opposite directions (consistent orientation).
    ASSERT_EQ(count, 1) << edge.first << "->" << edge.second;
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u) << edge.first << "-" << edge.second;
    undirected.insert(std::minmax(edge.first, edge.second));
  }
  const auto E = static_cast<long>(undirected.size());
  EXPECT_EQ(E, 40134);
  EXPECT_EQ(m.V.rows() - E + m.F.rows(), 2);
}

TEST(TemplateMesh, IsOrientedOutward) {
  const TriMesh& m = templateMesh();
  double volume = 0.0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  EXPECT_GT(volume, 0.0);
}

TEST(TemplateMesh, IsMirrorSymmetricAboutXZero) {
  const TriMesh& m = templateMesh();
  constexpr double kTol = 1e-5;
  constexpr double kCell = 1e-4;  // > kTol: a match is in the same or a neighbouring cell
  auto cell = [&](double v) { return static_cast<long>(std::floor(v / kCell)); };
  std::map<std::tuple<long, long, long>, std::vector<Eigen::Index>> grid;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    grid[{cell(m.V(i, 0)), cell(m.V(i, 1)), cell(m.V(i, 2))}].push_back(i);
  }
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::RowVector3d mirrored(-m.V(i, 0), m.V(i, 1), m.V(i, 2));
    int matches = 0;
    for (long dx = -1; dx <= 1; ++dx) {
      for (long dy = -1; dy <= 1; ++dy) {
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it =
              grid.find({cell(mirrored(0)) + dx, cell(mirrored(1)) + dy, cell(mirrored(2)) + dz});
          if (it == grid.end()) continue;
          for (Eigen::Index j : it->second) {
            if ((m.V.row(j) - mirrored).cwiseAbs().maxCoeff() <= kTol) ++matches;
          }
        }
      }
    }
    ASSERT_EQ(matches, 1) << "vertex " << i;
  }
}

TEST(TemplateMesh, EveryQuadIsSplitAlongItsShorterDiagonal) {
  const FileData& file = fileData();
  const TriMesh& m = templateMesh();
  ASSERT_EQ(file.vcount.size(), 13378u);
  ASSERT_EQ(file.stride, 3);
  ASSERT_EQ(file.vertexOffset, 0);
  ASSERT_EQ(file.p.size(), file.vcount.size() * 4 * static_cast<std::size_t>(file.stride));
  auto corner = [&](std::size_t quad, std::size_t k) {
    return static_cast<int>(file.p[(4 * quad + k) * static_cast<std::size_t>(file.stride) +
                                   static_cast<std::size_t>(file.vertexOffset)]);
  };
  auto squared = [&](int i, int j) {
    double s = 0.0;
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = file.positions[3 * static_cast<std::size_t>(i) + k] -
                       file.positions[3 * static_cast<std::size_t>(j) + k];
      s += d * d;
    }
    return s;
  };
  for (std::size_t q = 0; q < file.vcount.size(); ++q) {
    ASSERT_EQ(file.vcount[q], 4);
    const int a = corner(q, 0), b = corner(q, 1), c = corner(q, 2), d = corner(q, 3);
    const auto t = static_cast<Eigen::Index>(2 * q);
    const Eigen::RowVector3i first = m.F.row(t), second = m.F.row(t + 1);
    if (std::sqrt(squared(a, c)) <= std::sqrt(squared(b, d))) {
      ASSERT_EQ(first, Eigen::RowVector3i(a, b, c)) << "quad " << q;
      ASSERT_EQ(second, Eigen::RowVector3i(a, c, d)) << "quad " << q;
    } else {
      ASSERT_EQ(first, Eigen::RowVector3i(a, b, d)) << "quad " << q;
      ASSERT_EQ(second, Eigen::RowVector3i(b, c, d)) << "quad " << q;
    }
  }
}

TEST(TemplateMesh, ReadsTheDaeGivenDirectly) {
  const fs::path dae = scratch() / "human.dae";
  writeFile(dae, daeText());
  const TriMesh direct = loadTemplate(dae.string());
  EXPECT_EQ(direct.V, templateMesh().V);
  EXPECT_EQ(direct.F, templateMesh().F);
}

// --- Errors

TEST(TemplateMesh, MissingFileNamesThePackage) {
  const std::string path = (scratch() / "no-such-human.zae").string();
  expectError([&] { loadTemplate(path); },
              {"template not found at " + path,
               "install the Debian package assimp-testmodels (apt-get install assimp-testmodels)"});
}

TEST(TemplateMesh, RejectsACorruptZip) {
  const fs::path path = scratch() / "corrupt.zae";
  writeFile(path, std::string("PK\x03\x04", 4) + std::string(200, '\x7f'));
  expectError([&] { loadTemplate(path.string()); }, {path.string(), "zip"});
}

TEST(TemplateMesh, RejectsATruncatedZip) {
  std::ifstream in(panoman::kTemplatePath, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  const fs::path path = scratch() / "truncated.zae";
  writeFile(path, bytes.substr(0, bytes.size() / 2));
  expectError([&] { loadTemplate(path.string()); }, {path.string()});
}

TEST(TemplateMesh, RejectsAZaeThatIsNotAZip) {
  const fs::path path = scratch() / "text.zae";
  writeFile(path, "hello");
  expectError([&] { loadTemplate(path.string()); }, {path.string(), "not a zip"});
}

TEST(TemplateMesh, RejectsAZipWithoutDae) {
  const fs::path path = scratch() / "nodae.zae";
  fs::remove(path);
  int code = 0;
  zip_t* archive = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &code);
  ASSERT_NE(archive, nullptr);
  static const char kText[] = "not a model";
  zip_source_t* source = zip_source_buffer(archive, kText, sizeof kText - 1, 0);
  ASSERT_GE(zip_file_add(archive, "readme.txt", source, ZIP_FL_OVERWRITE), 0);
  ASSERT_EQ(zip_close(archive), 0);
  expectError([&] { loadTemplate(path.string()); }, {path.string(), "no .dae"});
}

// A small COLLADA file in the template's layout: a unit cube of 6 quads, whose polylist has a
// TEXCOORD input at offset 0 and the VERTEX input at offset 1 (stride 2).
struct Dae {
  std::string geometryId = "human-baseMesh";
  std::string floatCount = "24";
  std::string positions = "0 0 0  1 0 0  1 1 0  0 1 0  0 0 1  1 0 1  1 1 1  0 1 1";
  std::string accessorCount = "8";
  std::string polyCount = "6";
  std::string vcount = "4 4 4 4 4 4";
  std::vector<int> corners = {0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                              2, 3, 7, 6, 0, 4, 7, 3, 1, 2, 6, 5};
  std::string matrix = "1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1";

  std::string text() const {
    std::string p;
    for (int c : corners) p += "0 " + std::to_string(c) + " ";
    return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA version="1.4.1" xmlns="http://www.collada.org/2005/11/COLLADASchema">
  <asset><unit meter="1.0" name="meter"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id=")" +
           geometryId + R"(">
      <mesh>
        <source id="pos">
          <float_array count=")" +
           floatCount + R"(" id="pos-array">)" + positions + R"(</float_array>
          <technique_common>
            <accessor count=")" +
           accessorCount + R"(" source="#pos-array" stride="3">
              <param type="float" name="X"/><param type="float" name="Y"/>
              <param type="float" name="Z"/>
            </accessor>
          </technique_common>
        </source>
        <source id="uv"><float_array count="2" id="uv-array">0 0</float_array></source>
        <vertices id="verts"><input semantic="POSITION" source="#pos"/></vertices>
        <polylist count=")" +
           polyCount + R"(">
          <input offset="0" semantic="TEXCOORD" source="#uv"/>
          <input offset="1" semantic="VERTEX" source="#verts"/>
          <vcount>)" +
           vcount + R"(</vcount>
          <p>)" +
           p +
           R"(</p>
        </polylist>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene">
      <node id="cube"><matrix sid="transform">)" +
           matrix + R"(</matrix><instance_geometry url="#human-baseMesh"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
)";
  }

  std::string write(const std::string& name) const {
    const fs::path path = scratch() / name;
    writeFile(path, text());
    return path.string();
  }
};

TEST(TemplateMesh, ReadsASmallDaeWithItsOwnOffsets) {
  const TriMesh m = loadTemplate(Dae().write("cube.dae"));
  ASSERT_EQ(m.V.rows(), 8);
  ASSERT_EQ(m.F.rows(), 12);
  EXPECT_EQ(m.V.row(6), Eigen::RowVector3d(1, 1, 1));
  // Square faces: equal diagonals, so (a, b, c), (a, c, d).
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 3, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 1));
  EXPECT_EQ(m.F.row(11), Eigen::RowVector3i(1, 6, 5));
}

TEST(TemplateMesh, AppliesANonIdentityNodeMatrix) {
  Dae dae;
  dae.matrix = "2 0 0 10  0 2 0 20  0 0 2 30  0 0 0 1";
  const TriMesh m = loadTemplate(dae.write("moved.dae"));
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(10, 20, 30));
  EXPECT_EQ(m.V.row(6), Eigen::RowVector3d(12, 22, 32));
}

TEST(TemplateMesh, RejectsADaeWithoutTheGeometry) {
  Dae dae;
  dae.geometryId = "something-else";
  const std::string path = dae.write("nogeometry.dae");
  expectError([&] { loadTemplate(path); }, {path, "human-baseMesh"});
}

TEST(TemplateMesh, RejectsMalformedXml) {
  const fs::path path = scratch() / "broken.dae";
  writeFile(path, "<COLLADA><library_geometries><geometry id=\"human-baseMesh\">");
  expectError([&] { loadTemplate(path.string()); }, {path.string(), "XML parse error"});
}

TEST(TemplateMesh, RejectsMismatchedCounts) {
  Dae floats;
  floats.floatCount = "25";
  const std::string a = floats.write("floatcount.dae");
  expectError([&] { loadTemplate(a); }, {a, "count=25"});

  Dae accessor;
  accessor.accessorCount = "9";
  const std::string b = accessor.write("accessorcount.dae");
  expectError([&] { loadTemplate(b); }, {b, "9 positions"});

  Dae polylist;
  polylist.polyCount = "5";
  const std::string c = polylist.write("polycount.dae");
  expectError([&] { loadTemplate(c); }, {c, "count=5"});

  Dae indices;
  indices.vcount = "4 4 4 4 4 3";
  const std::string d = indices.write("pcount.dae");
  expectError([&] { loadTemplate(d); }, {d, "<p> holds 48 indices"});
}

TEST(TemplateMesh, RejectsAnIndexOutOfRange) {
  Dae dae;
  dae.corners[5] = 8;
  const std::string path = dae.write("outofrange.dae");
  expectError([&] { loadTemplate(path); }, {path, "vertex 8 outside [0, 8)"});
}

TEST(TemplateMesh, RejectsANonNumericCoordinate) {
  Dae dae;
  dae.positions.replace(0, 1, "x");
  const std::string path = dae.write("nonnumeric.dae");
  expectError([&] { loadTemplate(path); }, {path, "'x'"});
}

// --- triangulatePolygons

TEST(TriangulatePolygons, SplitsQuadsAlongTheShorterDiagonal) {
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 3, 1, 0, 0, 1, 0;  // |0-2| = sqrt(10) > |1-3| = sqrt(2)
  Triangles F = panoman::triangulatePolygons(V, {{0, 1, 2, 3}});
  ASSERT_EQ(F.rows(), 2);
  EXPECT_EQ(F.row(0), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(F.row(1), Eigen::RowVector3i(1, 2, 3));

  F = panoman::triangulatePolygons(V, {{1, 2, 3, 0}});  // now a-c is the short diagonal
  EXPECT_EQ(F.row(0), Eigen::RowVector3i(1, 2, 3));
  EXPECT_EQ(F.row(1), Eigen::RowVector3i(1, 3, 0));
}

TEST(TriangulatePolygons, PassesTrianglesAndFansLargerPolygons) {
  Points V = Points::Zero(6, 3);
  const Triangles F = panoman::triangulatePolygons(V, {{5, 4, 3}, {0, 1, 2, 3, 4}});
  ASSERT_EQ(F.rows(), 4);
  EXPECT_EQ(F.row(0), Eigen::RowVector3i(5, 4, 3));
  EXPECT_EQ(F.row(1), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(F.row(2), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(F.row(3), Eigen::RowVector3i(0, 3, 4));
}

TEST(TriangulatePolygons, RejectsShortPolygonsAndBadIndices) {
  const Points V = Points::Zero(3, 3);
  expectError([&] { panoman::triangulatePolygons(V, {{0, 1}}); }, {"polygon 0", "at least 3"});
  expectError(
      [&] {
        panoman::triangulatePolygons(V, {{0, 1, 2}, {0, 1, 3}});
      },
      {"polygon 1", "vertex 3"});
}

}  // namespace
