// End-to-end: the editor's timeline (issue 20) under Xvfb on the shared --quick model — a few
// frames of a CMU clip computed in the background, scrubbed, played, keyframed, exported as the
// clip's and the keyframes' glTF animations and as the rigged avatar (each passing the Khronos
// glTF-Validator), the keyframes saved in the session, and the timeline's --stats keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/editor/session_file.h"
#include "core/model/model.h"
#include "tests/support/display.h"
#include "tests/support/files.h"
#include "tests/support/glb_file.h"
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

testproc::Result runEditor(const std::string& model, const nlohmann::json& script,
                           const fs::path& dir, const std::string& extra = "") {
  static int n = 0;
  const fs::path path = dir / ("script" + std::to_string(n++) + ".json");
  testfiles::writeFile(path, script.dump());
  return run(testdisplay::displayPrefix() + shellQuoted(PANOMAN_EDITOR) + " " + shellQuoted(model) +
                 " --script " + shellQuoted(path.string()) + extra,
             dir);
}

using testglb::glbJson;

/// The animation's eyes: nodes eye_l and eye_r under the body, each keyed by translation,
/// rotation and scale on the body's key times (the export goes through animationGlb).
void expectKeyedEyes(const nlohmann::json& g) {
  ASSERT_EQ(g["animations"].size(), 1u);
  const auto& anim = g["animations"][0];
  for (const char* eye : {"eye_l", "eye_r"}) {
    SCOPED_TRACE(eye);
    int node = -1;
    for (std::size_t i = 0; i < g["nodes"].size(); ++i)
      if (g["nodes"][i].value("name", "") == eye) node = static_cast<int>(i);
    ASSERT_GE(node, 0);
    const auto& children = g["nodes"][0]["children"];
    EXPECT_NE(std::find(children.begin(), children.end(), node), children.end());
    int channels = 0;
    for (const auto& c : anim["channels"]) {
      if (c["target"]["node"] != node) continue;
      ++channels;
      EXPECT_EQ(anim["samplers"][c["sampler"].get<int>()]["input"], anim["samplers"][0]["input"]);
    }
    EXPECT_EQ(channels, 3);
  }
}

const char* kClip = "/usr/share/assimp/models/BVH/01_01.bvh";

}  // namespace

TEST(EditorTimelineCli, ClipFramesScrubPlayKeyframeAndExport) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = testfiles::freshScratch("editor_timeline_cli");
  const fs::path clipGlb = dir / "clip.glb", keysGlb = dir / "keys.glb", rigGlb = dir / "rig.glb",
                 session = dir / "session.json", stats = dir / "stats.json";
  // BVH frames 0..23 at 120 Hz resampled at 30 fps: frames 0, 4, ..., 20.
  const nlohmann::json script = {
      {"window", {800, 600}},
      {"actions",
       {{{"load_clip", kClip}, {"fps", 30}, {"frames", "0:24"}},
        {{"wait_clip", 300}},
        {{"frame", 3}},
        {{"frame", 5}},
        {{"play", 0.5}},
        {{"keyframe", 0}},
        {{"set", "alpha.0"}, {"value", 1.0}},
        {{"keyframe", 0.1}},
        {{"export_animation", clipGlb.string()}, {"source", "clip"}},
        {{"export_animation", keysGlb.string()}, {"source", "keyframes"}},
        {{"export_rig", rigGlb.string()}},
        {{"save", session.string()}}}}};
  const auto r = runEditor(model, script, dir, " --stats " + shellQuoted(stats.string()));
  ASSERT_EQ(r.exitCode, 0) << r.err;

  // Every export passes the validator with no error and no warning.
  const auto v = run(shellQuoted(PANOMAN_NODE) + " " + shellQuoted(PANOMAN_GLTF_VALIDATOR) + " " +
                         shellQuoted(clipGlb.string()) + " " + shellQuoted(keysGlb.string()) + " " +
                         shellQuoted(rigGlb.string()),
                     dir);
  EXPECT_EQ(v.exitCode, 0) << v.out << v.err;
  testgltf::expectCleanReports(v.out, 3);

  // The clip: one target and one key per frame, at the clip's rate.
  const nlohmann::json clip = glbJson(clipGlb);
  EXPECT_EQ(clip["meshes"][0]["primitives"][0]["targets"].size(), 6u);
  EXPECT_EQ(clip["meshes"][0]["extras"]["fps"], 30);
  ASSERT_EQ(clip["animations"].size(), 1u);
  const auto& input = clip["accessors"][clip["animations"][0]["samplers"][0]["input"].get<int>()];
  EXPECT_EQ(input["count"], 6);
  expectKeyedEyes(clip);
  // The keyframes: 0 s to 0.1 s at the default 30 fps, both ends.
  const nlohmann::json keys = glbJson(keysGlb);
  EXPECT_EQ(keys["meshes"][0]["primitives"][0]["targets"].size(), 4u);
  expectKeyedEyes(keys);
  // The avatar: a skin on the model's skeleton.
  const nlohmann::json rig = glbJson(rigGlb);
  const PanoManModel m = loadModel(model);
  ASSERT_EQ(rig["skins"].size(), 1u);
  EXPECT_EQ(rig["skins"][0]["joints"].size(), static_cast<std::size_t>(m.numJoints()));

  // The session holds the two keyframes, the second with the changed shape.
  const editor::SessionFile s = editor::loadSession(session.string(), m);
  ASSERT_EQ(s.keyframes.size(), 2u);
  EXPECT_EQ(s.keyframes[0].doc.params.alpha[0], 0.0);
  EXPECT_EQ(s.keyframes[1].doc.params.alpha[0], 1.0);
  EXPECT_DOUBLE_EQ(s.keyframes[1].time_s, 0.1);

  // The stats: playback from computed frames (never faster than the clip's rate), a scrub time,
  // the background rate.
  const nlohmann::json st = nlohmann::json::parse(testfiles::readFile(stats));
  ASSERT_TRUE(st.contains("playback_fps")) << st.dump();
  EXPECT_GT(st["playback_fps"].get<double>(), 0.0);
  EXPECT_LE(st["playback_fps"].get<double>(), 30.0 * 1.25);
  ASSERT_TRUE(st.contains("scrub_s")) << st.dump();
  EXPECT_GE(st["scrub_s"].get<double>(), 0.0);
  EXPECT_EQ(st["scrub_s_all"].size(), 2u) << "both frame actions were of computed frames";
  EXPECT_EQ(st["clip_frames"], 6);
  EXPECT_GT(st["clip_frames_per_s"].get<double>(), 0.0);
}

TEST(EditorTimelineCli, BadTimelineActionsAreReportedWithOneLine) {
  const std::string model = testmodel::sharedQuickModel();
  const fs::path dir = testfiles::freshScratch("editor_timeline_cli_bad");
  const auto expectOneLine = [](const testproc::Result& r, const std::vector<std::string>& parts) {
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << p << " in " << r.err;
  };
  expectOneLine(runEditor(model, {{"actions", {{{"frame", 2}}}}}, dir),
                {"action 0", "no clip or keyframes"});
  expectOneLine(
      runEditor(model, {{"actions", {{{"load_clip", (dir / "none.bvh").string()}}}}}, dir),
      {"action 0", "none.bvh"});
  expectOneLine(
      runEditor(model, {{"actions", {{{"load_clip", kClip}, {"frames", "100000:100010"}}}}}, dir),
      {"action 0", "01_01.bvh", "frames"});
  const fs::path out = dir / "none.glb";
  expectOneLine(runEditor(model, {{"actions", {{{"export_animation", out.string()}}}}}, dir),
                {"action 0", "none.glb"});
  EXPECT_FALSE(fs::exists(out)) << "nothing written";
}
