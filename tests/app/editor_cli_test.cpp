// End-to-end: panoman-editor under Xvfb with Mesa's software OpenGL (llvmpipe), driven by a
// script, on a `--quick` model of the real template: the screenshot shows the body, the
// exports hold the dragged pose, the pose file loads back; bad scripts, a missing model and a
// missing display are reported with one line and exit code 2.
#include <gtest/gtest.h>
// A static copy of stb_image (Debian's libstb-dev header) to decode the screenshots.
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/editor/session_file.h"
#include "core/io/gltf_io.h"
#include "core/io/mesh_io.h"
#include "core/model/model.h"
#include "tests/support/display.h"
#include "tests/support/files.h"
#include "tests/support/gltf_validator.h"
#include "tests/support/process.h"
#include "tests/support/quick_model.h"

using namespace panoman;
namespace fs = std::filesystem;
using testproc::shellQuoted;

namespace {

testproc::Result run(const std::string& command, const fs::path& dir) {
  static int n = 0;
  return testproc::run(command, dir / ("proc" + std::to_string(n++)));
}

std::string editorCommand(const std::string& args) {
  return testdisplay::displayPrefix() + shellQuoted(PANOMAN_EDITOR) + " " + args;
}

void expectOneLineError(const testproc::Result& r, const std::vector<std::string>& parts) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  const std::string err = r.err;
  // The editor's message is one line (the editor runs against the test run's Xvfb directly).
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  for (const auto& p : parts) EXPECT_NE(err.find(p), std::string::npos) << p << " in " << err;
}

/// The shared --quick model (tests/support/quick_model.h).
const std::string& quickModel() {
  static const std::string path = testmodel::sharedQuickModel();
  return path;
}

struct Picture {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;
};

Picture readPng(const std::string& path) {
  Picture p;
  int n = 0;
  unsigned char* data = stbi_load(path.c_str(), &p.w, &p.h, &n, 3);
  if (data) {
    p.rgb.assign(data, data + static_cast<std::size_t>(p.w) * p.h * 3);
    stbi_image_free(data);
  }
  return p;
}

/// Of the pixels right of x0: the fraction unlike the top-right corner's colour (the
/// background), and the mean brightness of those.
std::pair<double, double> foreground(const Picture& p, int x0) {
  const unsigned char* bg = &p.rgb[static_cast<std::size_t>(p.w - 1) * 3];
  long count = 0, total = 0;
  double bright = 0;
  for (int y = 0; y < p.h; ++y)
    for (int x = x0; x < p.w; ++x) {
      const unsigned char* c = &p.rgb[(static_cast<std::size_t>(y) * p.w + x) * 3];
      ++total;
      if (std::abs(c[0] - bg[0]) + std::abs(c[1] - bg[1]) + std::abs(c[2] - bg[2]) > 30) {
        ++count;
        bright += (c[0] + c[1] + c[2]) / 3.0;
      }
    }
  return {static_cast<double>(count) / static_cast<double>(std::max(1L, total)),
          count ? bright / static_cast<double>(count) : 0.0};
}

}  // namespace

TEST(EditorCli, ScriptedSessionShowsTheBodyAndExportsThePose) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli");
  const PanoManModel m = loadModel(model);
  // The left hand's outermost vertex, lifted 25 cm and brought 5 cm forward.
  int hand = 0;
  for (Eigen::Index v = 0; v < m.shapeMean.rows(); ++v)
    if (m.shapeMean(v, 0) > m.shapeMean(hand, 0)) hand = static_cast<int>(v);
  const Eigen::Vector3d target = m.shapeMean.row(hand).transpose() + Eigen::Vector3d(0, 0.25, 0.05);
  const fs::path glb = dir / "posed.glb", obj = dir / "posed.obj", pose = dir / "pose.json",
                 morphs = dir / "morphs.glb", shot = dir / "shot.png", mid = dir / "mid.png",
                 stats = dir / "stats.json";
  nlohmann::json script = {
      {"window", {800, 600}},
      {"actions",
       {{{"set", "alpha.0"}, {"value", 1.0}},
        {{"slider", "beta.body.ra.0"}, {"to", 0.5}, {"frames", 10}},
        {{"inspect", "body.ra.0"}},
        {{"screenshot", mid.string()}},
        {{"inspect", nullptr}},
        {{"drag", hand}, {"to", {target.x(), target.y(), target.z()}}, {"frames", 10}},
        {{"pin_at", {600, 300}}},
        {{"export", glb.string()}},
        {{"export", obj.string()}},
        {{"save", pose.string()}},
        {{"export_morphs", morphs.string()}, {"components", {"body.ra.0"}}, {"poses", {pose.string()}}}}}};
  const fs::path scriptPath = dir / "script.json";
  testfiles::writeFile(scriptPath, script.dump());
  const auto r = run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(scriptPath.string()) +
                            " --screenshot " + shellQuoted(shot.string()) + " --stats " +
                            shellQuoted(stats.string())),
                     dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;

  // The screenshot: the window's size, the body drawn in the viewport (right of the panel),
  // neither blank nor black.
  const Picture p = readPng(shot.string());
  ASSERT_EQ(p.w, 800);
  ASSERT_EQ(p.h, 600);
  const auto [fraction, brightness] = foreground(p, 420);
  EXPECT_GT(fraction, 0.03) << "the body covers part of the viewport";
  EXPECT_LT(fraction, 0.9);
  EXPECT_GT(brightness, 60.0) << "lit, not black";
  EXPECT_EQ(readPng(mid.string()).w, 800) << "a screenshot action mid-script";

  // The exports: the same mesh in both formats, the model's triangles, the hand at its target.
  // The .glb is split at MakeHuman's UV seams: compared through its vertex map.
  const GlbMesh g = readGlb(glb.string());
  const TriMesh gw = weldByTemplateVertex(g, glb.string());
  const TriMesh o = readMesh(obj.string());
  ASSERT_EQ(gw.V.rows(), m.numVertices());
  EXPECT_EQ(gw.F, m.faces);
  EXPECT_EQ(o.F, m.faces);
  EXPECT_LE((gw.V - o.V).cwiseAbs().maxCoeff(), 1e-6) << "glTF positions round-trip to 1e-6 m";
  EXPECT_EQ(g.normals.rows(), g.V.rows());
  EXPECT_EQ(g.uv.rows(), g.V.rows()) << "MakeHuman's UVs as TEXCOORD_0";
  EXPECT_NE(testfiles::readFile(obj).find("\nvt "), std::string::npos) << "and as vt in the .obj";
  EXPECT_LT((o.V.row(hand).transpose() - target).norm(), 0.01) << "the dragged hand is at its target";
  EXPECT_TRUE(o.V.allFinite());

  // The pose file: both handles, the sliders as set.
  const editor::SessionFile s = editor::loadSession(pose.string(), m);
  EXPECT_EQ(s.doc.params.alpha[0], 1.0);
  EXPECT_NEAR(s.doc.params.beta[kKindRa][kGroupBody][0], 0.5, 1e-12);
  ASSERT_EQ(s.doc.handles.size(), 2u);
  EXPECT_EQ(s.doc.handles[0].vertex, hand);
  EXPECT_NE(s.doc.handles[1].vertex, hand) << "pin_at picked a vertex of the body";
  EXPECT_TRUE(s.camera.has_value());

  // The morph export: the rest mesh with two targets.
  const GlbMesh mg = readGlb(morphs.string());
  EXPECT_EQ(mg.targets.size(), 2u);

  // Both .glb files pass the Khronos glTF-Validator with no error and no warning.
  const auto v = run(shellQuoted(PANOMAN_NODE) + " " + shellQuoted(PANOMAN_GLTF_VALIDATOR) + " " +
                         shellQuoted(glb.string()) + " " + shellQuoted(morphs.string()),
                     dir);
  EXPECT_EQ(v.exitCode, 0) << v.out << v.err;
  testgltf::expectCleanReports(v.out, 2);

  // The stats: the scripted drags were measured.
  const nlohmann::json st = nlohmann::json::parse(testfiles::readFile(stats));
  EXPECT_GT(st["slider"][0]["fps"].get<double>(), 0.0);
  EXPECT_EQ(st["handle"][0]["frames"].get<int>(), 10);
  EXPECT_GT(st["handle"][0]["fps"].get<double>(), 0.0);
  EXPECT_GT(st["start_to_first_frame_s"].get<double>(), 0.0);
}

TEST(EditorCli, AnEmptyScriptRendersTheDefaultView) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli");
  testfiles::writeFile(dir / "empty.json", "{}");
  const fs::path shot = dir / "default.png";
  const auto r = run(editorCommand(shellQuoted(model) + " --script " + shellQuoted((dir / "empty.json").string()) +
                            " --screenshot " + shellQuoted(shot.string())),
                     dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Picture p = readPng(shot.string());
  ASSERT_EQ(p.w, 1280);
  EXPECT_GT(foreground(p, 420).first, 0.03);
}

TEST(EditorCli, BadInputIsReportedWithOneLine) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli");
  const fs::path bad = dir / "bad.json", shot = dir / "never.png";
  testfiles::writeFile(bad, R"({"actions": [{"drag": 1, "to": [0, 1], "frames": 3}]})");
  expectOneLineError(run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(bad.string())), dir),
                     {"bad.json", "action 0", "'to'"});
  // Checked when it runs: a vertex the model does not have, a component it does not have.
  const fs::path vertex = dir / "vertex.json";
  testfiles::writeFile(vertex, R"({"actions": [{"pin": 99999999}]})");
  expectOneLineError(run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(vertex.string()) +
                                " --screenshot " + shellQuoted(shot.string())), dir),
                     {"action 0", "pin", "out of range"});
  EXPECT_FALSE(fs::exists(shot)) << "nothing written after a failed script";
  const fs::path missingPose = dir / "load.json";
  testfiles::writeFile(missingPose, R"({"actions": [{"load": "/nonexistent/p.json"}]})");
  expectOneLineError(run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(missingPose.string())), dir),
                     {"action 0", "/nonexistent/p.json"});
  // No model where it is looked for: the command that builds one.
  testfiles::writeFile(dir / "empty.json", "{}");
  expectOneLineError(run(editorCommand(shellQuoted((dir / "nomodel.npz").string()) + " --script " +
                                shellQuoted((dir / "empty.json").string())), dir),
                     {"nomodel.npz", "build-model"});
  // A damaged model: named, with the command that rebuilds it.
  testfiles::writeFile(dir / "damaged.npz", testfiles::readFile(model).substr(0, 5000));
  expectOneLineError(run(editorCommand(shellQuoted((dir / "damaged.npz").string()) + " --script " +
                                shellQuoted((dir / "empty.json").string())), dir),
                     {"damaged.npz", "build-model"});
  // No display at all: says so and how to run headless.
  const auto nodisplay = run("env -u DISPLAY -u WAYLAND_DISPLAY " + shellQuoted(PANOMAN_EDITOR) +
                                 " " + shellQuoted(model), dir);
  EXPECT_EQ(nodisplay.exitCode, 2);
  EXPECT_NE(nodisplay.err.find("no display"), std::string::npos) << nodisplay.err;
  EXPECT_NE(nodisplay.err.find("xvfb-run"), std::string::npos) << nodisplay.err;
}

TEST(EditorCli, AnAutosaveOutlivesAKilledSessionAndACleanExitRemovesIt) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli");
  const fs::path autosave = dir / "autosave.json", script = dir / "long.json";
  // Set a slider, then idle for far longer than the test waits: `timeout -s KILL` ends it.
  testfiles::writeFile(script, R"({"actions": [{"set": "alpha.2", "value": 1.25}, {"wait": 100000}]})");
  const auto killed = run("timeout -s KILL 20 " + editorCommand(shellQuoted(model) + " --script " +
                              shellQuoted(script.string()) + " --autosave " +
                              shellQuoted(autosave.string()) + " --autosave-interval 0"),
                          dir);
  EXPECT_NE(killed.exitCode, 0);
  ASSERT_TRUE(fs::exists(autosave)) << "the autosave is left by a session that was killed";
  const PanoManModel m = loadModel(model);
  EXPECT_EQ(editor::loadSession(autosave.string(), m).doc.params.alpha[2], 1.25);
  // A session that ends normally removes its autosave.
  const fs::path quick = dir / "quick.json";
  testfiles::writeFile(quick, R"({"actions": [{"set": "alpha.2", "value": 0.5}, {"wait": 5}]})");
  const auto clean = run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(quick.string()) +
                                       " --autosave " + shellQuoted(autosave.string()) +
                                       " --autosave-interval 0"),
                         dir);
  EXPECT_EQ(clean.exitCode, 0) << clean.err;
  EXPECT_FALSE(fs::exists(autosave));
}

// Issue 19: IK handles in a scripted session on the --quick model: a hand pulled (the arm
// follows), then the pelvis lowered with the feet planted (the knees bend, the root moves).
TEST(EditorCli, DragsIkHandlesWithTheFeetPlanted) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli_ik");
  const PanoManModel m = loadModel(model);
  const fs::path pose = dir / "ik.json", stats = dir / "stats.json";
  nlohmann::json script = {{"window", {640, 480}},
                           {"actions",
                            {{{"ik", "hand_l"}, {"by", {0.1, 0.3, 0.15}}, {"frames", 6}},
                             {{"ik", "pelvis"}, {"by", {0.0, -0.1, 0.0}}, {"frames", 6}},
                             {{"save", pose.string()}}}}};
  const fs::path scriptPath = dir / "script.json";
  testfiles::writeFile(scriptPath, script.dump());
  const auto r =
      run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(scriptPath.string()) +
                        " --stats " + shellQuoted(stats.string())),
          dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const editor::SessionFile s = editor::loadSession(pose.string(), m);
  // The arm's chain turned; the pelvis went down by the drag, and the planted feet made the
  // knees bend (a knee's x is its flexion, positive bending it).
  ASSERT_TRUE(s.doc.jointsDeg.count("shoulder_l"));
  ASSERT_TRUE(s.doc.jointsDeg.count("knee_l"));
  ASSERT_TRUE(s.doc.jointsDeg.count("knee_r"));
  EXPECT_GT(s.doc.jointsDeg.at("knee_l").x(), 5.0);
  EXPECT_GT(s.doc.jointsDeg.at("knee_r").x(), 5.0);
  EXPECT_NEAR(s.doc.rootOffset_m.y(), -0.1, 0.01);
  const nlohmann::json st = nlohmann::json::parse(testfiles::readFile(stats));
  ASSERT_EQ(st["ik"].size(), 2u);
  EXPECT_EQ(st["ik"][0]["frames"].get<int>(), 6);
  EXPECT_GT(st["ik_fps"].get<double>(), 0.0);
  EXPECT_GT(st["ik_refined_s"].get<double>(), 0.0);

  // A handle the skeleton does not have, or both a point and an offset: one line, exit 2.
  const fs::path bad = dir / "bad.json";
  testfiles::writeFile(bad, R"({"actions": [{"ik": "tail", "by": [0, 0, 0]}]})");
  expectOneLineError(
      run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(bad.string())), dir),
      {"action 0", "ik", "hand_l"});
  testfiles::writeFile(bad, R"({"actions": [{"ik": "head", "by": [0, 0, 0], "to": [0, 1, 0]}]})");
  expectOneLineError(
      run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(bad.string())), dir),
      {"action 0", "'to'", "'by'"});
}

// Issue 19: a scripted posing session on the --quick model: a joint dragged, a library pose,
// a joint set, the pose mirrored, saved as a session and as a user pose; the stats hold the
// rotation's and the preset's timings.
TEST(EditorCli, PosesByJointsPresetsAndMirrors) {
  const std::string& model = quickModel();
  const fs::path dir = testfiles::freshScratch("editor_cli");
  const PanoManModel m = loadModel(model);
  const fs::path pose = dir / "joints.json", stats = dir / "stats.json", shot = dir / "joints.png",
                 library = dir / "poses";
  nlohmann::json script = {
      {"window", {800, 600}},
      {"actions",
       {{{"rotate_joint", "elbow_l"}, {"angles", {90, 0, 0}}, {"drag", true}, {"frames", 8}},
        {{"preset", "T-pose"}},
        {{"preset", "fist (left hand)"}, {"amount", 0.5}},
        {{"rotate_joint", "elbow_l"}, {"angles", {45, 0, 500}}},
        {{"skeleton", true}, {"xray", false}},
        {{"select_joint", "elbow_l"}},
        {{"mirror", "pose"}},
        {{"save", pose.string()}},
        {{"save_pose", "mirrored elbow"}}}}};
  const fs::path scriptPath = dir / "script.json";
  testfiles::writeFile(scriptPath, script.dump());
  const auto r =
      run("env PANOMAN_POSES=" + shellQuoted(library.string()) + " " +
              editorCommand(shellQuoted(model) + " --script " + shellQuoted(scriptPath.string()) +
                            " --screenshot " + shellQuoted(shot.string()) + " --stats " +
                            shellQuoted(stats.string())),
          dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_GT(foreground(readPng(shot.string()), 420).first, 0.03);

  // The pose file holds the joints: the mirror put the left elbow's angles (z clamped to the
  // elbow's limit, within +-10 degrees) on the right one.
  const editor::SessionFile s = editor::loadSession(pose.string(), m);
  ASSERT_EQ(s.doc.jointsDeg.count("elbow_r"), 1u);
  const Eigen::Vector3d e = s.doc.jointsDeg.at("elbow_r");
  EXPECT_EQ(e.x(), 45.0);
  EXPECT_GT(e.z(), 0.0);
  EXPECT_LT(e.z(), 500.0) << "clamped to the joint's limits";
  // The T-pose named every body joint, mirrored onto the other side.
  EXPECT_GT(s.doc.jointsDeg.size(), 10u);

  // The user pose: a preset file in the library folder with the same joints.
  const fs::path user = library / "mirrored_elbow.json";
  ASSERT_TRUE(fs::exists(user));
  const nlohmann::json u = nlohmann::json::parse(testfiles::readFile(user));
  EXPECT_EQ(u["name"], "mirrored elbow");
  EXPECT_EQ(u["joints"]["elbow_r"][0].get<double>(), 45.0);
  ASSERT_EQ(u["thumbnail"], "mirrored_elbow.png");
  const Picture thumb = readPng((library / "mirrored_elbow.png").string());
  EXPECT_GT(thumb.w, 0) << "the thumbnail beside the pose";

  // The stats: the joint drag's rates and refinement, the presets' times.
  const nlohmann::json st = nlohmann::json::parse(testfiles::readFile(stats));
  EXPECT_EQ(st["rotate"][0]["frames"].get<int>(), 8);
  EXPECT_GT(st["rotate_fps"].get<double>(), 0.0);
  // A drag of 8 frames may end before the first draft arrives on a loaded machine: the rate is
  // there, not necessarily positive; the refined mesh after the release always comes.
  ASSERT_TRUE(st["rotate_mesh_updates_per_s"].is_number());
  EXPECT_GE(st["rotate_mesh_updates_per_s"].get<double>(), 0.0);
  EXPECT_GT(st["rotate_refined_s"].get<double>(), 0.0);
  EXPECT_GT(st["preset_apply_s"].get<double>(), 0.0);
  EXPECT_EQ(st["preset_apply_s_each"].size(), 2u);

  // A joint the model does not have, a preset the library does not have: one line, exit 2.
  const fs::path bad = dir / "bad.json";
  testfiles::writeFile(bad, R"({"actions": [{"rotate_joint": "tail", "angles": [1, 2, 3]}]})");
  expectOneLineError(
      run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(bad.string())), dir),
      {"action 0", "rotate_joint", "tail"});
  testfiles::writeFile(bad, R"({"actions": [{"preset": "moonwalk"}]})");
  expectOneLineError(
      run(editorCommand(shellQuoted(model) + " --script " + shellQuoted(bad.string())), dir),
      {"action 0", "preset", "moonwalk"});
}
