// The expression rig on the real template: locality, magnitudes, mesh quality, mirror symmetry,
// blink and jaw, exact rest, scale.
#include "core/rig/face_rig.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <set>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/skeleton.h"

using namespace panoman;

namespace {

class FaceRigTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mesh = new TriMesh(loadTemplate());
    lm = new FaceLandmarks(computeFaceLandmarks(mesh->V, mesh->F));
    rig = new FaceRig(buildFaceRig(mesh->V, mesh->F, *lm));
    mirror = new std::vector<int>(mirrorMap(mesh->V, 1e-6));
    std::set<std::pair<int, int>> e;
    for (Eigen::Index f = 0; f < mesh->F.rows(); ++f)
      for (int k = 0; k < 3; ++k) e.insert(std::minmax(mesh->F(f, k), mesh->F(f, (k + 1) % 3)));
    edges = new std::vector<std::pair<int, int>>(e.begin(), e.end());
  }
  static void TearDownTestSuite() {
    delete mesh;
    delete lm;
    delete rig;
    delete mirror;
    delete edges;
  }
  static std::vector<double> only(const std::string& name, double w = 1) {
    std::vector<double> weights(expressionNames().size(), 0.0);
    weights[static_cast<size_t>(expressionIndex(name))] = w;
    return weights;
  }
  static double maxDisplacement(const Points& a, const Points& b) {
    return (a - b).rowwise().norm().maxCoeff();
  }
  static Eigen::Vector3d normal(const Points& V, Eigen::Index f) {
    const Eigen::Vector3d a = V.row(mesh->F(f, 0)), b = V.row(mesh->F(f, 1)),
                          c = V.row(mesh->F(f, 2));
    return (b - a).cross(c - a);
  }
  static int invertedTriangles(const Points& P) { return invertedTriangles(P, mesh->V); }
  static int invertedTriangles(const Points& P, const Points& rest) {
    int n = 0;
    for (Eigen::Index f = 0; f < mesh->F.rows(); ++f) n += normal(P, f).dot(normal(rest, f)) < 0;
    return n;
  }
  static std::pair<double, double> edgeRatioRange(const Points& P) {
    double lo = 1e9, hi = 0;
    for (const auto& [a, b] : *edges) {
      const double r = (P.row(a) - P.row(b)).norm() / (mesh->V.row(a) - mesh->V.row(b)).norm();
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    return {lo, hi};
  }
  static double distance(const Points& P, const std::string& a, const std::string& b) {
    return (P.row(lm->vertex(a)) - P.row(lm->vertex(b))).norm();
  }
  static TriMesh* mesh;
  static FaceLandmarks* lm;
  static FaceRig* rig;
  static std::vector<int>* mirror;
  static std::vector<std::pair<int, int>>* edges;
};
TriMesh* FaceRigTest::mesh = nullptr;
FaceLandmarks* FaceRigTest::lm = nullptr;
FaceRig* FaceRigTest::rig = nullptr;
std::vector<int>* FaceRigTest::mirror = nullptr;
std::vector<std::pair<int, int>>* FaceRigTest::edges = nullptr;

}  // namespace

TEST_F(FaceRigTest, NamesAndMirrors) {
  const auto& names = expressionNames();
  EXPECT_GE(names.size(), 30u);
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  ASSERT_EQ(rig->expressions.size(), names.size());
  for (size_t k = 0; k < names.size(); ++k) {
    const int m = mirrorExpression(static_cast<int>(k));
    EXPECT_EQ(mirrorExpression(m), static_cast<int>(k));
    if (names[k].ends_with("_L")) {
      EXPECT_EQ(names[m], names[k].substr(0, names[k].size() - 2) + "_R");
    }
  }
  EXPECT_EQ(names[mirrorExpression(expressionIndex("jaw_left"))], "jaw_right");
  EXPECT_EQ(mirrorExpression(expressionIndex("jaw_open")), expressionIndex("jaw_open"));
  EXPECT_THROW(expressionIndex("no_such_expression"), Error);
  EXPECT_THROW(mirrorExpression(-1), Error);
}

TEST_F(FaceRigTest, ZeroWeightsReturnTheRestExactly) {
  const Points P = applyExpressions(*rig, mesh->V, std::vector<double>(expressionNames().size()));
  EXPECT_TRUE((P.array() == mesh->V.array()).all());
}

TEST_F(FaceRigTest, NothingMovesOutsideTheHead) {
  // The rig's head region is the head and upper neck: on the template, above the shoulders.
  for (Eigen::Index i = 0; i < mesh->V.rows(); ++i)
    if (rig->head[i]) {
      ASSERT_GT(mesh->V(i, 1), 1.40) << i;
      ASSERT_LT(std::abs(mesh->V(i, 0)), 0.11) << i;
    }
  std::vector<double> all(expressionNames().size(), 1.0);
  for (size_t k = 0; k <= expressionNames().size(); ++k) {
    const Points P = k < expressionNames().size()
                         ? applyExpressions(*rig, mesh->V, only(expressionNames()[k]))
                         : applyExpressions(*rig, mesh->V, all);
    for (Eigen::Index i = 0; i < mesh->V.rows(); ++i) {
      if (rig->head[i]) continue;
      ASSERT_TRUE((P.row(i).array() == mesh->V.row(i).array()).all())
          << (k < expressionNames().size() ? expressionNames()[k] : "all") << " moves vertex " << i;
    }
  }
}

TEST_F(FaceRigTest, EachExpressionMovesTheFaceWithoutBreakingTheMesh) {
  const int maxInverted = static_cast<int>(0.001 * static_cast<double>(mesh->F.rows()));
  for (const std::string& name : expressionNames()) {
    SCOPED_TRACE(name);
    const Points P = applyExpressions(*rig, mesh->V, only(name));
    const double d = maxDisplacement(P, mesh->V);
    EXPECT_GE(d, 0.003);
    EXPECT_LE(d, name == "jaw_open" ? 0.035 : 0.025);
    EXPECT_LE(invertedTriangles(P), maxInverted);
    const auto [lo, hi] = edgeRatioRange(P);
    EXPECT_GE(lo, 0.5);
    EXPECT_LE(hi, 2.0);
  }
  // Jaw open is the largest motion.
  const double jaw = maxDisplacement(applyExpressions(*rig, mesh->V, only("jaw_open")), mesh->V);
  EXPECT_GT(jaw, 0.02);
}

TEST_F(FaceRigTest, LeftAndRightVariantsAreMirrorImages) {
  for (size_t k = 0; k < expressionNames().size(); ++k) {
    const std::string& name = expressionNames()[k];
    SCOPED_TRACE(name);
    const int m = mirrorExpression(static_cast<int>(k));
    const Points P = applyExpressions(*rig, mesh->V, only(name));
    const Points Q = applyExpressions(*rig, mesh->V, only(expressionNames()[m]));
    double err = 0;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      Eigen::Vector3d mirrored = P.row(i).transpose();
      mirrored.x() = -mirrored.x();
      err = std::max(err, (mirrored - Q.row((*mirror)[i]).transpose()).norm());
    }
    EXPECT_LT(err, 1e-9);
  }
}

TEST_F(FaceRigTest, BlinkClosesTheLidOverTheSocket) {
  for (const char* s : {"_L", "_R"}) {
    const std::string side = s;
    SCOPED_TRACE(side);
    const double rest = distance(mesh->V, "upper_lid" + side, "lower_lid" + side);
    EXPECT_GT(rest, 0.005);
    const Points P = applyExpressions(*rig, mesh->V, only("blink" + side));
    EXPECT_LT(distance(P, "upper_lid" + side, "lower_lid" + side), 0.0015);
    const Points half = applyExpressions(*rig, mesh->V, only("blink" + side, 0.5));
    const double mid = distance(half, "upper_lid" + side, "lower_lid" + side);
    EXPECT_GT(mid, 0.25 * rest);
    EXPECT_LT(mid, 0.75 * rest);
    // No vertex on or outside the socket sphere at rest ends up inside it.
    const EyeSocket& eye = rig->eyes[side == "_L" ? 0 : 1];
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      const double r0 = (mesh->V.row(i).transpose() - eye.centre).norm();
      if (r0 < eye.radius_m || r0 > 2 * eye.radius_m) continue;
      EXPECT_GE((P.row(i).transpose() - eye.centre).norm(), eye.radius_m - 1e-12) << i;
    }
  }
  // The socket sphere of the template: about 15 mm radius, about 58 mm between the eyes.
  EXPECT_NEAR(rig->eyes[0].radius_m, 0.015, 0.002);
  EXPECT_NEAR(rig->scale_m, 0.058, 0.004);
  EXPECT_GT(rig->eyes[0].centre.x(), 0);
}

TEST_F(FaceRigTest, JawOpenSeparatesTheLips) {
  const double rest = distance(mesh->V, "stomion_upper", "stomion_lower");
  EXPECT_LT(rest, 0.003);
  const Points P = applyExpressions(*rig, mesh->V, only("jaw_open"));
  EXPECT_GT(distance(P, "stomion_upper", "stomion_lower"), 0.015);
  // The upper lip and the nose stay; the chin goes down.
  EXPECT_LT((P.row(lm->vertex("stomion_upper")) - mesh->V.row(lm->vertex("stomion_upper"))).norm(),
            0.002);
  EXPECT_EQ(P.row(lm->vertex("nose_tip")), mesh->V.row(lm->vertex("nose_tip")));
  EXPECT_LT(P(lm->vertex("chin"), 1), mesh->V(lm->vertex("chin"), 1) - 0.015);
  // Jaw left moves the chin towards the character's left (+x).
  const Points L = applyExpressions(*rig, mesh->V, only("jaw_left"));
  EXPECT_GT(L(lm->vertex("chin"), 0), 0.004);
}

TEST_F(FaceRigTest, ExpressionsMoveWhatTheirNamesSay) {
  auto delta = [&](const std::string& expr, const std::string& landmark) {
    const Points P = applyExpressions(*rig, mesh->V, only(expr));
    const int v = lm->vertex(landmark);
    return Eigen::Vector3d((P.row(v) - mesh->V.row(v)).transpose());
  };
  EXPECT_GT(delta("smile_L", "mouth_corner_L").y(), 0.004);
  EXPECT_GT(delta("smile_L", "mouth_corner_L").x(), 0.002);
  EXPECT_EQ(delta("smile_L", "mouth_corner_R").norm(), 0);
  EXPECT_LT(delta("frown_R", "mouth_corner_R").y(), -0.004);
  EXPECT_GT(delta("pucker", "upper_lip").z(), 0.004);
  EXPECT_GT(delta("brow_raise_inner_L", "brow_inner_L").y(), 0.004);
  EXPECT_LT(delta("brow_lower_R", "brow_mid_R").y(), -0.003);
  EXPECT_GT(delta("upper_lip_raise_L", "upper_lip").y(), 0.0005);
  EXPECT_LT(delta("upper_lip_raise_L", "lower_lip").norm(), 0.0005);
  EXPECT_LT(delta("lower_lip_depress_L", "upper_lip").norm(), 0.0005);
  EXPECT_GT(delta("cheek_puff_L", "cheek_L").x(), 0.003);
  EXPECT_GT(delta("mouth_left", "stomion_upper").x(), 0.004);
  EXPECT_GT(delta("squint_L", "lower_lid_L").y(), 0.002);
  EXPECT_GT(delta("eye_wide_L", "upper_lid_L").y(), 0.002);
}

TEST_F(FaceRigTest, CombinationsStayPlausible) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<double> w(expressionNames().size(), 0.0);
    for (int k = 0; k < 6; ++k) w[rng() % w.size()] = u(rng);
    const Points P = applyExpressions(*rig, mesh->V, w);
    EXPECT_LE(invertedTriangles(P), static_cast<int>(0.001 * static_cast<double>(mesh->F.rows())));
    const auto [lo, hi] = edgeRatioRange(P);
    EXPECT_GE(lo, 0.3);
    EXPECT_LE(hi, 3.0);
    EXPECT_LT(maxDisplacement(P, mesh->V), 0.045);
  }
  // A full smile with the mouth open and both eyes shut.
  std::vector<double> w(expressionNames().size(), 0.0);
  for (const char* n :
       {"smile_L", "smile_R", "blink_L", "blink_R", "cheek_squint_L", "cheek_squint_R"})
    w[static_cast<size_t>(expressionIndex(n))] = 1;
  w[static_cast<size_t>(expressionIndex("jaw_open"))] = 0.5;
  const Points P = applyExpressions(*rig, mesh->V, w);
  EXPECT_LE(invertedTriangles(P), static_cast<int>(0.001 * static_cast<double>(mesh->F.rows())));
  EXPECT_LT(distance(P, "upper_lid_L", "lower_lid_L"), 0.002);
  EXPECT_GT(distance(P, "stomion_upper", "stomion_lower"), 0.006);
}

TEST_F(FaceRigTest, FollowsAUniformlyScaledHead) {
  const double scale = 0.9;
  const Points small = scale * mesh->V;
  const FaceRig smallRig = buildFaceRig(small, mesh->F, *lm);
  EXPECT_NEAR(smallRig.scale_m, scale * rig->scale_m, 1e-12);
  for (const std::string& name : expressionNames()) {
    SCOPED_TRACE(name);
    const Points big = applyExpressions(*rig, mesh->V, only(name)) - mesh->V;
    const Points little = applyExpressions(smallRig, small, only(name)) - small;
    EXPECT_LT((little - scale * big).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST_F(FaceRigTest, WorksOnAReshapedHead) {
  // Another identity: the head made 8 % wider and the face pushed 5 mm forwards.
  Points other = mesh->V;
  for (Eigen::Index i = 0; i < other.rows(); ++i) {
    const double w = std::clamp((other(i, 1) - 1.40) / 0.05, 0.0, 1.0);
    other(i, 0) *= 1 + 0.08 * w;
    other(i, 2) += 0.005 * w * std::clamp((other(i, 2) - 0.05) / 0.08, 0.0, 1.0);
  }
  const FaceRig r = buildFaceRig(other, mesh->F, *lm);
  const Points P = applyExpressions(r, other, only("blink_L"));
  EXPECT_LT((P.row(lm->vertex("upper_lid_L")) - P.row(lm->vertex("lower_lid_L"))).norm(), 0.002);
  const Points J = applyExpressions(r, other, only("jaw_open"));
  EXPECT_GT((J.row(lm->vertex("stomion_upper")) - J.row(lm->vertex("stomion_lower"))).norm(),
            0.015);
  for (const std::string& name : expressionNames()) {
    const Points Q = applyExpressions(r, other, only(name));
    EXPECT_LE(invertedTriangles(Q, other),
              static_cast<int>(0.001 * static_cast<double>(mesh->F.rows())))
        << name;
  }
}

TEST_F(FaceRigTest, RejectsWrongSizes) {
  EXPECT_THROW(applyExpressions(*rig, mesh->V.topRows(10), only("smile_L")), Error);
  EXPECT_THROW(applyExpressions(*rig, mesh->V, std::vector<double>(3, 0.0)), Error);
  FaceLandmarks bad = *lm;
  bad.points[0].vertex = static_cast<int>(mesh->V.rows());
  EXPECT_THROW(buildFaceRig(mesh->V, mesh->F, bad), Error);
}
