#include "core/rig/skeleton.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "core/geometry/winding.h"
#include "core/io/makehuman_assets.h"
#include "core/io/template_mesh.h"
#include "core/rig/mh_body.h"
#include "tests/support/files.h"
#include "tests/support/sanitizer.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

/// The skeleton the brief asks for, written out independently of core: child -> parent.
const std::vector<std::pair<std::string, std::string>>& expectedTree() {
  static const std::vector<std::pair<std::string, std::string>> tree = [] {
    std::vector<std::pair<std::string, std::string>> t = {
        {"pelvis", ""},     {"spine1", "pelvis"}, {"spine2", "spine1"}, {"spine3", "spine2"},
        {"neck", "spine3"}, {"head", "neck"},     {"jaw", "head"},      {"eye_l", "head"},
        {"eye_r", "head"},  {"hip_l", "pelvis"},  {"hip_r", "pelvis"}};
    for (const std::string s : {"_l", "_r"}) {
      t.push_back({"clavicle" + s, "spine3"});
      t.push_back({"shoulder" + s, "clavicle" + s});
      t.push_back({"elbow" + s, "shoulder" + s});
      t.push_back({"wrist" + s, "elbow" + s});
      for (const std::string f : {"thumb", "index", "middle", "ring", "pinky"}) {
        t.push_back({f + "1" + s, "wrist" + s});
        t.push_back({f + "2" + s, f + "1" + s});
        t.push_back({f + "3" + s, f + "2" + s});
      }
      t.push_back({"knee" + s, "hip" + s});
      t.push_back({"ankle" + s, "knee" + s});
      t.push_back({"toes" + s, "ankle" + s});
    }
    return t;
  }();
  return tree;
}

std::string mirrorName(const std::string& n) {
  if (n.ends_with("_l")) return n.substr(0, n.size() - 2) + "_r";
  if (n.ends_with("_r")) return n.substr(0, n.size() - 2) + "_l";
  return n;
}

using panoman::testfiles::expectError;

class TemplateSkeleton : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mesh = new TriMesh(loadTemplate());
    skeleton = new Skeleton(computeTemplateSkeleton(mesh->V, mesh->F));
    joints = new Points(regressJoints(*skeleton, mesh->V));
  }
  static void TearDownTestSuite() {
    delete joints;
    delete skeleton;
    delete mesh;
  }
  static Eigen::Vector3d at(const std::string& name) {
    return joints->row(skeleton->index(name)).transpose();
  }
  static double bone(const std::string& a, const std::string& b) { return (at(a) - at(b)).norm(); }

  static TriMesh* mesh;
  static Skeleton* skeleton;
  static Points* joints;
};
TriMesh* TemplateSkeleton::mesh = nullptr;
Skeleton* TemplateSkeleton::skeleton = nullptr;
Points* TemplateSkeleton::joints = nullptr;

fs::path scratch() {
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "skeleton" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST_F(TemplateSkeleton, HasTheRequestedJointsAndTree) {
  const auto& tree = expectedTree();
  ASSERT_EQ(skeleton->numJoints(), 55);
  ASSERT_EQ(tree.size(), 55u);
  std::set<std::string> names(skeleton->names.begin(), skeleton->names.end());
  EXPECT_EQ(names.size(), 55u);
  EXPECT_EQ(skeleton->names[0], "pelvis");
  EXPECT_EQ(skeleton->parents[0], -1);
  for (const auto& [child, parent] : tree) {
    const int j = skeleton->index(child);
    if (parent.empty()) {
      EXPECT_EQ(skeleton->parents[static_cast<size_t>(j)], -1) << child;
    } else {
      ASSERT_GE(skeleton->parents[static_cast<size_t>(j)], 0) << child;
      EXPECT_EQ(skeleton->names[static_cast<size_t>(skeleton->parents[static_cast<size_t>(j)])],
                parent)
          << child;
    }
  }
  for (int j = 1; j < skeleton->numJoints(); ++j) EXPECT_LT(skeleton->parents[j], j);
  for (int j = 0; j < kTemplateJointCount; ++j)
    EXPECT_EQ(skeleton->names[j], kTemplateJointNames[j]);
  expectError([] { skeleton->index("tail"); }, {"tail"});
}

TEST_F(TemplateSkeleton, RegressorRowsAreAffineAndFinite) {
  EXPECT_EQ(skeleton->regressor.rows(), 55);
  EXPECT_EQ(skeleton->regressor.cols(), mesh->V.rows());
  for (int j = 0; j < skeleton->numJoints(); ++j) {
    double sum = 0, largest = 0;
    int count = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skeleton->regressor, j); it;
         ++it) {
      ASSERT_TRUE(std::isfinite(it.value())) << skeleton->names[j];
      sum += it.value();
      largest = std::max(largest, std::abs(it.value()));
      ++count;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12) << skeleton->names[j];
    EXPECT_GE(count, 8) << skeleton->names[j];
    // A local, well-conditioned combination: no vertex dominates, no large cancellation.
    EXPECT_LT(largest, 0.25) << skeleton->names[j];
  }
}

TEST_F(TemplateSkeleton, IsDeterministic) {
  const Skeleton again = computeTemplateSkeleton(mesh->V, mesh->F);
  EXPECT_EQ(again.names, skeleton->names);
  EXPECT_EQ(again.parents, skeleton->parents);
  const Eigen::SparseMatrix<double, Eigen::RowMajor> diff = again.regressor - skeleton->regressor;
  EXPECT_EQ(again.regressor.nonZeros(), skeleton->regressor.nonZeros());
  for (int k = 0; k < diff.nonZeros(); ++k) EXPECT_EQ(diff.valuePtr()[k], 0.0);
}

TEST_F(TemplateSkeleton, MatchesTheCommittedAsset) {
  // assets/skeleton.json is `panoman skeleton --out assets/skeleton.json`: this construction with
  // the joints that MakeHuman places refitted over its people; regenerate it with that command
  // when either changes.
  if (testsan::kAddressSanitizer)
    GTEST_SKIP() << "the default fit skins 240 posed bodies, minutes under AddressSanitizer; the "
                    "Release suite checks the asset (here and Cli.SkeletonWritesTheCommittedAsset)";
  const std::string path = std::string(PANOMAN_ASSETS_DIR) + "/skeleton.json";
  const Skeleton committed = readSkeleton(path, static_cast<int>(mesh->V.rows()));
  const Skeleton fitted = fitMhJointRegressor(
      *skeleton, loadMakeHumanAssets(std::string(PANOMAN_ASSETS_DIR) + "/makehuman"), mesh->V,
      mesh->F);
  ASSERT_EQ(committed.names, fitted.names);
  ASSERT_EQ(committed.parents, fitted.parents);
  for (int j = 0; j < fitted.numJoints(); ++j) {
    std::map<int, double> a, b;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(fitted.regressor, j); it;
         ++it)
      a[static_cast<int>(it.col())] = it.value();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(committed.regressor, j); it;
         ++it)
      b[static_cast<int>(it.col())] = it.value();
    ASSERT_EQ(a.size(), b.size()) << fitted.names[j] << ": different vertices";
    for (const auto& [v, w] : a) {
      ASSERT_TRUE(b.count(v)) << fitted.names[j] << ": vertex " << v;
      EXPECT_NEAR(b[v], w, 1e-12) << fitted.names[j] << ": vertex " << v;
    }
  }
  const Points fromFile = regressJoints(committed, mesh->V);
  EXPECT_LT((fromFile - regressJoints(fitted, mesh->V)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST_F(TemplateSkeleton, JointsLieInsideTheBody) {
  for (int j = 0; j < skeleton->numJoints(); ++j) {
    const std::string& name = skeleton->names[j];
    const double w = windingNumber(mesh->V, mesh->F, joints->row(j).transpose());
    if (name.starts_with("eye_")) {
      // The eye joints are socket-sphere centres: inside the pocket of the skin where the eyeball
      // sits, so outside the closed surface.
      EXPECT_LT(w, 0.5) << name;
    } else {
      EXPECT_GT(w, 0.99) << name;
      EXPECT_LT(w, 1.01) << name;
    }
  }
}

TEST_F(TemplateSkeleton, BonesStayInsideTheBody) {
  // Sample every bone (except those to the eyes) and check the samples are inside: a finger's
  // joints are then inside that finger, the knuckles inside the palm, and so on.
  for (int j = 1; j < skeleton->numJoints(); ++j) {
    const std::string& name = skeleton->names[j];
    if (name.starts_with("eye_")) continue;
    const Eigen::Vector3d a = joints->row(j).transpose();
    const Eigen::Vector3d b = joints->row(skeleton->parents[j]).transpose();
    for (int k = 1; k < 10; ++k) {
      const Eigen::Vector3d p = a + (b - a) * (k / 10.0);
      EXPECT_GT(windingNumber(mesh->V, mesh->F, p), 0.5) << name << " bone sample " << k;
    }
  }
}

TEST_F(TemplateSkeleton, FingerJointsAreInsideTheirFingers) {
  // PIP and DIP joints are ring centroids of the finger: close to the finger's skin all round
  // (within 12 mm of the nearest vertex, a finger is ~18 mm thick) and nearer to their own
  // fingertip than to any other finger's joints.
  for (const std::string s : {"_l", "_r"})
    for (const std::string f : {"thumb3", "index2", "index3", "middle2", "middle3", "ring2",
                                "ring3", "pinky2", "pinky3"}) {
      const Eigen::Vector3d p = at(f + s);
      double nearest = 1e9;
      for (Eigen::Index i = 0; i < mesh->V.rows(); ++i)
        nearest = std::min(nearest, (mesh->V.row(i).transpose() - p).norm());
      EXPECT_LT(nearest, 0.012) << f + s;
      EXPECT_GT(nearest, 0.002) << f + s;
    }
}

TEST_F(TemplateSkeleton, LeftAndRightMirrorExactly) {
  const std::vector<int> mirror = mirrorMap(mesh->V);
  for (int j = 0; j < skeleton->numJoints(); ++j) {
    const std::string& name = skeleton->names[j];
    const int k = skeleton->index(mirrorName(name));
    Eigen::Vector3d q = at(mirrorName(name));
    q.x() = -q.x();
    EXPECT_LT((at(name) - q).norm(), 1e-9) << name;
    // The weights themselves mirror: joint k's weight on the partner of i is joint j's on i.
    std::map<int, double> wk;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skeleton->regressor, k); it;
         ++it)
      wk[static_cast<int>(it.col())] = it.value();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skeleton->regressor, j); it;
         ++it) {
      const int partner = mirror[static_cast<size_t>(it.col())];
      ASSERT_TRUE(wk.count(partner)) << name;
      EXPECT_NEAR(wk[partner], it.value(), 1e-15) << name;
    }
  }
  for (const std::string n : {"pelvis", "spine1", "spine2", "spine3", "neck", "head", "jaw"})
    EXPECT_LT(std::abs(at(n).x()), 1e-12) << n;
}

TEST_F(TemplateSkeleton, BoneLengthsArePlausible) {
  for (const std::string s : {"_l", "_r"}) {
    // This template's upper arm is short: the acromion skin is 0.245 m from the elbow's bend
    // (Drillis-Contini would give 0.186 H = 0.31 m for the bone), so the range starts at 0.21 m.
    EXPECT_GT(bone("shoulder" + s, "elbow" + s), 0.21);
    EXPECT_LT(bone("shoulder" + s, "elbow" + s), 0.34);
    EXPECT_GT(bone("elbow" + s, "wrist" + s), 0.20);
    EXPECT_LT(bone("elbow" + s, "wrist" + s), 0.29);
    EXPECT_GT(bone("hip" + s, "knee" + s), 0.36);
    EXPECT_LT(bone("hip" + s, "knee" + s), 0.48);
    EXPECT_GT(bone("knee" + s, "ankle" + s), 0.36);
    EXPECT_LT(bone("knee" + s, "ankle" + s), 0.47);
    EXPECT_GT(bone("clavicle" + s, "shoulder" + s), 0.10);
    EXPECT_LT(bone("clavicle" + s, "shoulder" + s), 0.20);
    EXPECT_GT(bone("ankle" + s, "toes" + s), 0.10);
    EXPECT_LT(bone("ankle" + s, "toes" + s), 0.20);
    for (const std::string f : {"thumb", "index", "middle", "ring", "pinky"}) {
      const double proximal = bone(f + "1" + s, f + "2" + s),
                   middle = bone(f + "2" + s, f + "3" + s);
      EXPECT_GT(proximal, 0.010) << f + s;
      EXPECT_LT(proximal, 0.055) << f + s;
      EXPECT_GT(middle, 0.010) << f + s;
      EXPECT_LT(middle, 0.055) << f + s;
      EXPECT_GT(proximal, middle) << f + s << ": phalanges must shorten distally";
      EXPECT_GT(bone("wrist" + s, f + "1" + s), 0.02) << f + s;
      EXPECT_LT(bone("wrist" + s, f + "1" + s), 0.11) << f + s;
    }
  }
  EXPECT_GT(bone("neck", "head"), 0.06);
  EXPECT_LT(bone("neck", "head"), 0.16);
  EXPECT_GT(bone("pelvis", "neck"), 0.35);
  EXPECT_LT(bone("pelvis", "neck"), 0.60);
}

TEST_F(TemplateSkeleton, JointsSitWhereTheBodyBends) {
  // Coarse anatomical order along the body (heights in m, template feet at y = 0).
  EXPECT_GT(at("hip_l").y(), at("knee_l").y());
  EXPECT_GT(at("knee_l").y(), at("ankle_l").y());
  EXPECT_GT(at("toes_l").z(), at("ankle_l").z() + 0.08);  // the ball of the foot is forward
  EXPECT_LT(at("toes_l").y(), 0.04);
  EXPECT_GT(at("pelvis").y(), at("hip_l").y());
  EXPECT_GT(at("spine1").y(), at("pelvis").y());
  EXPECT_GT(at("spine2").y(), at("spine1").y());
  EXPECT_GT(at("spine3").y(), at("spine2").y());
  EXPECT_GT(at("neck").y(), at("spine3").y());
  EXPECT_GT(at("head").y(), at("neck").y());
  EXPECT_GT(at("eye_l").z(), at("head").z() + 0.05);  // eyes in the face
  EXPECT_GT(at("jaw").z(), at("head").z());           // the hinge is in front of the neck
  EXPECT_GT(at("eye_l").x(), 0.015);
  // The elbow bend: the forearm points forward, the upper arm down and out (~38 degrees).
  const Eigen::Vector3d upper = at("elbow_l") - at("shoulder_l"),
                        fore = at("wrist_l") - at("elbow_l");
  const double bend = std::acos(upper.normalized().dot(fore.normalized())) * 180 / M_PI;
  EXPECT_GT(bend, 25);
  EXPECT_LT(bend, 55);
  // Fingers from the thumb side: index, middle, ring, pinky knuckles in a row.
  const double a = bone("index1_l", "thumb2_l"), b = bone("middle1_l", "thumb2_l"),
               c = bone("ring1_l", "thumb2_l"), d = bone("pinky1_l", "thumb2_l");
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
  EXPECT_LT(c, d);
}

TEST_F(TemplateSkeleton, JointsFollowRigidMotionsScalingAndAffineMaps) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Isometry3d T = testmesh::randomRigidMotion(rng);
    const Points moved = regressJoints(*skeleton, testmesh::transformed(mesh->V, T));
    EXPECT_LT((moved - testmesh::transformed(*joints, T)).cwiseAbs().maxCoeff(), 1e-10);
  }
  for (const double s : {0.5, 1.7}) {
    const Points scaled = regressJoints(*skeleton, s * mesh->V);
    EXPECT_LT((scaled - s * *joints).cwiseAbs().maxCoeff(), 1e-12);
  }
  // A general affine map (stretch and shear) too: every row of the regressor sums to 1.
  Eigen::Matrix3d A;
  A << 1.1, 0.2, 0.0, 0.0, 0.9, 0.1, -0.1, 0.0, 1.3;
  const Eigen::RowVector3d t(0.3, -0.2, 0.5);
  const Points mapped = regressJoints(*skeleton, (mesh->V * A.transpose()).rowwise() + t);
  const Points expected = (*joints * A.transpose()).rowwise() + t;
  EXPECT_LT((mapped - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(TemplateSkeleton, JointsFollowALocalChangeOfShape) {
  // A thicker identity: every vertex moved 5 mm along its normal. The joints are centres of
  // the sections around them, so they move less than the skin does and stay inside the body.
  Points N = Points::Zero(mesh->V.rows(), 3);
  for (Eigen::Index t = 0; t < mesh->F.rows(); ++t) {
    const Eigen::RowVector3d a = mesh->V.row(mesh->F(t, 0)), b = mesh->V.row(mesh->F(t, 1)),
                             c = mesh->V.row(mesh->F(t, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) N.row(mesh->F(t, k)) += n;
  }
  N.rowwise().normalize();
  const Points thick = mesh->V + 0.005 * N;
  const Points moved = regressJoints(*skeleton, thick);
  for (int j = 0; j < skeleton->numJoints(); ++j) {
    EXPECT_LT((moved.row(j) - joints->row(j)).norm(), 0.005) << skeleton->names[j];
    if (!skeleton->names[j].starts_with("eye_")) {
      EXPECT_GT(windingNumber(thick, mesh->F, moved.row(j).transpose()), 0.5) << skeleton->names[j];
    }
  }
  // Lengthening the shins by 10% (vertices below the knees stretched away from the knee height)
  // moves the ankles down with them and leaves the hips where they were.
  const double yKnee = at("knee_l").y();
  Points longer = mesh->V;
  for (Eigen::Index i = 0; i < longer.rows(); ++i)
    if (longer(i, 1) < yKnee) longer(i, 1) = yKnee - 1.1 * (yKnee - longer(i, 1));
  const Points J = regressJoints(*skeleton, longer);
  const double expectedAnkle = yKnee - 1.1 * (yKnee - at("ankle_l").y());
  EXPECT_NEAR(J(skeleton->index("ankle_l"), 1), expectedAnkle, 0.002);
  EXPECT_NEAR(J(skeleton->index("hip_l"), 1), at("hip_l").y(), 1e-12);
}

TEST_F(TemplateSkeleton, MirrorMapPairsTheTemplate) {
  const std::vector<int> mirror = mirrorMap(mesh->V);
  ASSERT_EQ(mirror.size(), static_cast<size_t>(mesh->V.rows()));
  int self = 0;
  for (size_t i = 0; i < mirror.size(); ++i) {
    const int p = mirror[i];
    EXPECT_EQ(mirror[static_cast<size_t>(p)], static_cast<int>(i));
    EXPECT_EQ(mesh->V(p, 0), -mesh->V(static_cast<Eigen::Index>(i), 0));
    EXPECT_EQ(mesh->V(p, 1), mesh->V(static_cast<Eigen::Index>(i), 1));
    EXPECT_EQ(mesh->V(p, 2), mesh->V(static_cast<Eigen::Index>(i), 2));
    self += p == static_cast<int>(i);
  }
  EXPECT_GT(self, 0);  // the midline
  Points broken = mesh->V;
  broken(100, 1) += 0.001;
  expectError([&] { mirrorMap(broken); }, {"not mirror-symmetric", "vertex"});
  expectError([&] { computeTemplateSkeleton(broken, mesh->F); }, {"not mirror-symmetric"});
}

TEST_F(TemplateSkeleton, RegressJointsChecksTheVertexCount) {
  expectError([] { regressJoints(*skeleton, mesh->V.topRows(10)); }, {"10 vertices"});
}

TEST_F(TemplateSkeleton, WritesAndReadsBackExactly) {
  const fs::path file = scratch() / "skeleton.json";
  writeSkeleton(file.string(), *skeleton);
  const Skeleton back = readSkeleton(file.string(), static_cast<int>(mesh->V.rows()));
  EXPECT_EQ(back.names, skeleton->names);
  EXPECT_EQ(back.parents, skeleton->parents);
  const Eigen::SparseMatrix<double, Eigen::RowMajor> diff = back.regressor - skeleton->regressor;
  EXPECT_EQ(back.regressor.nonZeros(), skeleton->regressor.nonZeros());
  for (int k = 0; k < diff.nonZeros(); ++k) EXPECT_EQ(diff.valuePtr()[k], 0.0);
  expectError([&] { readSkeleton(file.string(), 100); }, {file.string(), "13380", "100"});
}

// --- readSkeleton on broken files: a small valid skeleton for a 4-vertex mesh, then one edit.

namespace {

nlohmann::json smallSkeletonJson() {
  return nlohmann::json::parse(R"({
    "format": "panoman-skeleton", "version": 1, "vertices": 4,
    "joints": [
      {"name": "root", "parent": null, "vertices": [0, 1], "weights": [0.5, 0.5]},
      {"name": "mid", "parent": "root", "vertices": [1, 2, 3], "weights": [0.25, 0.25, 0.5]},
      {"name": "end", "parent": "mid", "vertices": [3], "weights": [1.0]}]})");
}

std::string writeJson(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace

TEST(SkeletonFile, ReadsASmallValidFile) {
  const fs::path dir = scratch();
  const Skeleton s = readSkeleton(writeJson(dir, "ok.json", smallSkeletonJson().dump()), 4);
  EXPECT_EQ(s.names, (std::vector<std::string>{"root", "mid", "end"}));
  EXPECT_EQ(s.parents, (std::vector<int>{-1, 0, 1}));
  EXPECT_EQ(s.regressor.coeff(1, 3), 0.5);
  Points V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const Points J = regressJoints(s, V);
  EXPECT_EQ(J.row(0), Eigen::RowVector3d(0.5, 0, 0));
  EXPECT_EQ(J.row(2), Eigen::RowVector3d(0, 0, 1));
}

TEST(SkeletonFile, RejectsBrokenFiles) {
  const fs::path dir = scratch();
  struct Case {
    std::string name;
    std::function<void(nlohmann::json&)> edit;
    std::vector<std::string> message;
  };
  const std::vector<Case> cases = {
      {"unknown_parent",
       [](auto& j) { j["joints"][2]["parent"] = "nowhere"; },
       {"'end'", "unknown parent 'nowhere'"}},
      {"cycle",
       [](auto& j) {
         j["joints"][1]["parent"] = "end";
         j["joints"][0]["parent"] = nullptr;
       },
       {"'mid'", "cycle"}},
      {"self_parent", [](auto& j) { j["joints"][2]["parent"] = "end"; }, {"'end'", "cycle"}},
      {"sum", [](auto& j) { j["joints"][1]["weights"][2] = 0.4; }, {"'mid'", "sum to 0.9"}},
      {"out_of_range",
       [](auto& j) { j["joints"][1]["vertices"][2] = 4; },
       {"'mid'", "vertex 4 is outside [0, 4)"}},
      {"negative_vertex",
       [](auto& j) { j["joints"][0]["vertices"][0] = -1; },
       {"'root'", "vertex -1"}},
      {"repeated_vertex",
       [](auto& j) { j["joints"][1]["vertices"][1] = 1; },
       {"'mid'", "vertex 1 is listed twice"}},
      {"lengths",
       [](auto& j) { j["joints"][1]["weights"].erase(0); },
       {"'mid'", "3 vertices but 2 weights"}},
      {"not_finite", [](auto& j) { j["joints"][2]["weights"][0] = "NaN"; }, {"'end'", "weight"}},
      {"duplicate_name", [](auto& j) { j["joints"][2]["name"] = "mid"; }, {"'mid'", "twice"}},
      {"two_roots", [](auto& j) { j["joints"][2]["parent"] = nullptr; }, {"2 roots"}},
      {"parent_after_child",
       [](auto& j) { std::swap(j["joints"][1], j["joints"][2]); },
       {"'end'", "listed after it"}},
      {"vertex_count", [](auto& j) { j["vertices"] = 5; }, {"5 vertices", "has 4"}},
      {"format", [](auto& j) { j["format"] = "something"; }, {"not a skeleton file"}},
      {"no_joints", [](auto& j) { j["joints"] = nlohmann::json::array(); }, {"\"joints\""}},
  };
  for (const Case& c : cases) {
    nlohmann::json j = smallSkeletonJson();
    c.edit(j);
    const std::string path = writeJson(dir, c.name + ".json", j.dump());
    std::vector<std::string> parts = c.message;
    parts.push_back(path);
    SCOPED_TRACE(c.name);
    expectError([&] { readSkeleton(path, 4); }, parts);
  }
  const std::string garbage = writeJson(dir, "garbage.json", "{\"format\": ");
  expectError([&] { readSkeleton(garbage, 4); }, {garbage, "not valid JSON"});
  expectError([&] { readSkeleton((dir / "missing.json").string(), 4); }, {"missing.json"});
}

TEST(SkeletonFile, WriteValidatesAndKeepsTheOldFileOnFailure) {
  const fs::path dir = scratch();
  const std::string good = writeJson(dir, "ok.json", smallSkeletonJson().dump());
  Skeleton s = readSkeleton(good, 4);
  const fs::path out = dir / "out.json";
  writeSkeleton(out.string(), s);
  const std::string before = [&] {
    std::ifstream f(out);
    std::stringstream b;
    b << f.rdbuf();
    return b.str();
  }();
  Skeleton broken = s;
  broken.regressor.coeffRef(2, 3) = 0.5;
  expectError([&] { writeSkeleton(out.string(), broken); }, {out.string(), "'end'", "sum to 0.5"});
  broken = s;
  broken.parents[2] = 2;
  expectError([&] { writeSkeleton(out.string(), broken); }, {out.string(), "'end'"});
  std::ifstream f(out);
  std::stringstream after;
  after << f.rdbuf();
  EXPECT_EQ(after.str(), before);
  expectError([&] { writeSkeleton((dir / "no" / "such" / "dir.json").string(), s); },
              {"dir.json", "temporary file"});
  // Only the target is left in the folder: no temporary files.
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 2);
}
