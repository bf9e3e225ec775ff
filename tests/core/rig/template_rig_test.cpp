// The rig of the real template: bone-heat weights, twist distribution, posing.
#include "core/rig/template_rig.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>
#include <random>

#include "core/geometry/mesh_measure.h"
#include "core/io/template_mesh.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/pose_sampler.h"

using namespace panoman;

namespace {

struct RigFixture : ::testing::Test {
  static void SetUpTestSuite() {
    rig = new TemplateRig(buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR));
  }
  static void TearDownTestSuite() { delete rig; }
  static TemplateRig* rig;
  static SkeletonPose rest() {
    SkeletonPose p;
    p.local.assign(rig->skeleton.names.size(), Eigen::Matrix3d::Identity());
    return p;
  }
};
TemplateRig* RigFixture::rig = nullptr;

}  // namespace

TEST_F(RigFixture, WeightsAreAPartitionOfUnity) {
  const auto& W = rig->skin.weights;
  ASSERT_EQ(W.rows(), rig->mesh.V.rows());
  ASSERT_EQ(W.cols(), rig->skeleton.numJoints());
  for (int v = 0; v < W.outerSize(); ++v) {
    double sum = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it) {
      ASSERT_GT(it.value(), 0.0);
      sum += it.value();
    }
    ASSERT_NEAR(sum, 1.0, 1e-12) << v;
  }
}

TEST_F(RigFixture, EveryPhalanxHasItsOwnSkinAndTheFaceFollowsTheHead) {
  const Eigen::MatrixXd W = Eigen::MatrixXd(rig->skin.weights);
  for (const char* finger : {"thumb", "index", "middle", "ring", "pinky"})
    for (int k = 1; k <= 3; ++k)
      for (const char* side : {"_l", "_r"}) {
        // Some vertices are moved by this phalanx more than by any other joint.
        const int j = rig->skeleton.index(std::string(finger) + std::to_string(k) + side);
        int owned = 0;
        for (Eigen::Index v = 0; v < W.rows(); ++v) {
          Eigen::Index best;
          W.row(v).maxCoeff(&best);
          owned += best == j;
        }
        EXPECT_GT(owned, 10) << rig->skeleton.names[j];
      }
  // Jaw and eyes carry no skin (the face rig moves that region); the face follows the head.
  EXPECT_EQ(W.col(rig->skeleton.index("jaw")).maxCoeff(), 0.0);
  EXPECT_EQ(W.col(rig->skeleton.index("eye_l")).maxCoeff(), 0.0);
  const FaceLandmarks lm =
      readFaceLandmarks(std::string(PANOMAN_ASSETS_DIR) + "/face_landmarks.json");
  const int head = rig->skeleton.index("head");
  for (const char* name : {"nose_tip", "mouth_corner_L", "forehead"}) {
    Eigen::Index best;
    W.row(lm.vertex(name)).maxCoeff(&best);
    EXPECT_EQ(best, head) << name;
    EXPECT_GT(W(lm.vertex(name), head), 0.9) << name;
  }
}

TEST_F(RigFixture, LeftAndRightWeightsMirror) {
  const std::vector<int> mirror = mirrorMap(rig->mesh.V);
  const Eigen::MatrixXd W = Eigen::MatrixXd(rig->skin.weights);
  auto partner = [&](int j) {
    std::string n = rig->skeleton.names[j];
    if (n.size() > 2 && n.substr(n.size() - 2) == "_l")
      n.back() = 'r';
    else if (n.size() > 2 && n.substr(n.size() - 2) == "_r")
      n.back() = 'l';
    return rig->skeleton.index(n);
  };
  double worst = 0;
  for (int v = 0; v < W.rows(); ++v)
    for (int j = 0; j < W.cols(); ++j)
      worst = std::max(worst, std::abs(W(v, j) - W(mirror[v], partner(j))));
  EXPECT_LT(worst, 1e-12);
}

TEST_F(RigFixture, ForearmTwistKeepsItsCrossSection) {
  const double pi = std::numbers::pi;
  for (const char* side : {"_l", "_r"}) {
    const int el = rig->skeleton.index(std::string("elbow") + side);
    const int wr = rig->skeleton.index(std::string("wrist") + side);
    const Eigen::Vector3d e = rig->skin.joints.rest.row(el).transpose();
    const Eigen::Vector3d w = rig->skin.joints.rest.row(wr).transpose();
    const Eigen::Vector3d axis = (w - e).normalized(), mid = 0.5 * (e + w);
    const double before = crossSectionArea(rig->mesh.V, rig->mesh.F, mid, axis, 0.06);
    for (double angle : {pi / 2, -pi / 2}) {
      SkeletonPose p = rest();
      p.local[el] = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      const Points V = skinMesh(rig->skin, rig->mesh.V, p);
      const double after = crossSectionArea(V, rig->mesh.F, mid, axis, 0.06);
      EXPECT_NEAR(after / before, 1.0, 0.1) << side << " " << angle;
      EXPECT_EQ(invertedTriangleFraction(rig->topo, rig->mesh.V, V), 0.0);
    }
  }
}

TEST_F(RigFixture, RestPoseAndRigidMotionAreExact) {
  EXPECT_LT((skinMesh(rig->skin, rig->mesh.V, rest()) - rig->mesh.V).cwiseAbs().maxCoeff(), 1e-12);
  SkeletonPose p = rest();
  p.local[0] = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Points V = skinMesh(rig->skin, rig->mesh.V, p);
  const auto [lo, hi] = edgeLengthRatioRange(rig->topo, rig->mesh.V, V);
  EXPECT_NEAR(lo, 1.0, 1e-9);
  EXPECT_NEAR(hi, 1.0, 1e-9);
}
