// MakeHuman readers (core/io/makehuman.h): rejections on small hand-written inputs, invariants
// on the real assets in assets/makehuman, the macro model against the template, and the compact
// form's round trip (core/io/makehuman_assets.h).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/io/bvh.h"
#include "core/base/error.h"
#include "core/io/makehuman.h"
#include "core/io/makehuman_assets.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"

namespace fs = std::filesystem;
using namespace panoman;

namespace {

const std::string kMhDir = std::string(PANOMAN_ASSETS_DIR) + "/makehuman";

/// The compact assets, loaded once for the tests that read them.
const MakeHumanAssets& assets() {
  static const MakeHumanAssets a = loadMakeHumanAssets(kMhDir);
  return a;
}

void expectRejected(const std::function<void()>& f, const std::string& part) {
  testfiles::expectError(f, {"in.x", part});
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// .target

TEST(MhTarget, ParsesSortsAndSkipsComments) {
  const MhTarget t = parseMhTarget("# header\n\n5 .1 -.2 0.3\r\n2 1 2 3 # tail\n", "in.x", 10);
  ASSERT_EQ(t.indices.size(), 2u);
  EXPECT_EQ(t.indices[0], 2);
  EXPECT_EQ(t.indices[1], 5);
  EXPECT_FLOAT_EQ(t.offsets(0, 2), 3.0f);
  EXPECT_FLOAT_EQ(t.offsets(1, 1), -0.2f);
}

TEST(MhTarget, RejectsBadLines) {
  expectRejected([] { parseMhTarget("1 2 3\n", "in.x"); }, "in.x:1");
  expectRejected([] { parseMhTarget("1 2 3 4 5\n", "in.x"); }, "fields");
  expectRejected([] { parseMhTarget("-1 0 0 0\n", "in.x"); }, "negative");
  expectRejected([] { parseMhTarget("1.5 0 0 0\n", "in.x"); }, "not an integer");
  expectRejected([] { parseMhTarget("10 0 0 0\n", "in.x", 10); }, "out of range");
  expectRejected([] { parseMhTarget("1 nan 0 0\n", "in.x"); }, "finite");
  expectRejected([] { parseMhTarget("1 inf 0 0\n", "in.x"); }, "finite");
  expectRejected([] { parseMhTarget("1 1e39 0 0\n", "in.x"); }, "overflows");
  expectRejected([] { parseMhTarget("1 0 0 0\n2 0 0 0\n1 1 1 1\n", "in.x"); }, "in.x:3");
}

// ------------------------------------------------------------------------------------------------
// base.obj

TEST(MhBaseMesh, KeepsGroupsAndUvCorners) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "g a\ns off\nf 1/1 2/2 3/3 4/4\ng b\nf 2 5 3\ng a\nf 1/1 2/2 3/3\n";
  const MhBaseMesh m = parseMhBaseMesh(obj, "in.x");
  EXPECT_EQ(m.positions.rows(), 5);
  EXPECT_EQ(m.uvs.rows(), 4);
  ASSERT_EQ(m.faceCount(), 3);
  EXPECT_EQ(m.faceStart[1] - m.faceStart[0], 4);
  EXPECT_EQ(m.cornerUv[3], 3);
  EXPECT_EQ(m.cornerUv[m.faceStart[1]], -1);
  ASSERT_EQ(m.groups.size(), 2u);
  EXPECT_EQ(m.groups[0].faces, (std::vector<int>{0, 2}));
  EXPECT_EQ(m.groups[1].vertices, (std::vector<int>{1, 2, 4}));
}

TEST(MhBaseMesh, RejectsBadStatements) {
  const std::string v = "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\n";
  expectRejected([&] { parseMhBaseMesh(v + "f 1 2 4\n", "in.x"); }, "out of range");
  expectRejected([&] { parseMhBaseMesh(v + "f 1 2 -1\n", "in.x"); }, "positive");
  expectRejected([&] { parseMhBaseMesh(v + "f 1/1 2/2 3/2\n", "in.x"); }, "UV index 2");
  expectRejected([&] { parseMhBaseMesh(v + "f 1/1 2 3\n", "in.x"); }, "mixes");
  expectRejected([&] { parseMhBaseMesh(v + "f 1 2\n", "in.x"); }, "3 or 4");
  expectRejected([&] { parseMhBaseMesh(v + "f 1 2 2\n", "in.x"); }, "repeats");
  expectRejected([&] { parseMhBaseMesh(v + "v 1 nan 0\n", "in.x"); }, "in.x:5");
  expectRejected([&] { parseMhBaseMesh(v + "curv 1 2\n", "in.x"); }, "unknown");
  expectRejected([&] { parseMhBaseMesh(v + "g\n", "in.x"); }, "group name");
  expectRejected([] { parseMhBaseMesh("# nothing\n", "in.x"); }, "no vertices");
}

TEST(MhBaseMesh, RealBaseMeshHasTheTemplateBodyFirst) {
  const MhBaseMesh& m = assets().base;
  ASSERT_EQ(m.positions.rows(), kMhBaseVertexCount);
  const int body = m.groupIndex("body");
  ASSERT_GE(body, 0);
  const std::vector<int>& v = m.groups[body].vertices;
  ASSERT_EQ(static_cast<int>(v.size()), kMhBodyVertexCount);
  EXPECT_EQ(v.front(), 0);
  EXPECT_EQ(v.back(), kMhBodyVertexCount - 1);
  for (const MhGroup& g : m.groups) {
    const bool helper = g.name.starts_with("helper-") || g.name.starts_with("joint-");
    EXPECT_TRUE(helper || g.name == "body") << g.name;
    if (helper) {
      EXPECT_GE(g.vertices.front(), kMhBodyVertexCount) << g.name;
    }
  }
  for (const int uv : m.cornerUv) {
    ASSERT_GE(uv, 0);
    ASSERT_LT(uv, m.uvs.rows());
  }
}

// ------------------------------------------------------------------------------------------------
// .mhskel

namespace {
const std::string kSkel = R"({"name": "s", "joints": {"a": [0], "b": [1, 2], "c": [2]},
  "planes": {"p": ["a", "b", "c"]},
  "bones": {"root": {"head": "a", "tail": "b", "parent": null, "rotation_plane": "p",
                     "reference": null},
            "child": {"head": "b", "tail": "c", "parent": "root", "rotation_plane": "p",
                      "reference": null}}})";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  s.replace(s.find(from), from.size(), to);
  return s;
}
}  // namespace

TEST(MhSkeleton, ParsesBonesJointsAndPlanes) {
  const MhSkeleton s = parseMhSkeleton(kSkel, "in.x", 3);
  ASSERT_EQ(s.bones.size(), 2u);
  EXPECT_EQ(s.bones[1].parentIndex, 0);
  EXPECT_EQ(s.bones[0].parentIndex, -1);
  Points V(3, 3);
  V << 0, 0, 0, 2, 0, 0, 4, 2, 0;
  EXPECT_TRUE(s.jointPosition("b", V).isApprox(Eigen::Vector3d(3, 1, 0)));
}

TEST(MhSkeleton, RejectsBadSkeletons) {
  expectRejected([] { parseMhSkeleton(kSkel, "in.x", 2); }, "out of range");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "[1, 2]", "[1, -2]"), "in.x"); },
                 "negative");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "[1, 2]", "[1, 2.5]"), "in.x"); },
                 "integer");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "[1, 2]", "[]"), "in.x"); }, "at least");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"parent\": \"root\"", "\"parent\": \"x\""),
                                      "in.x"); },
                 "not a bone");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"parent\": null", "\"parent\": \"child\""),
                                      "in.x"); },
                 "cycle");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"tail\": \"c\"", "\"tail\": \"z\""),
                                      "in.x"); },
                 "joint 'z'");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"tail\": \"c\"", "\"tail\": 3"), "in.x"); },
                 "string");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"name\": \"s\",", "\"bones\": {},"),
                                      "in.x"); },
                 "twice");
  expectRejected([] { parseMhSkeleton(replaced(kSkel, "\"joints\"", "\"joint\""), "in.x"); },
                 "missing key 'joints'");
  expectRejected([] { parseMhSkeleton("{\"bones\": ", "in.x"); }, "not valid JSON");
}

TEST(MhSkeleton, RealSkeletonIsATreeOnTheBaseMesh) {
  const MhSkeleton& s = assets().skeleton;
  ASSERT_EQ(s.bones.size(), 163u);
  int roots = 0;
  for (const MhBone& b : s.bones) roots += b.parentIndex < 0;
  EXPECT_EQ(roots, 1);
  // Every bone's head and tail is a point of the base mesh.
  const Points& V = assets().base.positions;
  for (const MhBone& b : s.bones) {
    EXPECT_TRUE(s.jointPosition(b.head, V).allFinite()) << b.name;
    EXPECT_TRUE(s.jointPosition(b.tail, V).allFinite()) << b.name;
  }
}

// ------------------------------------------------------------------------------------------------
// .mhw

TEST(MhWeights, DenseInfluencesAreNormalisedTopK) {
  const MhWeights w = parseMhWeights(
      R"({"weights": {"a": [[0, 0.5], [1, 0.2]], "b": [[0, 0.3], [1, 0.6]], "c": [[0, 0.2]]}})",
      "in.x", 3);
  const MhInfluences inf = denseInfluences(w, {"c", "b", "a"}, 3, 2);
  ASSERT_EQ(inf.bone.size(), 6u);
  EXPECT_EQ(inf.bone[0], 2);  // vertex 0: a (0.5), b (0.3)
  EXPECT_EQ(inf.bone[1], 1);
  EXPECT_FLOAT_EQ(inf.weight[0] + inf.weight[1], 1.0f);
  EXPECT_FLOAT_EQ(inf.weight[0], 0.625f);
  EXPECT_EQ(inf.bone[4], -1);  // vertex 2: unweighted
  EXPECT_EQ(inf.weight[4], 0.0f);
  testfiles::expectError([&] { denseInfluences(w, {"a", "b"}, 3, 2); }, {"'c'", "skeleton"});
}

TEST(MhWeights, RejectsBadWeights) {
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[0, -0.1]]}})", "in.x"); }, ">= 0");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[0, 1e999]]}})", "in.x"); }, "in.x");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[5, 0.1]]}})", "in.x", 5); },
                 "out of range");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[-1, 0.1]]}})", "in.x"); },
                 "negative");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[1, 0.1], [1, 0.2]]}})", "in.x"); },
                 "twice");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [[1, "x"]]}})", "in.x"); }, "pairs");
  expectRejected([] { parseMhWeights(R"({"weights": {"a": [], "a": []}})", "in.x"); }, "twice");
  expectRejected([] { parseMhWeights(R"({"weight": {}})", "in.x"); }, "missing key");
}

TEST(MhWeights, RealWeightsCoverEveryBodyVertex) {
  const MakeHumanAssets& a = assets();
  std::vector<std::string> names;
  for (const MhBone& b : a.skeleton.bones) names.push_back(b.name);
  const MhInfluences inf = denseInfluences(a.weights, names, kMhBaseVertexCount, 4);
  for (int v = 0; v < kMhBodyVertexCount; ++v) {
    float sum = 0;
    for (int k = 0; k < 4; ++k) sum += inf.weight[v * 4 + k];
    ASSERT_NEAR(sum, 1.0f, 1e-5f) << "vertex " << v;
    ASSERT_GE(inf.bone[v * 4], 0);
  }
}

// ------------------------------------------------------------------------------------------------
// modeling_modifiers.json

TEST(MhModifiers, ParsesTargetsAndMacroVariables) {
  const MhModifiers m = parseMhModifiers(
      R"([{"group": "head", "modifiers": [{"target": "head-age", "min": "decr", "max": "incr"},
          {"target": "head-oval"}]},
          {"group": "macrodetails", "modifiers": [{"macrovar": "Gender"}]}])",
      "in.x");
  EXPECT_EQ(m.targetPaths(),
            (std::vector<std::string>{"head/head-age-decr", "head/head-age-incr", "head/head-oval"}));
  EXPECT_EQ(m.macroVariables(), std::vector<std::string>{"Gender"});
  expectRejected([] { parseMhModifiers(R"([{"group": "g", "modifiers": [{"target": "t", "min": "a"}]}])", "in.x"); },
                 "together");
  expectRejected([] { parseMhModifiers(R"([{"group": "g", "modifiers": [{"macrovar": "A", "target": "t"}]}])", "in.x"); },
                 "exactly one");
  expectRejected([] { parseMhModifiers(R"([{"group": "g", "modifiers": [{"tar": "t"}]}])", "in.x"); },
                 "unknown key");
  expectRejected([] { parseMhModifiers(R"({"group": "g"})", "in.x"); }, "array");
}

TEST(MhModifiers, RealFileHasTheMacroVariables) {
  const std::vector<std::string> vars = assets().modifiers.macroVariables();
  for (const char* v : {"Gender", "Age", "African", "Asian", "Caucasian", "Muscle", "Weight", "Height"})
    EXPECT_NE(std::find(vars.begin(), vars.end(), v), vars.end()) << v;
}

// ------------------------------------------------------------------------------------------------
// BVH

TEST(MhBvh, ReadsMakeHumanMotionsOnTheDefaultSkeleton) {
  const MakeHumanAssets& a = assets();
  for (const char* rel : {"poses/tpose.bvh", "poses/benchmark.bvh", "poseunits/face-poseunits.bvh"}) {
    const BvhMotion m = readBvh(a.path(rel));
    int known = 0;
    for (const BvhJoint& j : m.joints) known += a.skeleton.boneIndex(j.name) >= 0;
    EXPECT_GE(known, 163) << rel;
    // The conversion is C (0.1 x) on every posed joint: check it on the first frame.
    const BvhMotion y = mhBvhToYUpMetres(m);
    const BvhPose p = forwardKinematics(m, 0), q = forwardKinematics(y, 0);
    for (Eigen::Index j = 0; j < p.positions.rows(); ++j) {
      const Eigen::Vector3d c(0.1 * p.positions(j, 0), 0.1 * p.positions(j, 2),
                              -0.1 * p.positions(j, 1));
      ASSERT_LT((q.positions.row(j).transpose() - c).norm(), 1e-9) << rel << " joint " << j;
    }
  }
}

TEST(MhBvh, RestJointsLieNearTheSkeletonsJoints) {
  // The BVH offsets differ by up to ~2 cm from the default human's joints (README of the
  // assets' source); with the wrong axes or units they would be decimetres off.
  const MakeHumanAssets& a = assets();
  const BvhMotion y = mhBvhToYUpMetres(readBvh(a.path("poseunits/face-poseunits.bvh")));
  const BvhPose rest = forwardKinematics(y, -1);
  const Points V = 0.1 * applyMhTargets(a.base.positions, a.targets,
                                        mhMacroTargetWeights(MhMacroParameters{}));
  const int root = a.skeleton.boneIndex(y.joints[0].name);
  ASSERT_GE(root, 0);
  const Eigen::Vector3d shift = a.skeleton.jointPosition(a.skeleton.bones[root].head, V) -
                                rest.positions.row(0).transpose();
  for (std::size_t j = 0; j < y.joints.size(); ++j) {
    const int b = a.skeleton.boneIndex(y.joints[j].name);
    if (b < 0) continue;
    const Eigen::Vector3d head = a.skeleton.jointPosition(a.skeleton.bones[b].head, V);
    EXPECT_LT((rest.positions.row(j).transpose() + shift - head).norm(), 0.04) << y.joints[j].name;
  }
}

// ------------------------------------------------------------------------------------------------
// Macro model

TEST(MhMacro, WeightsArePartitionsOfUnity) {
  for (const double age : {0.0, 0.1, 0.1875, 0.3, 0.5, 0.8, 1.0}) {
    MhMacroParameters p;
    p.age = age;
    p.gender = 0.3;
    p.muscle = 0.2;
    p.weight = 0.9;
    p.african = 2;  // shares are normalised
    p.asian = 0;
    p.caucasian = 1;
    EXPECT_THROW(mhMacroTargetWeights(p), Error);  // 2 is outside [0, 1]
    p.african = 1;
    for (const double height : {0.0, 0.2, 0.5, 0.7, 1.0}) {
      p.height = height;
      double universal = 0, ethnic = 0, minHeight = 0, maxHeight = 0;
      for (const auto& [name, w] : mhMacroTargetWeights(p)) {
        EXPECT_GT(w, 0) << name;
        if (name.find("/height/") != std::string::npos)
          (name.ends_with("-minheight") ? minHeight : maxHeight) += w;
        else
          (name.find("universal") != std::string::npos ? universal : ethnic) += w;
        EXPECT_EQ(name.find("/asian-"), std::string::npos);
      }
      EXPECT_NEAR(universal, 1.0, 1e-12) << age;
      EXPECT_NEAR(ethnic, 1.0, 1e-12) << age;
      // The height targets weigh as much as the distance from 0.5, on one side only.
      EXPECT_NEAR(minHeight, std::max(0.0, 1 - 2 * height), 1e-12) << height;
      EXPECT_NEAR(maxHeight, std::max(0.0, 2 * height - 1), 1e-12) << height;
    }
    p.height = 1.5;
    EXPECT_THROW(mhMacroTargetWeights(p), Error);
  }
  EXPECT_DOUBLE_EQ(mhAgeYears(0.5), 25);
  EXPECT_DOUBLE_EQ(mhAgeYears(0.1875), 10);
  for (const double years : {1.0, 5.0, 10.0, 40.0, 90.0})
    EXPECT_NEAR(mhAgeYears(mhAgeFromYears(years)), years, 1e-12);
}

TEST(MhMacro, EveryMacroTargetExists) {
  for (const double g : {0.0, 1.0})
    for (const double age : {0.0, 0.1875, 0.5, 1.0})
      for (const double m : {0.0, 0.5, 1.0}) {
        MhMacroParameters p;
        p.gender = g;
        p.age = age;
        p.muscle = m;
        p.weight = 1 - m;
        for (const double height : {0.0, 1.0}) {
          p.height = height;
          for (const auto& [name, w] : mhMacroTargetWeights(p))
            EXPECT_TRUE(assets().targets.contains(name)) << name;
        }
      }
}

TEST(MhMacro, DefaultHumanIsTheTemplate) {
  const MakeHumanAssets& a = assets();
  const Points shaped =
      applyMhTargets(a.base.positions, a.targets, mhMacroTargetWeights(MhMacroParameters{}));
  const Points metres = mhToTemplateMetres(shaped);
  const TriMesh tmpl = loadTemplate();
  ASSERT_EQ(tmpl.V.rows(), kMhBodyVertexCount);
  const double worst =
      (metres.topRows(kMhBodyVertexCount) - tmpl.V).rowwise().norm().maxCoeff();
  EXPECT_LT(worst, 1e-3);
  const double bare =
      (mhToTemplateMetres(a.base.positions).topRows(kMhBodyVertexCount) - tmpl.V)
          .rowwise().norm().maxCoeff();
  EXPECT_GT(bare, 10 * worst);  // the default targets matter
  testfiles::expectError([&] { applyMhTargets(a.base.positions, {}, {{"x", 1.0}}); }, {"'x'"});
}

// ------------------------------------------------------------------------------------------------
// The compact form

TEST(MakeHumanAssets, ImportRoundTripsAFixtureFolder) {
  const fs::path dir = testfiles::freshScratch("makehuman");
  const fs::path data = dir / "data", out = dir / "out";
  fs::create_directories(data / "3dobjs");
  fs::create_directories(data / "targets" / "macrodetails");
  fs::create_directories(data / "rigs");
  fs::create_directories(data / "modifiers");
  const std::string obj =
      "# base\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\ng body\n"
      "f 1/1 2/2 3/3\ng joint-a\nf 1/1 3/3 4/3\n";
  testfiles::writeFile(data / "3dobjs" / "base.obj", obj);
  const std::string t1 = "# a target\n0 .026 .154 -.166\n3 .027 .154 -.162\n";
  const std::string t2 = "2 -1.5e-3 0 7\n";
  testfiles::writeFile(data / "targets" / "macrodetails" / "a-b.target", t1);
  testfiles::writeFile(data / "targets" / "c.target", t2);
  testfiles::writeFile(data / "targets" / "empty.target", "# nothing moves\n");
  testfiles::writeFile(data / "rigs" / "default.mhskel", kSkel);
  testfiles::writeFile(data / "rigs" / "default_weights.mhw",
                       R"({"weights": {"root": [[0, 1.0]], "child": [[1, 0.5], [2, 0.5]]}})");
  testfiles::writeFile(data / "modifiers" / "modeling_modifiers.json",
                       R"([{"group": "macrodetails", "modifiers": [{"macrovar": "Age"}]}])");
  int calls = 0;
  const MhImportSummary s =
      importMakeHuman(data.string(), out.string(), [&](const std::string&, int, int) { ++calls; });
  EXPECT_EQ(s.targetCount, 3);
  EXPECT_EQ(s.vertexCount, 4);
  EXPECT_GT(calls, 0);
  const MakeHumanAssets a = loadMakeHumanAssets(out.string());
  ASSERT_EQ(a.targets.size(), 3u);
  for (const auto& [name, text] :
       {std::pair{"macrodetails/a-b", t1}, std::pair{"c", t2}, std::pair{"empty", std::string()}}) {
    const MhTarget parsed = parseMhTarget(text, name, 4);
    const MhTarget& loaded = a.targets.at(name);
    EXPECT_EQ(loaded.indices, parsed.indices) << name;
    EXPECT_EQ(loaded.offsets, parsed.offsets) << name;
  }
  EXPECT_EQ(testfiles::readFile(out / "3dobjs" / "base.obj"), obj);
  EXPECT_EQ(a.skeleton.bones.size(), 2u);

  // A bad file anywhere: nothing is written.
  const fs::path out2 = dir / "out2";
  testfiles::writeFile(data / "targets" / "bad.target", "9 0 0 0\n");
  testfiles::expectError([&] { importMakeHuman(data.string(), out2.string()); },
                         {"bad.target:1", "out of range"});
  EXPECT_FALSE(fs::exists(out2));
}

TEST(MakeHumanAssets, TargetsNpzRejectsDamage) {
  std::map<std::string, MhTarget> t{{"a", parseMhTarget("1 0 0 0\n3 1 1 1\n", "t")}};
  NpzArchive ok = mhTargetsToNpz(t);
  EXPECT_NO_THROW(mhTargetsFromNpz(ok, "in.x", 4));
  testfiles::expectError([&] { mhTargetsFromNpz(ok, "in.x", 3); }, {"in.x", "a/indices"});
  NpzArchive missing = ok;
  missing.erase("a/offsets");
  testfiles::expectError([&] { mhTargetsFromNpz(missing, "in.x", 4); }, {"in.x", "a/offsets"});
  NpzArchive unsorted = ok;
  unsorted["a/indices"] = NpyArray::fromInt32(std::vector<std::int32_t>{3, 1});
  testfiles::expectError([&] { mhTargetsFromNpz(unsorted, "in.x", 4); }, {"in.x", "increase"});
  NpzArchive stray = ok;
  stray["b"] = NpyArray::scalarInt32(1);
  testfiles::expectError([&] { mhTargetsFromNpz(stray, "in.x", 4); }, {"in.x", "'b'"});
}

TEST(MakeHumanAssets, LoaderNamesAMissingFolder) {
  testfiles::expectError([] { loadMakeHumanAssets("/nonexistent/mh"); },
                         {"/nonexistent/mh", "import-makehuman"});
}
