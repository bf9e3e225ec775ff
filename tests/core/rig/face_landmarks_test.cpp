// Face landmarks on the real template: mirror pairs, where they lie, the loops, the asset.
#include "core/rig/face_landmarks.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/skeleton.h"

using namespace panoman;

namespace {

class FaceLandmarksTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mesh = new TriMesh(loadTemplate());
    lm = new FaceLandmarks(computeFaceLandmarks(mesh->V, mesh->F));
    mirror = new std::vector<int>(mirrorMap(mesh->V, 1e-6));
  }
  static void TearDownTestSuite() {
    delete mesh;
    delete lm;
    delete mirror;
  }
  static Eigen::Vector3d p(const std::string& name) {
    return mesh->V.row(lm->vertex(name)).transpose();
  }
  static bool isEdge(int a, int b) {
    for (Eigen::Index f = 0; f < mesh->F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        if ((mesh->F(f, k) == a && mesh->F(f, (k + 1) % 3) == b) ||
            (mesh->F(f, k) == b && mesh->F(f, (k + 1) % 3) == a))
          return true;
    return false;
  }
  static TriMesh* mesh;
  static FaceLandmarks* lm;
  static std::vector<int>* mirror;
};
TriMesh* FaceLandmarksTest::mesh = nullptr;
FaceLandmarks* FaceLandmarksTest::lm = nullptr;
std::vector<int>* FaceLandmarksTest::mirror = nullptr;

}  // namespace

TEST_F(FaceLandmarksTest, NamesAndVerticesAreComplete) {
  ASSERT_EQ(lm->points.size(), faceLandmarkNames().size());
  for (size_t k = 0; k < lm->points.size(); ++k) {
    EXPECT_EQ(lm->points[k].name, faceLandmarkNames()[k]);
    EXPECT_GE(lm->points[k].vertex, 0);
    EXPECT_LT(lm->points[k].vertex, mesh->V.rows());
  }
  EXPECT_THROW(lm->vertex("no_such_landmark"), Error);
}

TEST_F(FaceLandmarksTest, LeftAndRightAreMirrorPairsAndTheRestIsOnTheMidline) {
  for (const FaceLandmark& l : lm->points) {
    if (l.name.ends_with("_L")) {
      const std::string r = l.name.substr(0, l.name.size() - 2) + "_R";
      EXPECT_EQ(lm->vertex(r), (*mirror)[l.vertex]) << l.name;
      EXPECT_GT(mesh->V(l.vertex, 0), 0) << l.name << " is not on the character's left";
    } else if (!l.name.ends_with("_R")) {
      EXPECT_EQ((*mirror)[l.vertex], l.vertex) << l.name << " is not on the midline";
    }
  }
  ASSERT_EQ(lm->eyelidLoopL.size(), lm->eyelidLoopR.size());
  for (size_t k = 0; k < lm->eyelidLoopL.size(); ++k)
    EXPECT_EQ(lm->eyelidLoopR[k], (*mirror)[lm->eyelidLoopL[k]]);
  std::set<int> lip(lm->lipLoop.begin(), lm->lipLoop.end()), mirrored;
  for (int v : lm->lipLoop) mirrored.insert((*mirror)[v]);
  EXPECT_EQ(lip, mirrored);
}

TEST_F(FaceLandmarksTest, LandmarksLieInTheFrontOfTheHead) {
  // The head: above the shoulders (y > 1.40 m on the template) and within its width.
  double headFrontZ = -1e9, earZ = p("ear_L").z();
  int tip = -1;
  for (Eigen::Index i = 0; i < mesh->V.rows(); ++i)
    if (mesh->V(i, 1) > 1.40 && std::abs(mesh->V(i, 0)) < 0.1 && mesh->V(i, 2) > headFrontZ) {
      headFrontZ = mesh->V(i, 2);
      tip = static_cast<int>(i);
    }
  EXPECT_DOUBLE_EQ(p("nose_tip").z(), headFrontZ) << "nose tip is not the most forward point";
  EXPECT_EQ(mesh->V(tip, 2), p("nose_tip").z());
  const std::set<std::string> notFront = {"head_top", "throat",      "ear_L",
                                          "ear_R",    "jaw_angle_L", "jaw_angle_R"};
  for (const FaceLandmark& l : lm->points) {
    const Eigen::Vector3d q = mesh->V.row(l.vertex).transpose();
    EXPECT_GT(q.y(), 1.40) << l.name;
    if (!notFront.count(l.name)) {
      EXPECT_GT(q.z(), earZ + 0.06) << l.name << " is not in front";
    }
  }
}

TEST_F(FaceLandmarksTest, FacialGeometryIsInOrder) {
  // Top to bottom along the midline.
  const char* profile[] = {"head_top",  "forehead",         "glabella",  "nasion",
                           "nose_tip",  "nasal_base",       "upper_lip", "stomion_upper",
                           "lower_lip", "labiomental_fold", "chin",      "chin_bottom",
                           "throat"};
  for (size_t k = 0; k + 1 < std::size(profile); ++k)
    EXPECT_GT(p(profile[k]).y(), p(profile[k + 1]).y()) << profile[k] << " / " << profile[k + 1];
  EXPECT_GE(p("stomion_upper").y(), p("stomion_lower").y());
  EXPECT_GT(p("nose_tip").z(), p("nasal_base").z());
  EXPECT_GT(p("upper_lip").z(), p("stomion_upper").z());
  for (const char* s : {"_L", "_R"}) {
    const std::string side = s;
    EXPECT_LT(std::abs(p("eye_inner" + side).x()), std::abs(p("eye_outer" + side).x()));
    EXPECT_GT(p("upper_lid" + side).y(), p("lower_lid" + side).y());
    EXPECT_GT(p("upper_lid" + side).y() - p("lower_lid" + side).y(), 0.004);  // open slit
    for (const char* brow : {"brow_inner", "brow_mid", "brow_outer"})
      EXPECT_GT(p(brow + side).y(), p("upper_lid" + side).y() + 0.008) << brow << side;
    EXPECT_LT(std::abs(p("brow_inner" + side).x()), std::abs(p("brow_mid" + side).x()));
    EXPECT_LT(std::abs(p("brow_mid" + side).x()), std::abs(p("brow_outer" + side).x()));
    EXPECT_LT(p("mouth_corner" + side).y(), p("nasal_base").y());
    EXPECT_GT(p("mouth_corner" + side).y(), p("chin").y());
    EXPECT_GT(std::abs(p("mouth_corner" + side).x()), std::abs(p("alar" + side).x()));
    EXPECT_LT(p("cheekbone" + side).y(), p("lower_lid" + side).y());
    EXPECT_LT(p("jaw_angle" + side).y(), p("mouth_corner" + side).y());
    EXPECT_LT(p("jaw_angle" + side).z(), p("cheek" + side).z());
    EXPECT_GT(std::abs(p("ear" + side).x()), std::abs(p("eye_outer" + side).x()));
  }
}

TEST_F(FaceLandmarksTest, LoopsAreClosedEdgeLoopsThroughTheirLandmarks) {
  for (const auto* loop : {&lm->lipLoop, &lm->eyelidLoopL, &lm->eyelidLoopR}) {
    ASSERT_GE(loop->size(), 8u);
    EXPECT_EQ(std::set<int>(loop->begin(), loop->end()).size(), loop->size());
    for (size_t k = 0; k < loop->size(); ++k)
      EXPECT_TRUE(isEdge((*loop)[k], (*loop)[(k + 1) % loop->size()])) << k;
  }
  auto position = [](const std::vector<int>& loop, int v) {
    return std::find(loop.begin(), loop.end(), v) - loop.begin();
  };
  // Lip loop: corner L, upper lip (stomion_upper), corner R, lower lip (stomion_lower).
  const auto& lip = lm->lipLoop;
  EXPECT_EQ(lip[0], lm->vertex("mouth_corner_L"));
  EXPECT_LT(position(lip, lm->vertex("stomion_upper")),
            position(lip, lm->vertex("mouth_corner_R")));
  EXPECT_GT(position(lip, lm->vertex("stomion_lower")),
            position(lip, lm->vertex("mouth_corner_R")));
  // Upper and lower lip meet: the loop's two midline vertices are within 3 mm.
  EXPECT_LT((p("stomion_upper") - p("stomion_lower")).norm(), 0.003);
  for (const char* s : {"_L", "_R"}) {
    const std::string side = s;
    const auto& loop = side == "_L" ? lm->eyelidLoopL : lm->eyelidLoopR;
    EXPECT_EQ(loop[0], lm->vertex("eye_inner" + side));
    EXPECT_LT(position(loop, lm->vertex("upper_lid" + side)),
              position(loop, lm->vertex("eye_outer" + side)));
    EXPECT_GT(position(loop, lm->vertex("lower_lid" + side)),
              position(loop, lm->vertex("eye_outer" + side)));
  }
}

TEST_F(FaceLandmarksTest, TheAssetIsWhatTheCodeComputes) {
  const std::string asset = std::string(PANOMAN_ASSETS_DIR) + "/face_landmarks.json";
  const FaceLandmarks stored = readFaceLandmarks(asset);
  ASSERT_EQ(stored.points.size(), lm->points.size());
  for (size_t k = 0; k < stored.points.size(); ++k) {
    EXPECT_EQ(stored.points[k].name, lm->points[k].name);
    EXPECT_EQ(stored.points[k].vertex, lm->points[k].vertex) << lm->points[k].name;
  }
  EXPECT_EQ(stored.lipLoop, lm->lipLoop);
  EXPECT_EQ(stored.eyelidLoopL, lm->eyelidLoopL);
  EXPECT_EQ(stored.eyelidLoopR, lm->eyelidLoopR);
}

TEST_F(FaceLandmarksTest, WriteReadRoundTripAndErrors) {
  const std::filesystem::path dir = std::filesystem::path(PANOMAN_TEST_TMP) / "face_landmarks";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "lm.json").string();
  writeFaceLandmarks(path, *lm, mesh->V);
  const FaceLandmarks back = readFaceLandmarks(path);
  for (size_t k = 0; k < back.points.size(); ++k)
    EXPECT_EQ(back.points[k].vertex, lm->points[k].vertex);
  EXPECT_EQ(back.lipLoop, lm->lipLoop);
  EXPECT_THROW(readFaceLandmarks((dir / "missing.json").string()), Error);
  Points asymmetric = mesh->V;
  asymmetric(0, 0) += 0.01;
  EXPECT_THROW(mirrorMap(asymmetric, 1e-6), Error);
  EXPECT_THROW(computeFaceLandmarks(mesh->V, mesh->F.topRows(3)), Error);
}
