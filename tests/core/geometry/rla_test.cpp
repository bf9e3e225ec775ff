#include "core/geometry/rla.h"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

Points perturbed(const Points& V, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amp, amp);
  Points out = V;
  for (Eigen::Index i = 0; i < V.size(); ++i) out.data()[i] += u(rng);
  return out;
}

}  // namespace

TEST(Rla, ConvexSurfaceHasPositiveDihedralAngles) {
  const auto m = testmesh::icosphere(2);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  const Eigen::VectorXd a = computeDihedralAngles(t, m.V);
  EXPECT_GT(a.minCoeff(), 0.0);
  EXPECT_LT(a.maxCoeff(), std::numbers::pi / 2);
}

TEST(Rla, RightAngleFoldMeasuresNinetyDegrees) {
  // Two triangles of a cube corner: top (z = 1) and side (x = 1) faces meeting along x=1, z=1.
  Points V(4, 3);
  V << 1, 0, 1, 1, 1, 1, 0, 0, 1, 1, 0, 0;
  Triangles F(2, 3);
  F << 0, 1, 2, 1, 0, 3;  // top runs 0->1, side runs 1->0
  const Topology t(F, 4);
  const Eigen::VectorXd a = computeDihedralAngles(t, V);
  int hinge = -1;
  for (int e = 0; e < t.numEdges(); ++e)
    if (t.edges()(e, 0) == 0 && t.edges()(e, 1) == 1) hinge = e;
  ASSERT_GE(hinge, 0);
  EXPECT_NEAR(std::abs(a[hinge]), std::numbers::pi / 2, 1e-12);
  // Mirroring the side face through the top plane turns the convex fold into a concave one.
  Points W = V;
  W(3, 2) = 2;
  EXPECT_NEAR(computeDihedralAngles(t, W)[hinge], -a[hinge], 1e-12);
}

TEST(Rla, RigidMotionLeavesRlaUnchanged) {
  const auto m = testmesh::limb(2);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  const Points pose = testmesh::bendAndTwist(m.V, 1.2, 0.9);
  std::mt19937 rng(7);
  const Rla x = computeRla(t, m.V, pose);
  for (int trial = 0; trial < 3; ++trial) {
    const auto T = testmesh::randomRigidMotion(rng);
    const Rla y = computeRla(t, testmesh::transformed(m.V, T), testmesh::transformed(pose, T));
    EXPECT_LT((x.rl - y.rl).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((x.ra - y.ra).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Rla, RestAgainstItselfIsZeroAndUniformScaleOnlyChangesLengths) {
  const auto m = testmesh::icosphere(2);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  const Rla same = computeRla(t, m.V, m.V);
  EXPECT_EQ(same.rl.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(same.ra.cwiseAbs().maxCoeff(), 0.0);
  for (double s : {1e-8, 1e8}) {
    const Rla scaled = computeRla(t, m.V, Points(m.V * s));
    EXPECT_LT((scaled.rl.array() - (s - 1)).abs().maxCoeff(), 1e-9 * std::max(1.0, s));
    EXPECT_LT(scaled.ra.cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Rla, WrapAngleStaysInHalfOpenInterval) {
  const double pi = std::numbers::pi;
  EXPECT_DOUBLE_EQ(wrapAngle(pi), pi);
  EXPECT_DOUBLE_EQ(wrapAngle(-pi), pi);
  EXPECT_NEAR(wrapAngle(3 * pi / 2), -pi / 2, 1e-15);
  EXPECT_NEAR(wrapAngle(-5 * pi / 2), -pi / 2, 1e-14);
}

TEST(Rla, EdgeLengthGradientsMatchFiniteDifferences) {
  const auto m = testmesh::icosphere(1);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  const Points V = perturbed(m.V, 0.05, 3);
  const auto g = edgeLengthGradients(t, V);
  const double h = 1e-6;
  for (int e = 0; e < t.numEdges(); e += 7)
    for (int b = 0; b < 2; ++b)
      for (int c = 0; c < 3; ++c) {
        Points Vp = V, Vm = V;
        Vp(t.edges()(e, b), c) += h;
        Vm(t.edges()(e, b), c) -= h;
        const double fd = (computeEdgeLengths(t, Vp)[e] - computeEdgeLengths(t, Vm)[e]) / (2 * h);
        EXPECT_NEAR(g(e, 3 * b + c), fd, 1e-7);
      }
}

TEST(Rla, DihedralAngleGradientsMatchFiniteDifferences) {
  const auto m = testmesh::icosphere(1);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  // Large perturbation: angles of both signs.
  const Points V = perturbed(m.V, 0.25, 5);
  const Eigen::VectorXd a = computeDihedralAngles(t, V);
  EXPECT_LT(a.minCoeff(), 0.0);
  const auto g = dihedralAngleGradients(t, V);
  const double h = 1e-6;
  for (int e = 0; e < t.numEdges(); e += 3) {
    const int verts[4] = {t.edges()(e, 0), t.edges()(e, 1), t.edgeOpposite()(e, 0),
                          t.edgeOpposite()(e, 1)};
    for (int b = 0; b < 4; ++b)
      for (int c = 0; c < 3; ++c) {
        Points Vp = V, Vm = V;
        Vp(verts[b], c) += h;
        Vm(verts[b], c) -= h;
        const double fd =
            wrapAngle(computeDihedralAngles(t, Vp)[e] - computeDihedralAngles(t, Vm)[e]) / (2 * h);
        EXPECT_NEAR(g(e, 3 * b + c), fd, 1e-6 * std::max(1.0, std::abs(fd))) << e << " " << b;
      }
  }
}

TEST(Rla, SparseJacobiansMatchDirectionalFiniteDifferences) {
  const auto m = testmesh::limb(1);
  const Topology t(m.F, static_cast<int>(m.V.rows()));
  const Points pose = testmesh::bendAndTwist(m.V, 0.7, 0.5);
  const auto Jl = rlJacobian(t, m.V, pose);
  const auto Ja = raJacobian(t, pose);
  EXPECT_EQ(Jl.cols(), 3 * t.numVertices());
  EXPECT_EQ(Ja.rows(), t.numEdges());
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  Points dir(pose.rows(), 3);
  for (Eigen::Index i = 0; i < dir.size(); ++i) dir.data()[i] = n(rng);
  const double h = 1e-6;
  const Rla xp = computeRla(t, m.V, Points(pose + h * dir));
  const Rla xm = computeRla(t, m.V, Points(pose - h * dir));
  const Eigen::Map<const Eigen::VectorXd> d(dir.data(), dir.size());
  const Eigen::VectorXd fdl = (xp.rl - xm.rl) / (2 * h), fda = (xp.ra - xm.ra) / (2 * h);
  EXPECT_LT((Jl * d - fdl).cwiseAbs().maxCoeff(), 1e-6 * (1 + fdl.cwiseAbs().maxCoeff()));
  EXPECT_LT((Ja * d - fda).cwiseAbs().maxCoeff(), 1e-6 * (1 + fda.cwiseAbs().maxCoeff()));
}
