// The .glb files writeGlb makes, checked by the Khronos glTF-Validator (the npm package
// gltf-validator, installed into tests/js by scripts/install-deps.sh --tests and run through
// tests/js/validate_gltf.mjs with Node.js). A valid export has no error and no warning; broken
// files must give errors, so the check can fail.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/io/gltf_io.h"
#include "core/io/template_mesh.h"
#include "core/rig/eyes.h"
#include "core/rig/skeleton.h"
#include "tests/support/files.h"
#include "tests/support/process.h"
#include "tests/support/test_meshes.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using panoman::GlbOptions;
using panoman::Points;
using panoman::TriMesh;
using panoman::writeGlb;
using panoman::testproc::shellQuoted;

fs::path scratch() { return panoman::testfiles::freshScratch("gltf_validator"); }

/// What one run of validate_gltf.mjs gave: its exit code, stderr and one report per line of
/// stdout (a line that is not JSON fails the test).
struct Validation {
  int exitCode = -1;
  std::string err;
  std::vector<json> reports;
};

Validation validate(const std::vector<fs::path>& files, const fs::path& dir) {
  static int run = 0;
  std::string command = shellQuoted(PANOMAN_NODE) + " " + shellQuoted(PANOMAN_GLTF_VALIDATOR);
  for (const fs::path& f : files) {
    command += ' ';
    command += shellQuoted(f.string());
  }
  const panoman::testproc::Result r =
      panoman::testproc::run(command, dir / ("validator" + std::to_string(run++)));
  Validation v;
  v.exitCode = r.exitCode;
  v.err = r.err;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    const json report = json::parse(line, nullptr, /*allow_exceptions=*/false);
    EXPECT_TRUE(report.is_object()) << "not a JSON object: " << line;
    if (report.is_object()) v.reports.push_back(report);
  }
  return v;
}

/// Each report names its file, in argument order, and carries the four counts; the messages it
/// lists are errors and warnings only, as many as it counts unless some were omitted.
void expectWellFormed(const Validation& v, const std::vector<fs::path>& files) {
  ASSERT_EQ(v.reports.size(), files.size()) << v.err;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const json& r = v.reports[i];
    EXPECT_EQ(r.value("file", ""), files[i].string());
    for (const char* count : {"errors", "warnings", "infos", "hints"}) {
      ASSERT_TRUE(r.contains(count) && r[count].is_number_unsigned()) << count << " in " << r;
    }
    ASSERT_TRUE(r.contains("messages") && r["messages"].is_array()) << r;
    std::size_t errors = 0, warnings = 0;
    for (const json& m : r["messages"]) {
      const std::string severity = m.value("severity", "");
      EXPECT_TRUE(severity == "error" || severity == "warning") << m;
      EXPECT_FALSE(m.value("message", "").empty()) << m;
      (severity == "error" ? errors : warnings) += 1;
    }
    const std::size_t omitted = r.value("messagesOmitted", std::size_t{0});
    EXPECT_EQ(errors + warnings + omitted,
              r["errors"].get<std::size_t>() + r["warnings"].get<std::size_t>())
        << r;
  }
}

/// The validator accepts every file with no error and no warning.
void expectValid(const std::vector<fs::path>& files, const fs::path& dir) {
  const Validation v = validate(files, dir);
  EXPECT_EQ(v.exitCode, 0) << v.err;
  EXPECT_TRUE(v.err.empty()) << v.err;
  expectWellFormed(v, files);
  for (const json& r : v.reports) {
    EXPECT_EQ(r["errors"], 0) << r;
    EXPECT_EQ(r["warnings"], 0) << r;
    EXPECT_TRUE(r["messages"].empty()) << r;
  }
}

/// The two morph targets the tests write: a uniform growth and a smooth random bulge.
GlbOptions twoTargets(const Points& V) {
  GlbOptions options;
  options.morphTargets.emplace_back("grow", Points(V * 1.1));
  options.morphTargets.emplace_back("bulge", panoman::testmesh::smoothNoise(V, 0.05, 7));
  return options;
}

std::uint32_t uint32At(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t b = 0; b < 4; ++b) {
    v |= std::uint32_t{static_cast<unsigned char>(bytes[at + b])} << (8 * b);
  }
  return v;
}

/// The GLB's JSON chunk (after the 12-byte header and the chunk's 8-byte length and type).
constexpr std::size_t kJsonAt = 20;

// --- Valid exports

TEST(GltfValidator, PlainMeshIsValid) {
  const fs::path dir = scratch();
  TriMesh mesh = panoman::testmesh::limb(2);
  mesh.V.rowwise() += Eigen::RowVector3d(0.3, 1.2, -0.4);
  const fs::path path = dir / "limb.glb";
  writeGlb(path.string(), mesh.V, mesh.F);
  expectValid({path}, dir);
}

TEST(GltfValidator, MeshWithTwoMorphTargetsIsValid) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  const fs::path path = dir / "morph.glb";
  writeGlb(path.string(), mesh.V, mesh.F, twoTargets(mesh.V));
  expectValid({path}, dir);
}

TEST(GltfValidator, TemplateIsValidPlainAndWithMorphTargets) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::loadTemplate(panoman::kTemplatePath);
  const fs::path plain = dir / "template.glb", morph = dir / "template_morph.glb";
  writeGlb(plain.string(), mesh.V, mesh.F);
  writeGlb(morph.string(), mesh.V, mesh.F, twoTargets(mesh.V));
  expectValid({plain, morph}, dir);
}

TEST(GltfValidator, DressedTemplateWithUvsEyesAndMorphTargetsIsValid) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::loadTemplate(panoman::kTemplatePath);
  const panoman::Skeleton skeleton = panoman::readSkeleton(
      std::string(PANOMAN_ASSETS_DIR) + "/skeleton.json", static_cast<int>(mesh.V.rows()));
  const auto dressing = panoman::loadBodyDressing(
      PANOMAN_ASSETS_DIR, mesh.F, mesh.V, Eigen::SparseMatrix<double>(skeleton.regressor),
      skeleton.names);
  ASSERT_TRUE(dressing.has_value());
  const fs::path plain = dir / "dressed.glb", morph = dir / "dressed_morph.glb";
  panoman::writeBody(plain.string(), mesh, &*dressing);
  panoman::writeBody(morph.string(), mesh, &*dressing, twoTargets(mesh.V));
  expectValid({plain, morph}, dir);
}

// --- Broken files: the validator must find errors

TEST(GltfValidator, BrokenFilesGiveErrors) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::icosphere(1);
  const fs::path good = dir / "good.glb";
  writeGlb(good.string(), mesh.V, mesh.F);
  const std::string bytes = panoman::testfiles::readFile(good);
  ASSERT_GT(bytes.size(), kJsonAt + 8);
  const std::uint32_t jsonLength = uint32At(bytes, 12);
  ASSERT_LT(kJsonAt + jsonLength + 8, bytes.size());
  const std::size_t binAt = kJsonAt + jsonLength + 8;  // first byte of the BIN chunk's data

  // Cut in the middle of the BIN chunk.
  const fs::path truncated = dir / "truncated.glb";
  panoman::testfiles::writeFile(truncated, bytes.substr(0, (binAt + bytes.size()) / 2));

  // The JSON's opening brace flipped to another byte: the JSON chunk no longer parses.
  std::string flipped = bytes;
  ASSERT_EQ(flipped[kJsonAt], '{');
  flipped[kJsonAt] = static_cast<char>(flipped[kJsonAt] ^ 0x40);
  const fs::path badJson = dir / "flipped_json.glb";
  panoman::testfiles::writeFile(badJson, flipped);

  // Well-formed GLB, but the first index points past the vertices (the BIN data is read).
  const json gltf = json::parse(bytes.substr(kJsonAt, jsonLength));
  const json& indices =
      gltf["accessors"][gltf["meshes"][0]["primitives"][0]["indices"].get<std::size_t>()];
  const json& view = gltf["bufferViews"][indices["bufferView"].get<std::size_t>()];
  const std::size_t at = binAt + view.value("byteOffset", std::size_t{0}) +
                         indices.value("byteOffset", std::size_t{0});
  std::string outOfRange = bytes;
  outOfRange.replace(at, 4, std::string("\xff\xff\x00\x00", 4));  // index 65535
  ASSERT_GT(65535, mesh.V.rows());
  const fs::path badIndex = dir / "index_out_of_range.glb";
  panoman::testfiles::writeFile(badIndex, outOfRange);

  for (const fs::path& broken : {truncated, badJson, badIndex}) {
    SCOPED_TRACE(broken.filename().string());
    const Validation v = validate({broken}, dir);
    EXPECT_EQ(v.exitCode, 1) << v.err;
    expectWellFormed(v, {broken});
    if (v.reports.size() != 1) continue;
    EXPECT_GT(v.reports[0]["errors"].get<std::size_t>(), 0u) << v.reports[0];
    EXPECT_FALSE(v.reports[0]["messages"].empty()) << v.reports[0];
  }

  // One broken file among valid ones fails the run; each file still gets its own report.
  const Validation mixed = validate({good, badIndex, good}, dir);
  EXPECT_EQ(mixed.exitCode, 1) << mixed.err;
  expectWellFormed(mixed, {good, badIndex, good});
  if (mixed.reports.size() == 3) {
    EXPECT_EQ(mixed.reports[0]["errors"], 0);
    EXPECT_GT(mixed.reports[1]["errors"].get<std::size_t>(), 0u);
    EXPECT_EQ(mixed.reports[2], mixed.reports[0]);
  }
}

TEST(GltfValidator, MissingFileOrNoArgumentIsABadUsage) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::icosphere(0);
  const fs::path good = dir / "good.glb", missing = dir / "missing.glb";
  writeGlb(good.string(), mesh.V, mesh.F);
  for (const std::vector<fs::path>& files :
       {std::vector<fs::path>{good, missing}, std::vector<fs::path>{}}) {
    const Validation v = validate(files, dir);
    EXPECT_EQ(v.exitCode, 2) << v.err;
    EXPECT_TRUE(v.reports.empty()) << "nothing is validated";
    EXPECT_EQ(std::count(v.err.begin(), v.err.end(), '\n'), 1) << v.err;
    if (!files.empty()) {
      EXPECT_NE(v.err.find(missing.string()), std::string::npos) << v.err;
    }
  }
}

}  // namespace
