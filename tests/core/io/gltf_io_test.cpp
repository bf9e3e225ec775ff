#include "core/io/gltf_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry/vertex_normals.h"
#include "core/io/mesh_io.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"
#include "tests/support/test_meshes.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using panoman::GlbMesh;
using panoman::GlbOptions;
using panoman::Points;
using panoman::readGlb;
using panoman::Triangles;
using panoman::TriMesh;
using panoman::writeGlb;
using panoman::testfiles::expectError;
using panoman::testfiles::readFile;
using panoman::testfiles::writeFile;

/// float32 keeps 24 bits: about 6e-8 relative, so 1e-6 m holds for meshes within a few metres.
constexpr double kFloat32Tolerance_m = 1e-6;

fs::path scratch(const std::string& test) {
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "gltf_io" / test;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// The names in `dir`, to see that a failed write left no temporary behind.
std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::uint32_t uint32At(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t b = 0; b < 4; ++b) {
    v |= std::uint32_t{static_cast<unsigned char>(bytes[at + b])} << (8 * b);
  }
  return v;
}

void putUInt32(std::string& out, std::uint32_t v) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
}

/// A .glb split into its two chunks, read by the test's own code (not tinygltf's), following
/// the layout of the glTF 2.0 specification: a 12-byte header, then (length, type, data) chunks.
struct GlbParts {
  json gltf;
  std::string bin;
};

GlbParts splitGlb(const std::string& bytes) {
  GlbParts parts;
  EXPECT_GE(bytes.size(), 28u);
  if (bytes.size() < 28) return parts;
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  EXPECT_EQ(uint32At(bytes, 4), 2u);
  EXPECT_EQ(uint32At(bytes, 8), bytes.size());
  const std::uint32_t jsonLength = uint32At(bytes, 12);
  EXPECT_EQ(uint32At(bytes, 16), 0x4E4F534Au);  // "JSON"
  EXPECT_EQ(jsonLength % 4, 0u);
  parts.gltf = json::parse(bytes.substr(20, jsonLength));
  const std::size_t binAt = 20 + jsonLength;
  EXPECT_LE(binAt + 8, bytes.size());
  if (binAt + 8 > bytes.size()) return parts;
  const std::uint32_t binLength = uint32At(bytes, binAt);
  EXPECT_EQ(uint32At(bytes, binAt + 4), 0x004E4942u);  // "BIN\0"
  EXPECT_EQ(binLength % 4, 0u);
  EXPECT_EQ(binAt + 8 + binLength, bytes.size());
  parts.bin = bytes.substr(binAt + 8, binLength);
  return parts;
}

std::string joinGlb(const GlbParts& parts) {
  std::string text = parts.gltf.dump();
  while (text.size() % 4 != 0) text += ' ';
  std::string bin = parts.bin;
  while (bin.size() % 4 != 0) bin += '\0';
  std::string out = "glTF";
  putUInt32(out, 2);
  putUInt32(out, static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  putUInt32(out, static_cast<std::uint32_t>(text.size()));
  putUInt32(out, 0x4E4F534Au);
  out += text;
  putUInt32(out, static_cast<std::uint32_t>(bin.size()));
  putUInt32(out, 0x004E4942u);
  out += bin;
  return out;
}

/// Per-axis min and max of P rounded to float32, as glTF's accessor.min / max must be.
std::pair<std::vector<double>, std::vector<double>> float32Bounds(const Points& P) {
  std::vector<double> lo(3, std::numeric_limits<double>::infinity());
  std::vector<double> hi(3, -std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const double v = static_cast<float>(P(i, k));
      lo[static_cast<std::size_t>(k)] = std::min(lo[static_cast<std::size_t>(k)], v);
      hi[static_cast<std::size_t>(k)] = std::max(hi[static_cast<std::size_t>(k)], v);
    }
  }
  return {lo, hi};
}

double maxDistance(const Points& a, const Points& b) { return (a - b).rowwise().norm().maxCoeff(); }

/// The two morph targets the tests write: a uniform growth and a smooth random bulge.
GlbOptions twoTargets(const Points& V) {
  GlbOptions options;
  options.morphTargets.emplace_back("grow", Points(V * 1.1));
  options.morphTargets.emplace_back("bulge", panoman::testmesh::smoothNoise(V, 0.05, 7));
  return options;
}

/// Checks what readGlb returned against what was written: positions within float32 precision,
/// the triangles exactly, unit normals that match vertexNormals.
void expectRoundTrip(const TriMesh& written, const GlbMesh& read) {
  ASSERT_EQ(read.V.rows(), written.V.rows());
  EXPECT_LE(maxDistance(read.V, written.V), kFloat32Tolerance_m);
  EXPECT_EQ(read.F, written.F);
  ASSERT_EQ(read.normals.rows(), written.V.rows());
  EXPECT_LE((read.normals.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-6);
  EXPECT_LE(maxDistance(read.normals, panoman::vertexNormals(written.V, written.F)), 1e-6);
}

// --- Round trips

TEST(GlbIo, RoundTripOfAClosedMeshWithOutwardNormals) {
  const fs::path path = scratch("icosphere") / "sphere.glb";
  TriMesh mesh = panoman::testmesh::limb(2);
  mesh.V.rowwise() += Eigen::RowVector3d(0.3, 1.2, -0.4);  // off the origin: outward is not +V
  writeGlb(path.string(), mesh.V, mesh.F);
  const GlbMesh read = readGlb(path.string());
  expectRoundTrip(mesh, read);
  EXPECT_TRUE(read.targets.empty());
  EXPECT_TRUE(read.targetNames.empty());
  const Eigen::RowVector3d centroid = mesh.V.colwise().mean();
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    EXPECT_GT(read.normals.row(i).dot(mesh.V.row(i) - centroid), 0.0) << "vertex " << i;
  }
}

TEST(GlbIo, RoundTripOfTheTemplate) {
  const TriMesh mesh = panoman::loadTemplate(panoman::kTemplatePath);
  const fs::path path = scratch("template") / "template.glb";
  writeGlb(path.string(), mesh.V, mesh.F);
  expectRoundTrip(mesh, readGlb(path.string()));
}

TEST(GlbIo, MorphTargetsRoundTrip) {
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  const GlbOptions options = twoTargets(mesh.V);
  const fs::path path = scratch("morph") / "morph.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const GlbMesh read = readGlb(path.string());
  expectRoundTrip(mesh, read);
  ASSERT_EQ(read.targets.size(), options.morphTargets.size());
  ASSERT_EQ(read.targetNames.size(), options.morphTargets.size());
  for (std::size_t k = 0; k < options.morphTargets.size(); ++k) {
    EXPECT_EQ(read.targetNames[k], options.morphTargets[k].first);
    ASSERT_EQ(read.targets[k].rows(), mesh.V.rows());
    EXPECT_LE(maxDistance(read.targets[k], options.morphTargets[k].second), kFloat32Tolerance_m);
  }
}

TEST(GlbIo, MorphTargetsOfTheTemplateRoundTrip) {
  const TriMesh mesh = panoman::loadTemplate(panoman::kTemplatePath);
  const GlbOptions options = twoTargets(mesh.V);
  const fs::path path = scratch("template_morph") / "template.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const GlbMesh read = readGlb(path.string());
  ASSERT_EQ(read.targets.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_LE(maxDistance(read.targets[k], options.morphTargets[k].second), kFloat32Tolerance_m);
  }
}

TEST(GlbIo, MeshIoReadsAndWritesGlb) {
  const TriMesh mesh = panoman::testmesh::icosphere(1);
  const fs::path path = scratch("mesh_io") / "Sphere.GLB";
  panoman::writeMesh(path.string(), mesh);
  const GlbMesh glb = readGlb(path.string());
  expectRoundTrip(mesh, glb);
  const TriMesh read = panoman::readMesh(path.string());
  EXPECT_EQ(read.V, glb.V);
  EXPECT_EQ(read.F, mesh.F);
}

// --- The file itself, read without tinygltf

TEST(GlbIo, FileFollowsTheGlbLayout) {
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  const GlbOptions options = twoTargets(mesh.V);
  const fs::path path = scratch("layout") / "layout.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const GlbParts parts = splitGlb(readFile(path));
  const json& g = parts.gltf;

  EXPECT_EQ(g["asset"]["version"], "2.0");
  EXPECT_EQ(g["asset"]["generator"], "PanoMan Studio");
  ASSERT_EQ(g["scene"], 0);
  ASSERT_EQ(g["scenes"].size(), 1u);
  EXPECT_EQ(g["scenes"][0]["nodes"], json::array({0}));
  ASSERT_EQ(g["nodes"].size(), 1u);
  EXPECT_EQ(g["nodes"][0]["mesh"], 0);
  ASSERT_EQ(g["meshes"].size(), 1u);
  const json& m = g["meshes"][0];
  ASSERT_EQ(m["primitives"].size(), 1u);
  const json& p = m["primitives"][0];
  EXPECT_EQ(p.value("mode", 4), 4);

  ASSERT_EQ(g["buffers"].size(), 1u);
  EXPECT_FALSE(g["buffers"][0].contains("uri"));  // the GLB's own BIN chunk
  const std::size_t bufferLength = g["buffers"][0]["byteLength"];
  EXPECT_EQ(bufferLength % 4, 0u);
  EXPECT_LE(bufferLength, parts.bin.size());

  const json& accessors = g["accessors"];
  const json& views = g["bufferViews"];
  for (const json& view : views) {
    EXPECT_EQ(view["buffer"], 0);
    const std::size_t offset = view.value("byteOffset", std::size_t{0}),
                      length = view["byteLength"];
    EXPECT_EQ(offset % 4, 0u);
    EXPECT_LE(offset + length, bufferLength);
    EXPECT_FALSE(view.contains("byteStride")) << view.dump();
  }

  // A float32 VEC3 attribute of P: its view targets ARRAY_BUFFER, min / max are P's in float32.
  auto expectVec3 = [&](int index, const Points& P, const std::string& what) {
    const json& a = accessors.at(static_cast<std::size_t>(index));
    EXPECT_EQ(a["componentType"], 5126) << what;
    EXPECT_EQ(a["type"], "VEC3") << what;
    EXPECT_EQ(a["count"], P.rows()) << what;
    EXPECT_EQ(views.at(a["bufferView"].get<std::size_t>())["target"], 34962) << what;
    const auto [lo, hi] = float32Bounds(P);
    EXPECT_EQ(a["min"].get<std::vector<double>>(), lo) << what;
    EXPECT_EQ(a["max"].get<std::vector<double>>(), hi) << what;
  };
  expectVec3(p["attributes"]["POSITION"], mesh.V, "POSITION");
  expectVec3(p["attributes"]["NORMAL"], panoman::vertexNormals(mesh.V, mesh.F), "NORMAL");

  const json& indices = accessors.at(p["indices"].get<std::size_t>());
  EXPECT_EQ(indices["componentType"], 5125);
  EXPECT_EQ(indices["type"], "SCALAR");
  EXPECT_EQ(indices["count"], 3 * mesh.F.rows());
  EXPECT_EQ(views.at(indices["bufferView"].get<std::size_t>())["target"], 34963);

  ASSERT_EQ(p["targets"].size(), options.morphTargets.size());
  std::vector<std::string> names;
  for (std::size_t k = 0; k < options.morphTargets.size(); ++k) {
    const json& target = p["targets"][k];
    EXPECT_EQ(target.size(), 1u) << target.dump();
    expectVec3(target["POSITION"], options.morphTargets[k].second - mesh.V, "target");
    names.push_back(options.morphTargets[k].first);
  }
  EXPECT_EQ(m["weights"], json(std::vector<double>(options.morphTargets.size(), 0.0)));
  EXPECT_EQ(m["extras"]["targetNames"], json(names));
}

TEST(GlbIo, VertexInNoTriangleGetsNormalUnitZ) {
  TriMesh mesh = panoman::testmesh::icosphere(0);
  mesh.V.conservativeResize(mesh.V.rows() + 1, 3);
  mesh.V.row(mesh.V.rows() - 1) << 5.0, 5.0, 5.0;  // used by no triangle
  const fs::path path = scratch("lonely") / "lonely.glb";
  writeGlb(path.string(), mesh.V, mesh.F);
  const GlbMesh read = readGlb(path.string());
  EXPECT_EQ(read.normals.row(mesh.V.rows() - 1), Eigen::RowVector3d(0.0, 0.0, 1.0));
}

// --- Other files readGlb accepts

/// The index accessor of `parts` re-encoded with `componentType` (5121 or 5123) in place.
void narrowIndices(GlbParts& parts, int componentType, std::size_t bytesPerIndex) {
  json& a = parts.gltf["accessors"][parts.gltf["meshes"][0]["primitives"][0]["indices"].get<int>()];
  json& view = parts.gltf["bufferViews"][a["bufferView"].get<int>()];
  const std::size_t offset = view.value("byteOffset", std::size_t{0}), count = a["count"];
  std::string narrowed;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t v = uint32At(parts.bin, offset + 4 * i);
    for (std::size_t b = 0; b < bytesPerIndex; ++b)
      narrowed.push_back(static_cast<char>(v >> (8 * b)));
  }
  parts.bin.replace(offset, narrowed.size(), narrowed);
  view["byteLength"] = narrowed.size();
  a["componentType"] = componentType;
}

TEST(GlbIo, ReadsByteAndShortIndices) {
  const TriMesh mesh = panoman::testmesh::icosphere(1);  // 42 vertices: fit in a byte
  ASSERT_LT(mesh.V.rows(), 256);
  const fs::path dir = scratch("narrow");
  writeGlb((dir / "wide.glb").string(), mesh.V, mesh.F);
  const std::string wide = readFile(dir / "wide.glb");
  for (const auto& [type, size] : {std::pair{5121, 1u}, std::pair{5123, 2u}}) {
    GlbParts parts = splitGlb(wide);
    narrowIndices(parts, type, size);
    const fs::path path = dir / ("narrow" + std::to_string(type) + ".glb");
    writeFile(path, joinGlb(parts));
    EXPECT_EQ(readGlb(path.string()).F, mesh.F) << type;
  }
}

TEST(GlbIo, ReadsATriangleListWithoutIndices) {
  TriMesh soup;  // two triangles, each with its own three vertices
  soup.V.resize(6, 3);
  soup.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 3, 0, 0, 2, 1, 0;
  soup.F.resize(2, 3);
  soup.F << 0, 1, 2, 3, 4, 5;
  const fs::path dir = scratch("soup");
  writeGlb((dir / "indexed.glb").string(), soup.V, soup.F);
  GlbParts parts = splitGlb(readFile(dir / "indexed.glb"));
  parts.gltf["meshes"][0]["primitives"][0].erase("indices");
  writeFile(dir / "soup.glb", joinGlb(parts));
  EXPECT_EQ(readGlb((dir / "soup.glb").string()).F, soup.F);
}

// --- Bad input to writeGlb: an Error naming the file, and nothing written

TEST(GlbIo, BadMeshesAreNotWritten) {
  const TriMesh good = panoman::testmesh::icosphere(1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    std::string name;
    std::function<void(Points&, Triangles&, GlbOptions&)> spoil;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"nan", [&](Points& V, Triangles&, GlbOptions&) { V(7, 1) = nan; }, {"vertex 7", "NaN"}},
      {"inf", [&](Points& V, Triangles&, GlbOptions&) { V(3, 2) = -inf; }, {"vertex 3"}},
      {"huge", [](Points& V, Triangles&, GlbOptions&) { V(5, 0) = 1e39; }, {"vertex 5", "float32"}},
      {"index",
       [](Points& V, Triangles& F, GlbOptions&) { F(4, 1) = static_cast<int>(V.rows()); },
       {"triangle 4", "outside"}},
      {"negative", [](Points&, Triangles& F, GlbOptions&) { F(0, 2) = -1; }, {"triangle 0"}},
      {"no_faces", [](Points&, Triangles& F, GlbOptions&) { F.resize(0, 3); }, {"no faces"}},
      {"empty",
       [](Points& V, Triangles& F, GlbOptions&) {
         V.resize(0, 3);
         F.resize(0, 3);
       },
       {"no faces"}},
      {"target_rows",
       [](Points& V, Triangles&, GlbOptions& o) {
         o.morphTargets.emplace_back("short", Points(V.topRows(V.rows() - 1)));
       },
       {"'short'", "vertices"}},
      {"target_nan",
       [&](Points& V, Triangles&, GlbOptions& o) {
         o.morphTargets.emplace_back("ok", V);
         o.morphTargets.emplace_back("bad", V);
         o.morphTargets.back().second(9, 0) = nan;
       },
       {"morph target 1 'bad'", "vertex 9"}},
      {"target_far",
       [](Points& V, Triangles&, GlbOptions& o) {
         V(2, 1) = -3e38;
         o.morphTargets.emplace_back("far", V);
         o.morphTargets.back().second(2, 1) = 3e38;  // fits float32, its displacement does not
       },
       {"'far'", "displacement", "vertex 2"}},
      {"target_name",
       [](Points& V, Triangles&, GlbOptions& o) { o.morphTargets.emplace_back("bad\xff", V); },
       {"UTF-8"}},
  };
  const fs::path dir = scratch("bad_write");
  const fs::path existing = dir / "existing.glb";
  writeGlb(existing.string(), good.V, good.F);
  const std::string before = readFile(existing);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Points V = good.V;
    Triangles F = good.F;
    GlbOptions options;
    c.spoil(V, F, options);
    const fs::path fresh = dir / (c.name + ".glb");
    std::vector<std::string> parts = c.parts;
    parts.push_back(fresh.string());
    parts.push_back("not written");
    expectError([&] { writeGlb(fresh.string(), V, F, options); }, parts);
    EXPECT_FALSE(fs::exists(fresh));
    expectError([&] { writeGlb(existing.string(), V, F, options); }, {existing.string()});
    EXPECT_EQ(readFile(existing), before);
    EXPECT_EQ(entries(dir), std::vector<std::string>{"existing.glb"});
  }
}

TEST(GlbIo, UnwritableFolderIsAnError) {
  const TriMesh mesh = panoman::testmesh::icosphere(0);
  const std::string path = (scratch("no_folder") / "missing" / "out.glb").string();
  expectError([&] { writeGlb(path, mesh.V, mesh.F); }, {path, "not written"});
}

// --- Bad files for readGlb

TEST(GlbIo, MissingFileOrFolderIsAnError) {
  const fs::path dir = scratch("missing");
  const std::string path = (dir / "nothing.glb").string();
  expectError([&] { readGlb(path); }, {path, "not found"});
  fs::create_directories(dir / "folder.glb");
  expectError([&] { readGlb((dir / "folder.glb").string()); }, {"folder.glb", "regular file"});
}

TEST(GlbIo, FilesThatAreNotGlbAreRejected) {
  const fs::path dir = scratch("not_glb");
  const TriMesh mesh = panoman::testmesh::icosphere(0);
  panoman::writeMesh((dir / "mesh.obj").string(), mesh);
  fs::copy_file(dir / "mesh.obj", dir / "obj.glb");
  writeFile(dir / "empty.glb", "");
  writeFile(dir / "text.glb", R"({"asset": {"version": "2.0"}})");
  for (const char* name : {"obj.glb", "text.glb"}) {
    const std::string path = (dir / name).string();
    expectError([&] { readGlb(path); }, {path, "not a valid binary glTF"});
    expectError([&] { panoman::readMesh(path); }, {path});
  }
  const std::string empty = (dir / "empty.glb").string();
  expectError([&] { readGlb(empty); }, {empty, "empty"});
}

TEST(GlbIo, TruncatedFilesAreRejected) {
  const TriMesh mesh = panoman::testmesh::icosphere(1);
  const fs::path dir = scratch("truncated");
  writeGlb((dir / "whole.glb").string(), mesh.V, mesh.F);
  const std::string whole = readFile(dir / "whole.glb");
  for (const std::size_t keep : {std::size_t{4}, std::size_t{12}, std::size_t{30}, whole.size() / 2,
                                 whole.size() - 8, whole.size() - 1}) {
    SCOPED_TRACE(keep);
    const fs::path path = dir / ("cut" + std::to_string(keep) + ".glb");
    writeFile(path, whole.substr(0, keep));
    expectError([&] { readGlb(path.string()); }, {path.string()});
  }
}

TEST(GlbIo, UnsupportedContentIsRejected) {
  const TriMesh mesh = panoman::testmesh::icosphere(1);
  const fs::path dir = scratch("unsupported");
  writeGlb((dir / "good.glb").string(), mesh.V, mesh.F);
  const std::string good = readFile(dir / "good.glb");
  struct Case {
    std::string name;
    std::function<void(GlbParts&)> spoil;
    std::vector<std::string> parts;
  };
  auto primitive = [](GlbParts& p) -> json& { return p.gltf["meshes"][0]["primitives"][0]; };
  auto accessor = [&](GlbParts& p, const char* attribute) -> json& {
    return p.gltf["accessors"][primitive(p)["attributes"][attribute].get<int>()];
  };
  const std::vector<Case> cases = {
      {"no_mesh",
       [](GlbParts& p) {
         p.gltf.erase("meshes");
         p.gltf["nodes"][0].erase("mesh");
       },
       {"no mesh"}},
      {"two_meshes",
       [](GlbParts& p) {
         const json copy = p.gltf["meshes"][0];
         p.gltf["meshes"].push_back(copy);
       },
       {"2 meshes"}},
      {"two_primitives",
       [&](GlbParts& p) {
         const json copy = primitive(p);
         p.gltf["meshes"][0]["primitives"].push_back(copy);
       },
       {"2 primitives"}},
      {"points", [&](GlbParts& p) { primitive(p)["mode"] = 0; }, {"mode 0", "triangles"}},
      {"strip", [&](GlbParts& p) { primitive(p)["mode"] = 5; }, {"mode 5"}},
      {"no_position",
       [&](GlbParts& p) { primitive(p)["attributes"].erase("POSITION"); },
       {"no POSITION"}},
      {"double_position",
       [&](GlbParts& p) { accessor(p, "POSITION")["componentType"] = 5130; },
       {"POSITION", "component type"}},
      {"vec2_position",
       [&](GlbParts& p) { accessor(p, "POSITION")["type"] = "VEC2"; },
       {"POSITION", "element type"}},
      {"past_the_end",
       [&](GlbParts& p) { accessor(p, "POSITION")["count"] = 10 * mesh.V.rows(); },
       {"POSITION", "past the end"}},
      {"normal_count",
       [&](GlbParts& p) { accessor(p, "NORMAL")["count"] = mesh.V.rows() - 1; },
       {"NORMAL", "elements"}},
      {"index_out_of_range",
       [&](GlbParts& p) {
         const json& a = p.gltf["accessors"][primitive(p)["indices"].get<int>()];
         const std::size_t at =
             p.gltf["bufferViews"][a["bufferView"].get<int>()].value("byteOffset", std::size_t{0}) +
             4 * 5;
         p.bin.replace(at, 4, std::string("\x00\x10\x00\x00", 4));  // index 4096
       },
       {"triangle 1", "4096", "outside"}},
      {"index_count",
       [&](GlbParts& p) {
         p.gltf["accessors"][primitive(p)["indices"].get<int>()]["count"] = 3 * mesh.F.rows() - 1;
       },
       {"not a multiple of 3"}},
      {"nan_position",
       [&](GlbParts& p) {
         const std::size_t at =
             p.gltf["bufferViews"][accessor(p, "POSITION")["bufferView"].get<int>()].value(
                 "byteOffset", std::size_t{0});
         p.bin.replace(at + 12 * 3, 4, std::string("\x00\x00\xc0\x7f", 4));  // float32 NaN
       },
       {"vertex 3", "NaN"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    GlbParts parts = splitGlb(good);
    c.spoil(parts);
    const fs::path path = dir / (c.name + ".glb");
    writeFile(path, joinGlb(parts));
    std::vector<std::string> expected = c.parts;
    expected.push_back(path.string());
    expectError([&] { readGlb(path.string()); }, expected);
  }
}

}  // namespace

TEST(Glb, ABinChunkLongerThanTheFileIsRejectedBeforeTinygltfReadsIt) {
  // tinygltf 2.8 compares a BIN chunk's length with the file without the chunk's 8-byte header,
  // so a length 4 or 8 bytes too long read past the end of the buffer (tests/fuzz/glb_fuzz).
  const fs::path dir = panoman::testfiles::freshScratch("gltf_io");
  const panoman::TriMesh mesh = panoman::testmesh::icosphere(0);
  const fs::path good = dir / "good.glb";
  panoman::writeGlb(good.string(), mesh.V, mesh.F);
  const std::string bytes = panoman::testfiles::readFile(good);
  auto u32 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at])) |
           static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 1])) << 8 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 2])) << 16 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 3])) << 24;
  };
  const std::size_t binHeader = 20 + u32(12);
  ASSERT_LT(binHeader + 8, bytes.size());
  for (const std::uint32_t extra : {4U, 8U}) {
    std::string bad = bytes;
    const std::uint32_t claimed = u32(binHeader) + extra;
    for (int b = 0; b < 4; ++b)
      bad[binHeader + static_cast<std::size_t>(b)] = static_cast<char>((claimed >> (8 * b)) & 0xFF);
    const fs::path path = dir / ("long-bin-" + std::to_string(extra) + ".glb");
    panoman::testfiles::writeFile(path, bad);
    panoman::testfiles::expectError([&] { (void)panoman::readGlb(path.string()); },
                                    {path.string(), "BIN chunk", std::to_string(claimed)});
  }
}

// --- UVs, the vertex map, the material and parts

namespace {

/// Per-corner UVs of `mesh` with a seam: the UV of a vertex depends on whether the triangle's
/// centroid is at x > 0, so the vertices of triangles straddling x = 0 get two UVs.
panoman::UvCorners seamUvs(const TriMesh& mesh) {
  panoman::UvCorners uv;
  const auto nv = mesh.V.rows();
  uv.uv.resize(2 * nv, 2);
  for (Eigen::Index v = 0; v < nv; ++v) {
    uv.uv.row(v) << 0.25 + 0.2 * mesh.V(v, 1), 0.5 + 0.2 * mesh.V(v, 2);
    uv.uv.row(nv + v) << 0.75 + 0.2 * mesh.V(v, 1), 0.5 + 0.2 * mesh.V(v, 2);
  }
  uv.corner.resize(mesh.F.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    double cx = 0;
    for (int k = 0; k < 3; ++k) cx += mesh.V(mesh.F(f, k), 0);
    for (int k = 0; k < 3; ++k) uv.corner(f, k) = mesh.F(f, k) + (cx > 0 ? static_cast<int>(nv) : 0);
  }
  return uv;
}

}  // namespace

TEST(GlbIo, UvsSplitTheSeamsAndTheVertexMapWeldsThemBack) {
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  GlbOptions options = twoTargets(mesh.V);
  options.uv = seamUvs(mesh);
  const fs::path path = scratch("uv") / "uv.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const GlbMesh g = readGlb(path.string());
  ASSERT_EQ(g.templateVertex.size(), static_cast<std::size_t>(g.V.rows()));
  ASSERT_EQ(g.uv.rows(), g.V.rows());
  EXPECT_GT(g.V.rows(), mesh.V.rows()) << "the seam split some vertices";
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
    const int t = g.templateVertex[static_cast<std::size_t>(i)];
    ASSERT_GE(t, 0);
    ASSERT_LT(t, mesh.V.rows());
    if (i < mesh.V.rows()) {
      EXPECT_EQ(t, i) << "the first #V vertices are the mesh's own";
    }
    EXPECT_LE((g.V.row(i) - mesh.V.row(t)).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LE((g.normals.row(i) - g.normals.row(t)).norm(), 1e-6) << "seams do not show in the normals";
    for (std::size_t k = 0; k < g.targets.size(); ++k)
      EXPECT_LE((g.targets[k].row(i) - options.morphTargets[k].second.row(t)).cwiseAbs().maxCoeff(), 1e-5);
  }
  // Each corner has the UV it was given (v up, as written: the file's is 1 - v).
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      EXPECT_LE((g.uv.row(g.F(f, k)) - options.uv.uv.row(options.uv.corner(f, k))).norm(), 1e-6);
  const TriMesh welded = panoman::weldByTemplateVertex(g, path.string());
  EXPECT_EQ(welded.F, mesh.F);
  EXPECT_LE((welded.V - mesh.V).cwiseAbs().maxCoeff(), 1e-6);
  // A plain file has no map to weld by.
  const fs::path plain = scratch("uv") / "plain.glb";
  writeGlb(plain.string(), mesh.V, mesh.F);
  expectError([&] { panoman::weldByTemplateVertex(readGlb(plain.string()), plain.string()); },
              {"plain.glb", "templateVertex"});
}

TEST(GlbIo, TheBodyHasAMaterialAndPartsAreTheirOwnMeshes) {
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  TriMesh small = panoman::testmesh::icosphere(1);
  small.V *= 0.1;
  GlbOptions options;
  options.uv = seamUvs(mesh);
  panoman::GlbPart part;
  part.name = "eyes";
  part.V = small.V;
  part.F = small.F;
  part.uv = seamUvs(small);
  part.material.name = "eye";
  options.parts.push_back(part);
  const fs::path path = scratch("parts") / "parts.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const GlbParts file = splitGlb(readFile(path));
  const json& g = file.gltf;
  ASSERT_EQ(g["meshes"].size(), 2u);
  ASSERT_EQ(g["nodes"].size(), 2u);
  EXPECT_EQ(g["scenes"][0]["nodes"], json::array({0, 1}));
  EXPECT_EQ(g["meshes"][0]["name"], "body");
  EXPECT_EQ(g["meshes"][1]["name"], "eyes");
  ASSERT_EQ(g["materials"].size(), 2u);
  for (int m = 0; m < 2; ++m) {
    const json& p = g["meshes"][m]["primitives"][0];
    EXPECT_TRUE(p["attributes"].contains("TEXCOORD_0"));
    const json& mat = g["materials"][p["material"].get<std::size_t>()];
    const json& pbr = mat["pbrMetallicRoughness"];
    ASSERT_EQ(pbr["baseColorFactor"].size(), 4u);
    for (const json& c : pbr["baseColorFactor"]) {
      EXPECT_GE(c.get<double>(), 0.0);
      EXPECT_LE(c.get<double>(), 1.0);
    }
    EXPECT_GE(pbr.value("roughnessFactor", 1.0), 0.0);
    EXPECT_LE(pbr.value("roughnessFactor", 1.0), 1.0);
  }
  const json& skin = g["materials"][g["meshes"][0]["primitives"][0]["material"].get<std::size_t>()];
  EXPECT_EQ(skin["name"], "skin");
  EXPECT_NE(skin["pbrMetallicRoughness"]["baseColorFactor"], json::array({1.0, 1.0, 1.0, 1.0}))
      << "not glTF's default white-grey";
  // readGlb reads the body, not the part.
  const GlbMesh read = readGlb(path.string());
  EXPECT_EQ(panoman::weldByTemplateVertex(read, path.string()).F, mesh.F);
  // A part may not take the body's name; bad UVs are refused before anything is written.
  GlbOptions clash = options;
  clash.parts[0].name = "body";
  const fs::path bad = scratch("parts") / "bad.glb";
  expectError([&] { writeGlb(bad.string(), mesh.V, mesh.F, clash); }, {"bad.glb", "'body'"});
  GlbOptions shortUv = options;
  shortUv.uv.corner.conservativeResize(mesh.F.rows() - 1, 3);
  expectError([&] { writeGlb(bad.string(), mesh.V, mesh.F, shortUv); }, {"bad.glb", "UV corners"});
  GlbOptions outside = options;
  outside.uv.corner(0, 0) = static_cast<int>(outside.uv.uv.rows());
  expectError([&] { writeGlb(bad.string(), mesh.V, mesh.F, outside); }, {"bad.glb", "outside"});
  GlbOptions untextured = options;
  untextured.parts[0].uv = {};
  untextured.parts[0].material.texturePng = "\x89PNG\r\n\x1a\n";
  expectError([&] { writeGlb(bad.string(), mesh.V, mesh.F, untextured); }, {"bad.glb", "no UVs"});
  EXPECT_FALSE(fs::exists(bad));
}

TEST(GlbIo, PartTransformsAndKeysAreChecked) {
  const TriMesh mesh = panoman::testmesh::icosphere(1);
  TriMesh small = panoman::testmesh::icosphere(0);
  small.V *= 0.1;
  GlbOptions good;
  panoman::GlbPart part;
  part.name = "ball";
  part.V = small.V;
  part.F = small.F;
  part.translation = Eigen::Vector3d(0, 1, 0);
  part.childOfBody = true;
  good.parts.push_back(part);
  panoman::GlbAnimation a;
  a.times_s = {0, 1};
  panoman::GlbNodeKeys keys;
  keys.translation = Points::Zero(2, 3);
  keys.rotation.assign(2, Eigen::Quaterniond::Identity());
  keys.scale = {1, 2};
  a.partKeys = {keys};
  good.animation = a;
  const fs::path dir = scratch("part_keys");
  writeGlb((dir / "good.glb").string(), mesh.V, mesh.F, good);
  const json g = splitGlb(readFile(dir / "good.glb")).gltf;
  EXPECT_EQ(g["nodes"][1]["translation"], json::array({0.0, 1.0, 0.0}));
  EXPECT_FALSE(g["nodes"][1].contains("rotation")) << "the identity is glTF's default";
  EXPECT_EQ(g["nodes"][0]["children"], json::array({1}));

  struct Case {
    std::string name;
    std::function<void(GlbOptions&)> spoil;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"scale", [](GlbOptions& o) { o.parts[0].scale = 0; }, {"'ball'", "scale"}},
      {"rotation",
       [](GlbOptions& o) { o.parts[0].rotation = Eigen::Quaterniond(2, 0, 0, 0); },
       {"'ball'", "unit quaternion"}},
      {"translation",
       [](GlbOptions& o) { o.parts[0].translation.x() = std::numeric_limits<double>::quiet_NaN(); },
       {"'ball'", "translation"}},
      {"key_parts",
       [](GlbOptions& o) { o.animation->partKeys.push_back({}); },
       {"keys for 2 parts", "has 1"}},
      {"key_count",
       [](GlbOptions& o) { o.animation->partKeys[0].scale.push_back(1); },
       {"'ball'", "number of keys"}},
      {"key_scale",
       [](GlbOptions& o) { o.animation->partKeys[0].scale[1] = -1; },
       {"'ball'", "scale"}},
      {"key_rotation",
       [](GlbOptions& o) { o.animation->partKeys[0].rotation[0] = Eigen::Quaterniond(0, 0, 0, 0); },
       {"'ball'", "unit quaternion"}},
      {"skinned_child",
       [](GlbOptions& o) {
         panoman::GlbSkin skin;
         skin.jointNames = {"root"};
         skin.parents = {-1};
         skin.restJoints = Points::Zero(1, 3);
         o.skin = skin;
         o.animation.reset();
         o.parts[0].skinJoint.assign(static_cast<std::size_t>(o.parts[0].V.rows()), 0);
       },
       {"'ball'", "skinned"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    GlbOptions options = good;
    c.spoil(options);
    if (options.skin) {
      std::vector<Eigen::Triplet<double>> ones;
      for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
        ones.emplace_back(static_cast<int>(v), 0, 1.0);
      options.skin->weights.resize(mesh.V.rows(), 1);
      options.skin->weights.setFromTriplets(ones.begin(), ones.end());
    }
    const fs::path bad = dir / (c.name + ".glb");
    std::vector<std::string> parts = c.parts;
    parts.push_back(bad.string());
    parts.push_back("not written");
    expectError([&] { writeGlb(bad.string(), mesh.V, mesh.F, options); }, parts);
    EXPECT_FALSE(fs::exists(bad));
  }
}
