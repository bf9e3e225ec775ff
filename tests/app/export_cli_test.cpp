// End-to-end: `panoman export-rig` on the shared --quick model — the Khronos glTF-Validator finds
// no error and no warning, the file reads back as the identity's rest shape with the skin and
// the morph targets asked for, and Blender's own importer (scripts/blender-check.sh) finds the
// armature, UVs and shape keys and poses the arm; bad input is rejected with one line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/io/gltf_io.h"
#include "core/model/model.h"
#include "tests/support/files.h"
#include "tests/support/glb_file.h"
#include "tests/support/process.h"
#include "tests/support/quick_model.h"

using namespace panoman;
namespace fs = std::filesystem;
using testproc::shellQuoted;

namespace {

fs::path scratch() { return testfiles::freshScratch("export_cli"); }

testproc::Result runCli(const std::string& args, const fs::path& dir) {
  static int n = 0;
  return testproc::run(shellQuoted(PANOMAN_CLI) + " " + args, dir / ("proc" + std::to_string(n++)));
}

void expectBadInput(const testproc::Result& r, const std::vector<std::string>& parts) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << p << " in " << r.err;
}

using testglb::glbJson;

/// The validator's report of one file (errors, warnings and the messages).
nlohmann::json validate(const fs::path& file, const fs::path& dir) {
  const auto r =
      testproc::run(shellQuoted(PANOMAN_NODE) + " " + shellQuoted(PANOMAN_GLTF_VALIDATOR) + " " +
                        shellQuoted(file.string()),
                    dir / ("validator-" + file.filename().string()));
  const auto j = nlohmann::json::parse(r.out, nullptr, false);
  EXPECT_TRUE(j.is_object()) << r.out << r.err;
  return j;
}

bool haveBlender() { return testproc::runCommand("command -v blender >/dev/null 2>&1") == 0; }

/// scripts/blender-check.sh on FILE as KIND: its exit code and report.
std::pair<int, nlohmann::json> blenderCheck(const fs::path& file, const std::string& kind,
                                            const fs::path& dir) {
  const auto r = testproc::run(
      shellQuoted(PANOMAN_BLENDER_CHECK) + " " + shellQuoted(file.string()) + " " + kind,
      dir / ("blender-" + file.filename().string()));
  return {r.exitCode, nlohmann::json::parse(r.out, nullptr, false)};
}

}  // namespace

TEST(ExportCli, RiggedAvatarIsValidReadsBackAndImportsInBlender) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = scratch(), out = dir / "avatar.glb";
  const auto r = runCli("export-rig " + shellQuoted(model) + " --alpha 0.5,-1 --components " +
                            "body.ra.0,hand.rl.1 --out " + shellQuoted(out.string()),
                        dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;

  const nlohmann::json report = validate(out, dir);
  EXPECT_EQ(report.value("errors", -1), 0) << report.dump();
  EXPECT_EQ(report.value("warnings", -1), 0) << report.dump();

  // The body welds back to the identity's rest shape (float32 rounding), with the targets asked
  // for.
  const PanoManModel m = loadModel(model);
  Eigen::VectorXd alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  alpha[0] = 0.5;
  alpha[1] = -1;
  const Points rest = modelRestShape(m, alpha);
  const GlbMesh g = readGlb(out.string());
  const TriMesh welded = weldByTemplateVertex(g, out.string());
  ASSERT_EQ(welded.V.rows(), rest.rows());
  EXPECT_LT((welded.V - rest).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(welded.F, m.faces);
  EXPECT_EQ(g.targetNames, (std::vector<std::string>{"body.ra.0", "hand.rl.1"}));
  ASSERT_EQ(g.targets.size(), 2u);
  EXPECT_GT((g.targets[0] - g.V).cwiseAbs().maxCoeff(), 1e-4) << "the component moves the body";

  // One skin of the model's joints, bound to the body and the eyes; the joints are nodes named
  // after them whose rest offsets add up to the regressed rest joints.
  const nlohmann::json j = glbJson(out);
  ASSERT_EQ(j.at("skins").size(), 1u);
  const auto& joints = j["skins"][0].at("joints");
  ASSERT_EQ(joints.size(), m.jointNames.size());
  const Points restJoints = m.jointRegressor * rest;
  std::vector<Eigen::Vector3d> at(joints.size());
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const auto& node = j["nodes"][joints[k].get<int>()];
    EXPECT_EQ(node.at("name"), m.jointNames[k]);
    const auto& t = node.at("translation");
    const int p = m.jointParents[k];
    at[k] = Eigen::Vector3d(t[0], t[1], t[2]) +
            (p < 0 ? Eigen::Vector3d::Zero() : at[static_cast<std::size_t>(p)]);
    EXPECT_LT((at[k] - restJoints.row(static_cast<Eigen::Index>(k)).transpose()).norm(), 1e-6)
        << m.jointNames[k];
  }
  int skinned = 0;
  for (const auto& node : j["nodes"]) skinned += node.contains("skin") ? 1 : 0;
  EXPECT_EQ(skinned, 2) << "the body and the eyes";
  const auto& attributes = j["meshes"][0]["primitives"][0]["attributes"];
  EXPECT_TRUE(attributes.contains("JOINTS_0") && attributes.contains("WEIGHTS_0"));
  EXPECT_TRUE(attributes.contains("TEXCOORD_0"));

  if (!haveBlender()) GTEST_SKIP() << "blender is not installed: the Blender import is not checked";
  const auto [code, blender] = blenderCheck(out, "rig", dir);
  EXPECT_EQ(code, 0) << blender.dump();
  ASSERT_TRUE(blender.is_object());
  EXPECT_TRUE(blender.value("ok", false)) << blender.dump();
  EXPECT_GE(blender.value("checks", nlohmann::json::array()).size(), 9u) << blender.dump();
}

TEST(ExportCli, BlenderCheckFailsOnAFileThatLacksWhatItClaims) {
  // A plain body is not a rig: the check must say so rather than pass.
  if (!haveBlender()) GTEST_SKIP() << "blender is not installed: the Blender check is not run";
  const fs::path dir = scratch(), out = dir / "plain.glb";
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  Triangles F(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  writeGlb(out.string(), V, F);
  const auto [code, report] = blenderCheck(out, "rig", dir);
  EXPECT_EQ(code, 1) << report.dump();
  ASSERT_TRUE(report.is_object()) << "a report even when a check fails";
  EXPECT_FALSE(report.value("ok", true)) << report.dump();
  EXPECT_FALSE(report.value("failures", nlohmann::json::array()).empty()) << report.dump();
}

TEST(ExportCli, ExportRigRejectsBadInputWithOneLine) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = scratch(), out = dir / "bad.glb";
  const std::string base =
      "export-rig " + shellQuoted(model) + " --out " + shellQuoted(out.string());
  expectBadInput(runCli(base + " --components body.xx.0", dir), {"--components", "xx"});
  expectBadInput(runCli(base + " --components body.ra.9999", dir),
                 {"--components", "out of range"});
  expectBadInput(runCli(base + " --alpha 1 --shape gender=0", dir), {"--shape", "--alpha"});
  expectBadInput(runCli(base + " --alpha 1,x", dir), {"--alpha", "'x'"});
  expectBadInput(runCli("export-rig " + shellQuoted((dir / "none.npz").string()) + " --out " +
                            shellQuoted(out.string()),
                        dir),
                 {"none.npz"});
  EXPECT_FALSE(fs::exists(out)) << "nothing is written on bad input";
}

TEST(ExportCli, AnimationOfAFewFramesIsValidReportsItsFiguresAndPlaysInBlender) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = scratch(), out = dir / "clip.glb", report = dir / "clip.json";
  const std::string clip = "/usr/share/assimp/models/BVH/01_01.bvh";
  const auto r = runCli("animate " + shellQuoted(model) + " --clip " + shellQuoted(clip) +
                            " --frames 0:40 --fps 30 --out " + shellQuoted(out.string()) +
                            " --report " + shellQuoted(report.string()),
                        dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("frame 10/10"), std::string::npos) << "progress on stdout: " << r.out;

  const nlohmann::json v = validate(out, dir);
  EXPECT_EQ(v.value("errors", -1), 0) << v.dump();
  EXPECT_EQ(v.value("warnings", -1), 0) << v.dump();

  // 40 frames at 120 Hz resampled at 30 fps: frames 0, 4, ..., 36, one target and key each.
  const nlohmann::json j = glbJson(out);
  const auto& body = j["meshes"][0];
  EXPECT_EQ(body["primitives"][0]["targets"].size(), 10u);
  EXPECT_EQ(body["extras"]["fps"], 30);
  EXPECT_EQ(body["extras"]["sourceFrames"].size(), 10u);
  ASSERT_EQ(j["animations"].size(), 1u);
  const auto& input = j["accessors"][j["animations"][0]["samplers"][0]["input"].get<int>()];
  EXPECT_EQ(input["count"], 10);
  EXPECT_NEAR(input["max"][0].get<double>(), 9.0 / 30, 1e-6);

  // The eyes: two textured nodes under the body (so that its root channels move them too),
  // keyed on the body's key times; at every key each eye's centre, from the file's data (its
  // node's keyed transform of the centre of its POSITION bounds), sits at that eye's joint,
  // regressed by the model from the body the file holds at that key (its weighted targets).
  {
    const testglb::GlbFile f = testglb::readGlbFile(out);
    const int bodyNode = testglb::nodeNamed(f, "body");
    ASSERT_GE(bodyNode, 0);
    const auto& anim = f.gltf["animations"][0];
    for (const auto& sampler : anim["samplers"])
      EXPECT_EQ(sampler["input"], anim["samplers"][0]["input"]) << "one set of key times";
    const PanoManModel m = loadModel(model);
    const auto& prim =
        f.gltf["meshes"][f.gltf["nodes"][bodyNode]["mesh"].get<int>()]["primitives"][0];
    const Eigen::MatrixXd P =
        testglb::floatAccessor(f, prim["attributes"]["POSITION"].get<std::size_t>());
    std::vector<Eigen::MatrixXd> D;
    for (const auto& t : prim["targets"])
      D.push_back(testglb::floatAccessor(f, t["POSITION"].get<std::size_t>()));
    for (const char* eye : {"eye_l", "eye_r"}) {
      SCOPED_TRACE(eye);
      const int node = testglb::nodeNamed(f, eye);
      ASSERT_GE(node, 0);
      EXPECT_NE(std::find(f.gltf["nodes"][bodyNode]["children"].begin(),
                          f.gltf["nodes"][bodyNode]["children"].end(), node),
                f.gltf["nodes"][bodyNode]["children"].end())
          << "a child of the body node";
      int channels = 0;
      for (const auto& c : anim["channels"]) channels += c["target"]["node"] == node ? 1 : 0;
      EXPECT_EQ(channels, 3) << "translation, rotation, scale";
      const auto& eyePrim =
          f.gltf["meshes"][f.gltf["nodes"][node]["mesh"].get<int>()]["primitives"][0];
      EXPECT_TRUE(eyePrim["attributes"].contains("TEXCOORD_0"));
      const auto& pos = f.gltf["accessors"][eyePrim["attributes"]["POSITION"].get<int>()];
      const Eigen::Vector3d local =
          0.5 * (Eigen::Vector3d(pos["min"][0].get<double>(), pos["min"][1].get<double>(),
                                 pos["min"][2].get<double>()) +
                 Eigen::Vector3d(pos["max"][0].get<double>(), pos["max"][1].get<double>(),
                                 pos["max"][2].get<double>()));
      const auto jEye = static_cast<Eigen::Index>(
          std::find(m.jointNames.begin(), m.jointNames.end(), eye) - m.jointNames.begin());
      ASSERT_LT(jEye, m.numJoints());
      for (Eigen::Index k = 0; k < 10; ++k) {
        const Eigen::MatrixXd w = testglb::channelKey(f, bodyNode, "weights", k);
        ASSERT_EQ(w.cols(), static_cast<Eigen::Index>(D.size()));
        Eigen::MatrixXd held = P;
        for (std::size_t t = 0; t < D.size(); ++t)
          held += w(0, static_cast<Eigen::Index>(t)) * D[t];
        const Points V = held.topRows(m.numVertices());  // vertex i < #V is template vertex i
        const Eigen::Vector3d joint = (m.jointRegressor * V).row(jEye).transpose();
        const Eigen::Vector3d centre = testglb::nodeTransformAt(f, node, k) * local;
        EXPECT_LT((centre - joint).norm(), 1e-5) << "key " << k;
      }
    }
  }

  const auto figures = nlohmann::json::parse(testfiles::readFile(report));
  EXPECT_EQ(figures.at("frames"), 10);
  EXPECT_GT(figures.at("bytes_per_frame").get<double>(), 0);
  EXPECT_LE(figures.at("max_stored_error_mm").get<double>(), 0.1 * std::sqrt(3.0) + 1e-6);
  EXPECT_TRUE(std::isfinite(figures.at("joint_mean_mm").get<double>()));
  // Every folded edge is in one region.
  int byRegion = 0;
  for (const auto& [region, n] : figures.at("folded_edges_by_region").items()) {
    EXPECT_FALSE(region.empty());
    byRegion += n.get<int>();
  }
  EXPECT_EQ(byRegion, figures.at("folded_edges").get<int>());
  // The fold relaxation (on by default) reports frames of this clip only, and moves nothing in
  // frames that did not fold.
  EXPECT_TRUE(figures.at("fold_relax").get<bool>());
  const int relaxedFrames = figures.at("fold_relaxed_frames").get<int>();
  EXPECT_GE(relaxedFrames, 0);
  EXPECT_LE(relaxedFrames, 10);
  EXPECT_LE(figures.at("fold_relax_still_folded_frames").get<int>(), relaxedFrames);
  EXPECT_GE(figures.at("folded_edges_before_relax").get<int>(), relaxedFrames);
  if (relaxedFrames == 0) {
    EXPECT_EQ(figures.at("fold_relax_max_move_mm").get<double>(), 0);
  } else {
    EXPECT_GT(figures.at("fold_relax_max_move_mm").get<double>(), 0);
  }

  // --no-fold-relax keeps PanoMan's meshes as g makes them: nothing relaxed.
  {
    const fs::path plain = dir / "plain.glb", plainReport = dir / "plain.json";
    const auto p =
        runCli("animate " + shellQuoted(model) + " --clip " + shellQuoted(clip) +
                   " --frames 0:20 --fps 30 --no-fold-relax --out " + shellQuoted(plain.string()) +
                   " --report " + shellQuoted(plainReport.string()),
               dir);
    ASSERT_EQ(p.exitCode, 0) << p.err;
    const auto f = nlohmann::json::parse(testfiles::readFile(plainReport));
    EXPECT_FALSE(f.at("fold_relax").get<bool>());
    EXPECT_EQ(f.at("fold_relaxed_frames"), 0);
    EXPECT_EQ(f.at("fold_relax_max_move_mm").get<double>(), 0);
    EXPECT_FALSE(f.at("tone_relaxed").get<bool>());
  }
  // --tone-relaxed tones only what the relaxation cannot open; it needs the relaxation.
  {
    const fs::path toned = dir / "toned.glb", tonedReport = dir / "toned.json";
    const std::string base = "animate " + shellQuoted(model) + " --clip " + shellQuoted(clip) +
                             " --frames 0:20 --fps 30 --tone-relaxed --out " +
                             shellQuoted(toned.string());
    const auto t = runCli(base + " --report " + shellQuoted(tonedReport.string()), dir);
    ASSERT_EQ(t.exitCode, 0) << t.err;
    const auto f = nlohmann::json::parse(testfiles::readFile(tonedReport));
    EXPECT_TRUE(f.at("tone_relaxed").get<bool>());
    EXPECT_LE(f.at("toned_frames").get<int>(), f.at("frames").get<int>());
    fs::remove(toned);
    expectBadInput(runCli(base + " --no-fold-relax", dir), {"--tone-relaxed", "--no-fold-relax"});
    EXPECT_FALSE(fs::exists(toned)) << "nothing is written on bad input";
  }

  // MakeHuman's Z-up BVH (one frame) is read and retargeted too.
  const fs::path mh = dir / "benchmark.glb";
  const auto b =
      runCli("animate " + shellQuoted(model) + " --clip " +
                 shellQuoted(std::string(PANOMAN_ASSETS_DIR) + "/makehuman/poses/benchmark.bvh") +
                 " --out " + shellQuoted(mh.string()),
             dir);
  ASSERT_EQ(b.exitCode, 0) << b.err;
  EXPECT_EQ(validate(mh, dir).value("errors", -1), 0);

  if (!haveBlender()) GTEST_SKIP() << "blender is not installed: the Blender import is not checked";
  const auto [code, blender] = blenderCheck(out, "anim", dir);
  EXPECT_EQ(code, 0) << blender.dump();
  ASSERT_TRUE(blender.is_object());
  EXPECT_TRUE(blender.value("ok", false)) << blender.dump();
}

TEST(ExportCli, AnimateRejectsBadInputWithOneLine) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = scratch(), out = dir / "bad.glb";
  const std::string clip = "/usr/share/assimp/models/BVH/01_01.bvh";
  const std::string base = "animate " + shellQuoted(model) + " --out " + shellQuoted(out.string());
  expectBadInput(runCli(base + " --clip " + shellQuoted(clip) + " --frames 10:5", dir),
                 {"--frames", "10:5"});
  expectBadInput(runCli(base + " --clip " + shellQuoted(clip) + " --frames 0:99999", dir),
                 {"01_01.bvh", "frames"});
  expectBadInput(runCli(base + " --clip " + shellQuoted((dir / "none.bvh").string()), dir),
                 {"none.bvh"});
  const fs::path text = dir / "not.bvh";
  testfiles::writeFile(text, "HIERARCHY\nROOT Hips\n{\n");
  expectBadInput(runCli(base + " --clip " + shellQuoted(text.string()), dir), {"not.bvh"});
  EXPECT_FALSE(fs::exists(out)) << "nothing is written on bad input";
}
