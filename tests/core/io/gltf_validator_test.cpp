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
#include "tests/support/glb_file.h"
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

/// A skin of three joints along the limb (x axis): weights fall off with the distance to each, so
/// most vertices have two or three influences; the first vertex gets nine, two of them dropped.
panoman::GlbSkin limbSkin(const Points& V) {
  panoman::GlbSkin skin;
  skin.jointNames = {"root", "middle", "tip"};
  skin.parents = {-1, 0, 1};
  skin.restJoints.resize(3, 3);
  skin.restJoints << -2, 0, 0, 0, 0, 0, 2, 0, 0;
  std::vector<Eigen::Triplet<double>> w;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    for (int j = 0; j < 3; ++j) {
      const double d = std::abs(V(v, 0) - skin.restJoints(j, 0));
      if (d < 2.5) w.emplace_back(static_cast<int>(v), j, 2.5 - d);
    }
  Eigen::SparseMatrix<double, Eigen::RowMajor> W(V.rows(), 3);
  W.setFromTriplets(w.begin(), w.end());
  skin.weights = W;
  return skin;
}

TEST(GltfValidator, SkinnedMeshWithEightInfluencesAndAJointAnimationIsValid) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::limb(2);
  GlbOptions options = twoTargets(mesh.V);
  options.skin = limbSkin(mesh.V);
  // Nine joints for one vertex: eight are kept (JOINTS_1 / WEIGHTS_1 written).
  panoman::GlbSkin& skin = *options.skin;
  for (int j = 3; j < 9; ++j) {
    skin.jointNames.push_back("extra" + std::to_string(j));
    skin.parents.push_back(2);
  }
  skin.restJoints.conservativeResize(9, 3);
  for (int j = 3; j < 9; ++j) skin.restJoints.row(j) << 2 + j, 0.1 * j, 0;
  Eigen::SparseMatrix<double, Eigen::RowMajor> W = skin.weights;
  W.conservativeResize(W.rows(), 9);
  for (int j = 0; j < 9; ++j) W.coeffRef(0, j) += 0.1 * (j + 1);
  W.makeCompressed();
  skin.weights = W;
  panoman::GlbAnimation a;
  a.times_s = {0, 0.5, 1};
  a.jointRotations.resize(9);
  for (double t : a.times_s)
    a.jointRotations[1].push_back(
        Eigen::Quaterniond(Eigen::AngleAxisd(2.5 * t, Eigen::Vector3d::UnitZ())));
  a.morphWeights.resize(3, 2);
  a.morphWeights << 0, 0, 0.5, 1, 1, 0;
  a.rootTranslation = Points::Zero(3, 3);
  a.rootTranslation.col(1) << 0, 0.1, 0.2;
  options.animation = a;
  const fs::path path = dir / "skinned.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  expectValid({path}, dir);
  const json gltf = json::parse(panoman::testfiles::readFile(path).substr(
      kJsonAt, uint32At(panoman::testfiles::readFile(path), 12)));
  EXPECT_TRUE(gltf["meshes"][0]["primitives"][0]["attributes"].contains("JOINTS_1"));
  EXPECT_EQ(gltf["skins"][0]["joints"].size(), 9u);
  EXPECT_EQ(gltf["animations"][0]["channels"].size(), 3u) << "weights, one joint, translation";
}

TEST(GltfValidator, SparseMorphTargetsAndABodyAnimationAreValid) {
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::icosphere(3);
  GlbOptions options;
  // One target moves a few vertices (stored sparse), one none, one all (dense).
  Points few = mesh.V, all = mesh.V * 1.05;
  for (Eigen::Index v = 0; v < 10; ++v) few(v, 1) += 0.01;
  options.morphTargets = {{"few", few}, {"none", mesh.V}, {"all", all}};
  options.sparseTolerance_m = 0;
  panoman::GlbAnimation a;
  a.times_s = {0, 1.0 / 30, 2.0 / 30};
  a.morphWeights = Eigen::MatrixXd::Identity(3, 3);
  a.bodyRotation = {Eigen::Quaterniond::Identity(),
                    Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                    Eigen::Quaterniond(Eigen::AngleAxisd(-3.0, Eigen::Vector3d::UnitY()))};
  options.animation = a;
  const fs::path path = dir / "sparse.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  expectValid({path}, dir);
  const std::string bytes = panoman::testfiles::readFile(path);
  const json gltf = json::parse(bytes.substr(kJsonAt, uint32At(bytes, 12)));
  const json& targets = gltf["meshes"][0]["primitives"][0]["targets"];
  ASSERT_EQ(targets.size(), 3u);
  const json& fewAccessor = gltf["accessors"][targets[0]["POSITION"].get<std::size_t>()];
  ASSERT_TRUE(fewAccessor.contains("sparse")) << fewAccessor;
  EXPECT_EQ(fewAccessor["sparse"]["count"], 10);
  EXPECT_FALSE(gltf["accessors"][targets[2]["POSITION"].get<std::size_t>()].contains("sparse"));
}

TEST(GltfValidator, PartsKeyedUnderAnAnimatedBodyAreValid) {
  // The layout of an animation with eyes: a body with a morph target, rotated and moved by its
  // node's channels, and two textured parts under it, each in its own frame and keyed with
  // translation, rotation and scale at the body's times; the parts' equal materials are written
  // once.
  const fs::path dir = scratch();
  const TriMesh mesh = panoman::testmesh::icosphere(2);
  TriMesh ball = panoman::testmesh::icosphere(1);
  ball.V *= 0.1;
  GlbOptions options;
  options.morphTargets.emplace_back("grow", Points(mesh.V * 1.1));
  panoman::GlbAnimation a;
  a.times_s = {0, 0.5, 1};
  a.morphWeights.resize(3, 1);
  a.morphWeights << 0, 0.5, 1;
  a.bodyRotation = {Eigen::Quaterniond::Identity(),
                    Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())),
                    Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitY()))};
  a.rootTranslation = Points::Zero(3, 3);
  a.rootTranslation.col(2) << 0, 0.2, 0.4;
  panoman::GlbMaterial shared;
  shared.name = "ball";
  shared.texturePng = panoman::testfiles::readFile(std::string(PANOMAN_ASSETS_DIR) +
                                                   "/makehuman/eyes/materials/brown_eye.png");
  for (int side = 0; side < 2; ++side) {
    panoman::GlbPart part;
    part.name = side == 0 ? "left" : "right";
    part.V = ball.V;
    part.F = ball.F;
    part.uv.uv = panoman::Uvs::Constant(1, 2, 0.5);
    part.uv.corner = panoman::Triangles::Zero(ball.F.rows(), 3);
    part.material = shared;
    part.translation = Eigen::Vector3d(side == 0 ? 0.3 : -0.3, 0.5, 0.8);
    part.childOfBody = true;
    options.parts.push_back(part);
    panoman::GlbNodeKeys keys;
    keys.translation = Points::Zero(3, 3);
    keys.translation.col(0).setConstant(part.translation.x());
    keys.translation.col(1) << 0.5, 0.6, 0.7;
    for (double t : a.times_s) {
      keys.rotation.emplace_back(Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()));
      keys.scale.push_back(1 + 0.1 * t);
    }
    a.partKeys.push_back(keys);
  }
  options.animation = a;
  const fs::path path = dir / "parts.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  expectValid({path}, dir);
  const json gltf = panoman::testglb::glbJson(path);
  EXPECT_EQ(gltf["scenes"][0]["nodes"], json::array({0})) << "the parts are the body's children";
  EXPECT_EQ(gltf["nodes"][0]["children"], json::array({1, 2}));
  EXPECT_EQ(gltf["materials"].size(), 2u) << "the body's and the parts' one";
  EXPECT_EQ(gltf["images"].size(), 1u);
  EXPECT_EQ(gltf["animations"][0]["channels"].size(), 3u + 2 * 3)
      << "weights, body rotation and translation; each part's translation, rotation, scale";
  for (const json& sampler : gltf["animations"][0]["samplers"])
    EXPECT_EQ(sampler["input"], gltf["animations"][0]["samplers"][0]["input"]) << "one key time";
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
