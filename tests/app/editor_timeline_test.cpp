// The editor's timeline, GL-free (app/editor/keyframes.h, clip_player.h, timeline.h): keyframe
// interpolation, the keyframes in the session file, the timeline's script actions, and the
// player's frames of documents, on a small synthetic model. The clip's frames (a BVH on the
// template) are checked end to end in tests/app/editor_cli_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "app/editor/clip_player.h"
#include "app/editor/editor_app.h"
#include "app/editor/editor_script.h"
#include "app/editor/keyframes.h"
#include "app/editor/mesh_worker.h"
#include "app/editor/session_file.h"
#include "core/base/error.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
using namespace panoman::editor;
namespace fs = std::filesystem;
using testfiles::expectError;

namespace {

const PanoManModel& smallModel() { return testmodel::icosphereModel(); }

/// Two documents that differ in alpha, a beta, a shared handle and a handle of their own.
std::pair<EditorDoc, EditorDoc> twoDocs(const PanoManModel& m) {
  EditorDoc a = neutralDoc(m), b = neutralDoc(m);
  a.params.alpha[0] = -1.0;
  b.params.alpha[0] = 2.0;
  a.params.beta[kKindRa][kGroupBody][1] = 0.5;
  b.params.beta[kKindRa][kGroupBody][1] = -0.5;
  b.params.beta[kKindRl][kGroupFace][0] = 1.0;
  a.handles.push_back({3, Eigen::Vector3d(0, 0, 0)});
  b.handles.push_back({3, Eigen::Vector3d(1, 2, -4)});
  b.handles.push_back({9, Eigen::Vector3d(0.5, 0.5, 0.5)});
  return {a, b};
}

}  // namespace

TEST(Keyframes, JointsInterpolateAndAPoseByBetaIsNotBlendedWithOne) {
  const PanoManModel& m = smallModel();
  EditorDoc a = neutralDoc(m), b = neutralDoc(m), beta = neutralDoc(m);
  a.jointsDeg["elbow_l"] = {10, 0, 0};
  a.jointsDeg["knee_r"] = {40, 5, 0};
  a.rootOffset_m = {0, -0.1, 0};
  b.jointsDeg["elbow_l"] = {90, 20, -4};  // knee_r absent: at rest in b
  b.jointsDeg["hip_l"] = {-30, 0, 10};    // absent in a: at rest there
  b.rootOffset_m = {0.2, 0, 0};
  beta.params.beta[kKindRa][kGroupBody][0] = 1.0;
  std::vector<Keyframe> keys;
  insertKeyframe(keys, {0.0, a});
  insertKeyframe(keys, {2.0, b});
  insertKeyframe(keys, {4.0, beta});
  for (double w : {0.25, 0.5, 0.75}) {
    const EditorDoc d = interpolateKeyframes(keys, 2.0 * w);
    const auto angle = [&](const EditorDoc& doc, const char* n) {
      const auto it = doc.jointsDeg.find(n);
      return it == doc.jointsDeg.end() ? Eigen::Vector3d::Zero().eval() : it->second;
    };
    for (const char* n : {"elbow_l", "knee_r", "hip_l"}) {
      ASSERT_TRUE(d.jointsDeg.count(n)) << n;
      EXPECT_LE((d.jointsDeg.at(n) - ((1 - w) * angle(a, n) + w * angle(b, n))).norm(), 1e-12) << n;
    }
    EXPECT_LE((d.rootOffset_m - ((1 - w) * a.rootOffset_m + w * b.rootOffset_m)).norm(), 1e-12);
  }
  // Between a pose by joints and one by beta the nearer keyframe's pose decides.
  EXPECT_EQ(interpolateKeyframes(keys, 2.5).jointsDeg, b.jointsDeg);
  EXPECT_EQ(interpolateKeyframes(keys, 2.5).rootOffset_m, b.rootOffset_m);
  EXPECT_TRUE(interpolateKeyframes(keys, 3.5).jointsDeg.empty());
}

TEST(Keyframes, InterpolateLinearlyBetweenKeysAndHoldOutside) {
  const PanoManModel& m = smallModel();
  const auto docs2 = twoDocs(m);
  const EditorDoc &a = docs2.first, &b = docs2.second;
  std::vector<Keyframe> keys;
  insertKeyframe(keys, {3.0, b});
  insertKeyframe(keys, {1.0, a});
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[0].time_s, 1.0) << "kept sorted by time";
  // At the keys and outside them: the keyframes' own documents.
  EXPECT_TRUE(interpolateKeyframes(keys, 1.0) == a);
  EXPECT_TRUE(interpolateKeyframes(keys, 3.0) == b);
  EXPECT_TRUE(interpolateKeyframes(keys, 0.0) == a);
  EXPECT_TRUE(interpolateKeyframes(keys, 10.0) == b);
  // In between: every parameter and the shared handle's target on the straight line.
  for (double w : {0.25, 0.5, 0.75}) {
    const EditorDoc d = interpolateKeyframes(keys, 1.0 + 2.0 * w);
    EXPECT_NEAR(d.params.alpha[0], (1 - w) * a.params.alpha[0] + w * b.params.alpha[0], 1e-12);
    for (int k = 0; k < kModelKinds; ++k)
      for (int g = 0; g < kModelGroups; ++g)
        EXPECT_LE((d.params.beta[k][g] - ((1 - w) * a.params.beta[k][g] + w * b.params.beta[k][g]))
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-12);
    const auto shared = std::find_if(d.handles.begin(), d.handles.end(),
                                     [](const EditorHandle& h) { return h.vertex == 3; });
    ASSERT_NE(shared, d.handles.end());
    EXPECT_LE((shared->target - w * b.handles[0].target).norm(), 1e-12);
    // The handle only b has belongs to b once b is the nearer keyframe.
    const bool own = std::any_of(d.handles.begin(), d.handles.end(),
                                 [](const EditorHandle& h) { return h.vertex == 9; });
    EXPECT_EQ(own, w >= 0.5) << w;
  }
}

TEST(Keyframes, InsertMoveDeleteKeepThemSortedAndRejectBadInput) {
  const PanoManModel& m = smallModel();
  const auto docs2 = twoDocs(m);
  const EditorDoc &a = docs2.first, &b = docs2.second;
  std::vector<Keyframe> keys;
  insertKeyframe(keys, {0.0, a});
  insertKeyframe(keys, {2.0, b});
  EXPECT_EQ(insertKeyframe(keys, {2.0, a}), 1) << "a keyframe at the same time is replaced";
  EXPECT_EQ(keys.size(), 2u);
  EXPECT_TRUE(keys[1].doc == a);
  EXPECT_EQ(insertKeyframe(keys, {1.0, b}), 1);
  EXPECT_EQ(moveKeyframe(keys, 0, 5.0), 2) << "moved past the others";
  for (std::size_t i = 1; i < keys.size(); ++i) EXPECT_LT(keys[i - 1].time_s, keys[i].time_s);
  deleteKeyframe(keys, 0);
  EXPECT_EQ(keys.size(), 2u);
  expectError([&] { insertKeyframe(keys, {-1.0, a}); }, {"keyframe time"});
  expectError([&] { insertKeyframe(keys, {std::nan(""), a}); }, {"keyframe time"});
  expectError([&] { moveKeyframe(keys, 7, 1.0); }, {"no keyframe 7"});
  expectError([&] { deleteKeyframe(keys, -1); }, {"no keyframe -1"});
  std::vector<Keyframe> none;
  expectError([&] { interpolateKeyframes(none, 0.0); }, {"no keyframes"});
  expectError([&] { sampleKeyframes(keys, 0.0); }, {"fps"});
}

TEST(Keyframes, SamplingCoversTheKeysAtTheFps) {
  const PanoManModel& m = smallModel();
  const auto docs2 = twoDocs(m);
  const EditorDoc &a = docs2.first, &b = docs2.second;
  std::vector<Keyframe> keys;
  insertKeyframe(keys, {0.5, a});
  insertKeyframe(keys, {1.5, b});
  const std::vector<EditorDoc> docs = sampleKeyframes(keys, 10.0);
  ASSERT_EQ(docs.size(), 11u) << "0.5 s to 1.5 s at 10 fps, both ends";
  EXPECT_TRUE(docs.front() == a);
  EXPECT_TRUE(docs.back() == b);
  for (std::size_t k = 0; k < docs.size(); ++k)
    EXPECT_TRUE(docs[k] == interpolateKeyframes(keys, 0.5 + static_cast<double>(k) / 10.0));
  std::vector<Keyframe> one{{2.0, a}};
  EXPECT_EQ(sampleKeyframes(one, 30.0).size(), 1u);
}

TEST(SessionFile, RoundTripsKeyframesAndReadsFilesWithout) {
  const PanoManModel& m = smallModel();
  const fs::path dir = testfiles::freshScratch("editor_timeline");
  const auto docs2 = twoDocs(m);
  const EditorDoc &a = docs2.first, &b = docs2.second;
  SessionFile s;
  s.doc = a;
  insertKeyframe(s.keyframes, {0.0, a});
  insertKeyframe(s.keyframes, {1.25, b});
  const std::string path = (dir / "keys.json").string();
  saveSession(path, s, m);
  const SessionFile back = loadSession(path, m);
  EXPECT_TRUE(back.doc == a);
  ASSERT_EQ(back.keyframes.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.keyframes[i].time_s, s.keyframes[i].time_s);
    EXPECT_TRUE(back.keyframes[i].doc == s.keyframes[i].doc);
  }
  // A file without keyframes (as older editors wrote them) reads with none.
  SessionFile plain;
  plain.doc = b;
  const std::string old = (dir / "old.json").string();
  saveSession(old, plain, m);
  EXPECT_EQ(testfiles::readFile(old).find("keyframes"), std::string::npos);
  EXPECT_TRUE(loadSession(old, m).keyframes.empty());
  // Bad keyframes: one line naming the file and the keyframe.
  const std::string text = testfiles::readFile(path);
  auto variant = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    const fs::path p = dir / name;
    testfiles::writeFile(p, t);
    return p.string();
  };
  expectError([&] { loadSession(variant("time.json", "\"time_s\": 1.25", "\"time_s\": -2"), m); },
              {"time.json", "keyframe 1", "time_s"});
  expectError([&] { loadSession(variant("same.json", "\"time_s\": 1.25", "\"time_s\": 0.0"), m); },
              {"same.json", "keyframe 1", "repeats"});
  expectError([&] { loadSession(variant("notime.json", "\"time_s\": 1.25", "\"t\": 1.25"), m); },
              {"notime.json", "keyframe 1", "time_s"});
  const auto pose = text.find("\"pose\"");
  ASSERT_NE(pose, std::string::npos);
  const auto alpha = text.find("\"alpha\": [", pose);
  ASSERT_NE(alpha, std::string::npos);
  std::string t = text;
  t.replace(alpha, 10, "\"alpha\": [1,");
  testfiles::writeFile(dir / "kalpha.json", t);
  expectError([&] { loadSession((dir / "kalpha.json").string(), m); },
              {"kalpha.json", "keyframe 0", "'alpha'"});
}

TEST(EditorScript, ParsesTheTimelineActionsAndRejectsBadOnes) {
  const std::string ok = R"({"actions": [
    {"load_clip": "a.bvh", "fps": 24, "frames": "0:40"}, {"load_clip": "b.bvh"},
    {"wait_clip": 60}, {"frame": 3}, {"frame": true}, {"play": 1.5}, {"keyframe": 0.5},
    {"export_animation": "a.glb", "source": "keyframes"}, {"export_animation": "b.glb"},
    {"export_rig": "r.glb"}]})";
  const EditorScript s = parseEditorScript(ok, "ok.json");
  ASSERT_EQ(s.actions.size(), 10u);
  EXPECT_EQ(s.actions[0].verb, "load_clip");
  auto bad = [](const std::string& text, const std::vector<std::string>& parts) {
    expectError([&] { parseEditorScript(text, "s.json"); }, parts);
  };
  bad(R"({"actions": [{"load_clip": ""}]})", {"s.json", "action 0", "load_clip"});
  bad(R"({"actions": [{"load_clip": "a.bvh", "fps": 0}]})", {"action 0", "'fps'"});
  bad(R"({"actions": [{"load_clip": "a.bvh", "frames": "9:2"}]})", {"action 0", "frames"});
  bad(R"({"actions": [{"load_clip": "a.bvh", "frames": 4}]})", {"action 0", "frames"});
  bad(R"({"actions": [{"wait_clip": 0}]})", {"action 0", "wait_clip"});
  bad(R"({"actions": [{"frame": -1}]})", {"action 0", "'frame'"});
  bad(R"({"actions": [{"play": "long"}]})", {"action 0", "play"});
  bad(R"({"actions": [{"keyframe": -1}]})", {"action 0", "keyframe"});
  bad(R"({"actions": [{"export_animation": "a.obj"}]})", {"action 0", ".glb"});
  bad(R"({"actions": [{"export_animation": "a.glb", "source": "both"}]})", {"action 0", "source"});
  bad(R"({"actions": [{"export_rig": "a.glb", "source": "clip"}]})", {"action 0", "source"});
}

TEST(ClipPlayer, ComputesDocumentFramesAsTheWorkerDoesAndExportsThem) {
  const PanoManModel& m = smallModel();
  const auto docs2 = twoDocs(m);
  const EditorDoc &a = docs2.first, &b = docs2.second;
  EditorDoc c = a, d = b;  // without handles: the worker's plain evaluation
  c.handles.clear();
  d.handles.clear();
  std::vector<Keyframe> keys{{0.0, c}, {0.2, d}};
  const std::vector<EditorDoc> docs = sampleKeyframes(keys, 10.0);
  ClipPlayer player(m);
  EXPECT_EQ(player.status().source, ClipStatus::Source::None);
  EXPECT_EQ(player.nearestComputed(0), -1);
  player.loadDocuments(docs, 10.0);
  ASSERT_TRUE(player.waitDone(120.0));
  const ClipStatus st = player.status();
  EXPECT_TRUE(st.error.empty()) << st.error;
  ASSERT_EQ(st.total, 3);
  EXPECT_EQ(st.done, 3);
  MeshWorker worker(m);
  for (int k = 0; k < 3; ++k) {
    const std::shared_ptr<const Points> f = player.frame(k);
    ASSERT_TRUE(f);
    MeshRequest r;
    r.doc = docs[static_cast<std::size_t>(k)];
    r.refine = true;
    worker.submit(r);
    ASSERT_TRUE(worker.waitIdle(120.0));
    const std::optional<MeshResult> res = worker.take();
    ASSERT_TRUE(res);
    EXPECT_LE((*f - res->V).cwiseAbs().maxCoeff(), 1e-9) << "frame " << k;
    EXPECT_EQ(player.nearestComputed(k), k);
  }
  EXPECT_EQ(player.frame(3), nullptr);
  // The animation: one target and one key per frame.
  Points rest;
  const GlbOptions glb = player.animation("anim.glb", rest);
  ASSERT_EQ(glb.morphTargets.size(), 3u);
  ASSERT_TRUE(glb.animation.has_value());
  EXPECT_EQ(glb.animation->times_s.size(), 3u);
  EXPECT_EQ(rest.rows(), m.numVertices());
  // A new source starts again (a new generation); the destructor stops it mid-job without
  // waiting for the rest.
  const std::uint64_t generation = player.status().generation;
  player.loadDocuments(std::vector<EditorDoc>(200, d), 10.0);
  EXPECT_GT(player.status().generation, generation);
  // Nothing to export from a player without a source.
  const ClipPlayer idle(m);
  expectError([&] { idle.animation("anim.glb", rest); }, {"anim.glb", "no clip or keyframes"});
}

TEST(ClipPlayer, RejectsBadClipsAtOnce) {
  const PanoManModel& m = smallModel();
  ClipPlayer player(m);
  const Eigen::VectorXd alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  expectError(
      [&] {
        player.loadClip({"/nonexistent/walk.bvh", 30, ""}, alpha);
      },
      {"/nonexistent/walk.bvh"});
  expectError(
      [&] {
        player.loadClip({"/nonexistent/walk.bvh", 0, ""}, alpha);
      },
      {"walk.bvh", "fps"});
  expectError([&] { player.loadDocuments({}, 30); }, {"keyframes"});
  EXPECT_EQ(player.status().source, ClipStatus::Source::None) << "nothing was started";
}
