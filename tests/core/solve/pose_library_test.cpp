// The pose library (core/solve/pose_library.h): the built-in presets, applying and blending,
// the preset file and the user folder.
#include "core/solve/pose_library.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <set>

#include "core/io/template_mesh.h"
#include "core/rig/fold_free.h"
#include "core/rig/pose_sampler.h"
#include "tests/support/files.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

const PoseLibrary& builtins() {
  static const PoseLibrary lib = [] {
    BuiltinPoseOptions o;
    o.assetsDir = PANOMAN_ASSETS_DIR;
    return builtinPoseLibrary(templateRig(), o);
  }();
  return lib;
}

double angleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

}  // namespace

TEST(PoseLibrary, BuiltinsAreNamedOnceAndHoldWhatTheIssueAsks) {
  const PoseLibrary& lib = builtins();
  std::set<std::string> names;
  for (const PosePreset& p : lib.presets) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name;
    EXPECT_FALSE(p.jointsDeg.empty()) << p.name;
    EXPECT_EQ(p.name.find("01_03"), std::string::npos);  // the held-out clip
  }
  for (const char* n :
       {"A-pose (rest)", "T-pose", "MakeHuman T-pose", "MakeHuman benchmark", "sitting", "kneeling",
        "reaching", "contrapposto", "fist (left hand)", "point (right hand)", "pinch (left hand)",
        "ok (right hand)", "spread (left hand)", "relaxed (right hand)"})
    EXPECT_NE(lib.find(n), nullptr) << n;
  int mocap = 0;
  for (const PosePreset& p : lib.presets) mocap += p.category == "mocap";
  if (fs::exists("/usr/share/assimp/models/BVH/01_01.bvh")) {
    EXPECT_EQ(mocap, 24);
  }
}

TEST(PoseLibrary, RecordedPosesAreTonedWhereTheSkinningFolds) {
  if (!fs::exists("/usr/share/assimp/models/BVH/01_01.bvh")) GTEST_SKIP() << "no assimp BVH clips";
  BuiltinPoseOptions o;
  o.assetsDir = PANOMAN_ASSETS_DIR;
  o.toneFolds = false;
  const PoseLibrary raw = builtinPoseLibrary(templateRig(), o);
  const TemplateRig& rig = templateRig();
  const std::vector<JointAxes> axes = jointAxes(rig.skin.joints);
  auto folds = [&](const PosePreset& p) {
    const Points V = skinMesh(rig.skin, rig.mesh.V, applyPreset(rig.skin.joints, axes, p, {}));
    return foldedEdgeList(rig.topo, rig.mesh.V, V, FoldFreeOptions{}.minRestCos).size();
  };
  std::size_t before = 0, after = 0;
  ASSERT_EQ(raw.presets.size(), builtins().presets.size());
  for (std::size_t i = 0; i < raw.presets.size(); ++i) {
    const PosePreset &r = raw.presets[i], &t = builtins().presets[i];
    ASSERT_EQ(r.name, t.name);
    const std::size_t fr = folds(r), ft = folds(t);
    EXPECT_LE(ft, fr) << r.name;  // toning never adds a fold
    if (r.category != "mocap" && r.name.rfind("MakeHuman", 0) != 0) {
      EXPECT_EQ(r.jointsDeg, t.jointsDeg) << r.name;  // poses made here are not toned
    }
    before += fr;
    after += ft;
  }
  EXPECT_GT(before, 0u);  // the recorded poses fold under our skinning as they are
  EXPECT_LT(after, before);
}

TEST(PoseLibrary, TheTPoseHoldsTheArmsLevelAndBothTPosesAgree) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  for (const char* name : {"T-pose", "MakeHuman T-pose"}) {
    const SkeletonPose pose = applyPreset(joints, axes, *builtins().find(name), {});
    const Points J = posedJoints(joints, pose);
    for (const char* side : {"_l", "_r"}) {
      const auto sh =
          std::find(joints.names.begin(), joints.names.end(), std::string("shoulder") + side) -
          joints.names.begin();
      const auto wr =
          std::find(joints.names.begin(), joints.names.end(), std::string("wrist") + side) -
          joints.names.begin();
      const Eigen::Vector3d arm = (J.row(wr) - J.row(sh)).transpose().normalized();
      EXPECT_GT(std::abs(arm.x()), 0.95) << name << side;  // sideways, within 18 degrees
    }
  }
}

TEST(PoseLibrary, ApplyingSetsOnlyTheNamedJointsAndBlendingInterpolates) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  std::mt19937_64 rng(2);
  const SkeletonPose start = sampleBodyPose(joints, anatomicalFrames(joints), rng, 0.5);
  const PosePreset& fist = *builtins().find("fist (left hand)");
  const SkeletonPose full = applyPreset(joints, axes, fist, start, 1.0);
  const SkeletonPose half = applyPreset(joints, axes, fist, start, 0.5);
  const SkeletonPose none = applyPreset(joints, axes, fist, start, 0.0);
  for (std::size_t j = 0; j < joints.names.size(); ++j) {
    const bool named = fist.jointsDeg.count(joints.names[j]) > 0;
    if (!named) {
      EXPECT_LT(angleBetween(full.local[j], start.local[j]), 1e-12) << joints.names[j];
      continue;
    }
    const Eigen::Matrix3d want = rotationFromAngles(axes[j], fist.jointsDeg.at(joints.names[j]));
    EXPECT_LT(angleBetween(full.local[j], want), 1e-9);
    EXPECT_LT(angleBetween(none.local[j], start.local[j]), 1e-9);
    EXPECT_NEAR(angleBetween(half.local[j], start.local[j]),
                0.5 * angleBetween(want, start.local[j]), 1e-9);
  }
}

TEST(PoseLibrary, PresetFilesRoundTripAndUserPosesJoinTheLibrary) {
  const fs::path dir = testfiles::freshScratch("pose_library");
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  PosePreset p = *builtins().find("contrapposto");
  p.name = "my pose / 2";
  p.thumbnail = "my_pose.png";
  const std::string path = saveUserPose(dir.string(), p);
  EXPECT_EQ(fs::path(path).filename(), "my_pose___2.json");
  const PosePreset back = parsePosePreset(testfiles::readFile(path), path);
  EXPECT_EQ(back.name, p.name);
  EXPECT_EQ(back.thumbnail, p.thumbnail);
  ASSERT_EQ(back.jointsDeg.size(), p.jointsDeg.size());
  for (const auto& [name, d] : p.jointsDeg) EXPECT_EQ(back.jointsDeg.at(name), d) << name;
  PoseLibrary lib = builtins();
  const std::size_t before = lib.presets.size();
  addUserPoses(lib, dir.string());
  addUserPoses(lib, dir.string());  // the same name replaces
  EXPECT_EQ(lib.presets.size(), before + 1);
  EXPECT_EQ(lib.find("my pose / 2")->category, "user");
  addUserPoses(lib, (dir / "missing").string());
  EXPECT_EQ(lib.presets.size(), before + 1);
  // The stored angles give the pose back.
  const SkeletonPose a = applyPreset(joints, axes, p, {}), b = applyPreset(joints, axes, back, {});
  for (std::size_t j = 0; j < a.local.size(); ++j)
    EXPECT_LT(angleBetween(a.local[j], b.local[j]), 1e-12);
}

TEST(PoseLibrary, BetaPresetsJoinTheLibraryOncePerName) {
  PoseLibrary lib = builtins();
  const std::size_t before = lib.presets.size();
  BetaPreset smile;
  smile.name = "smile";
  smile.beta = {{"beta.face.rl.0", 1.0}, {"beta.face.ra.0", -1.0}};
  addBetaPresets(lib, {smile, smile});
  ASSERT_EQ(lib.presets.size(), before + 1);
  const PosePreset* p = lib.find("smile");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->category, "face");
  EXPECT_TRUE(p->isBeta());
  EXPECT_TRUE(p->jointsDeg.empty());
  EXPECT_FALSE(builtins().presets[0].isBeta());
}

TEST(PoseLibrary, RejectsMalformedPresetFiles) {
  const std::string ok =
      R"({"format": "panoman-pose-preset", "version": 1, "name": "a", "joints": {}})";
  EXPECT_EQ(parsePosePreset(ok, "p.json").category, "user");
  for (const auto& [text, part] : std::vector<std::pair<std::string, std::string>>{
           {"{", "not JSON"},
           {"[]", "not a JSON object"},
           {R"({"format": "panoman-pose", "version": 1, "name": "a", "joints": {}})", "format"},
           {R"({"format": "panoman-pose-preset", "version": 2, "name": "a", "joints": {}})",
            "version"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "", "joints": {}})", "name"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a"})", "joints"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a", "joints": {},
               "extra": 1})",
            "unknown key 'extra'"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a",
               "joints": {"elbow": [1, 2, 3]}})",
            "unknown joint 'elbow'"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a",
               "joints": {"elbow_l": [1, 2]}})",
            "[x, y, z]"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a",
               "joints": {"elbow_l": [1, "2", 3]}})",
            "[x, y, z]"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a", "joints": {},
               "thumbnail": "../x.png"})",
            "thumbnail"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a", "joints": {},
               "thumbnail": "x.jpg"})",
            "thumbnail"},
           // A name with a line break in it (a JSON escape) stays on the message's one line.
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a", "joints": {},
               "v\rsion": 1})",
            "unknown key 'v?sion'"},
           {R"({"format": "panoman-pose-preset", "version": 1, "name": "a",
               "joints": {"elbow\n_l": [1, 2, 3]}})",
            "unknown joint 'elbow?_l'"}}) {
    const std::string& body = text;  // clang 14 cannot capture a structured binding
    testfiles::expectError([&] { parsePosePreset(body, "p.json"); }, {"p.json", part});
  }
}
