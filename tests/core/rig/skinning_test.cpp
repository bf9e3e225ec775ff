#include "core/rig/skinning.h"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "core/geometry/mesh_measure.h"
#include "core/geometry/topology.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

/// An ellipsoid limb along x (half-length 3, radius 1) with joints root (-2.2), middle (0) and
/// end (2.2), the end's bone running to the tip at x = 3.
struct LimbRig {
  TriMesh mesh = testmesh::limb(4);
  SkinningRig rig;
  LimbRig() {
    rig.joints.names = {"root", "middle", "end"};
    rig.joints.parents = {-1, 0, 1};
    rig.joints.rest.resize(3, 3);
    rig.joints.rest << -2.2, 0, 0, 0, 0, 0, 2.2, 0, 0;
    BoneHeatOptions o;
    o.tips.resize(3, 3);
    o.tips.setConstant(std::numeric_limits<double>::quiet_NaN());
    o.tips.row(2) << 3.0, 0, 0;
    rig.weights = computeBoneHeatWeights(mesh.V, mesh.F, rig.joints, o);
    setTwistJoints(rig, mesh.V, {"middle"});
  }
  SkeletonPose identity() const {
    SkeletonPose p;
    p.local.assign(3, Eigen::Matrix3d::Identity());
    return p;
  }
};

}  // namespace

TEST(Skinning, BoneHeatWeightsArePartitionOfUnity) {
  LimbRig l;
  const auto& W = l.rig.weights;
  ASSERT_EQ(W.rows(), l.mesh.V.rows());
  for (int v = 0; v < W.outerSize(); ++v) {
    double sum = 0;
    int count = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it) {
      EXPECT_GE(it.value(), 0.0);
      sum += it.value();
      ++count;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_LE(count, BoneHeatOptions{}.maxInfluences);
  }
}

TEST(Skinning, WeightsFollowTheNearestBoneAndVarySmoothly) {
  LimbRig l;
  const Eigen::MatrixXd W = Eigen::MatrixXd(l.rig.weights);
  for (Eigen::Index v = 0; v < W.rows(); ++v) {
    const double x = l.mesh.V(v, 0);
    // Each region is weighted mostly to the bone it surrounds.
    if (x < -2.5) {
      EXPECT_GT(W(v, 0), 0.5);
    }
    if (x > 2.6) {
      EXPECT_GT(W(v, 2), 0.5);
    }
    if (std::abs(x - 1.1) < 0.1) {
      EXPECT_GT(W(v, 1), 0.5);
    }
  }
  const Topology t(l.mesh.F, static_cast<int>(l.mesh.V.rows()));
  double worst = 0;
  for (int e = 0; e < t.numEdges(); ++e)
    worst =
        std::max(worst, (W.row(t.edges()(e, 0)) - W.row(t.edges()(e, 1))).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 0.2);
}

TEST(Skinning, IdentityPoseGivesTheRestMesh) {
  LimbRig l;
  const Points V = skinMesh(l.rig, l.mesh.V, l.identity());
  EXPECT_LT((V - l.mesh.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Skinning, RigidMotionOfTheRootMovesEverythingRigidly) {
  LimbRig l;
  SkeletonPose p = l.identity();
  p.local[0] = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  p.rootTranslation = {0.3, -1, 2};
  const Points V = skinMesh(l.rig, l.mesh.V, p);
  const Eigen::Vector3d c = l.rig.joints.rest.row(0).transpose();
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d expect =
        p.local[0] * (l.mesh.V.row(v).transpose() - c) + c + p.rootTranslation;
    EXPECT_LT((V.row(v).transpose() - expect).norm(), 1e-12);
  }
}

TEST(Skinning, TwistSpreadsAlongTheBoneWithoutCollapse) {
  LimbRig l;
  const double pi = std::numbers::pi;
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  const double rest = crossSectionArea(l.mesh.V, l.mesh.F, {1.1, 0, 0}, axis, 2.0);
  for (double angle : {pi / 2, 5 * pi / 6}) {
    SkeletonPose p = l.identity();
    p.local[1] = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const Points V = skinMesh(l.rig, l.mesh.V, p);
    for (double x : {0.3, 1.1, 1.9}) {
      const double a = crossSectionArea(V, l.mesh.F, {x, 0, 0}, axis, 2.0);
      const double r = crossSectionArea(l.mesh.V, l.mesh.F, {x, 0, 0}, axis, 2.0);
      EXPECT_NEAR(a / r, 1.0, 0.1) << "angle " << angle << " at x = " << x;
    }
    EXPECT_EQ(invertedTriangleFraction(Topology(l.mesh.F, static_cast<int>(V.rows())), l.mesh.V, V),
              0.0);
  }
  EXPECT_GT(rest, 0.0);
}

TEST(Skinning, PosedJointsFollowTheChain) {
  LimbRig l;
  SkeletonPose p = l.identity();
  p.local[1] = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Points J = posedJoints(l.rig.joints, p);
  EXPECT_LT((J.row(2) - Eigen::RowVector3d(0, 2.2, 0)).norm(), 1e-12);
  EXPECT_LT((J.row(1) - l.rig.joints.rest.row(1)).norm(), 1e-12);
}

TEST(MeshMeasure, CrossSectionOfASphereIsADisc) {
  const TriMesh s = testmesh::icosphere(5);
  const double a = crossSectionArea(s.V, s.F, {0, 0, 0.5}, {0, 0, 1}, 10.0);
  EXPECT_NEAR(a, std::numbers::pi * 0.75, 0.01);
  EXPECT_EQ(crossSectionArea(s.V, s.F, {0, 0, 2}, {0, 0, 1}, 10.0), 0.0);
}

TEST(MeshMeasure, InvertedTrianglesAreLocalFolds) {
  const TriMesh s = testmesh::icosphere(3);
  std::mt19937 rng(4);
  const Points turned = testmesh::transformed(s.V, testmesh::randomRigidMotion(rng));
  const Topology t(s.F, static_cast<int>(s.V.rows()));
  EXPECT_EQ(invertedTriangleFraction(t, s.V, turned), 0.0);
  Points dented = s.V;
  // Drag vertex 0 across its neighbour: the triangles between them fold over.
  const int n = s.F(0, 0) == 0 ? s.F(0, 1) : s.F(0, 0);
  dented.row(0) = s.V.row(0) + 2.5 * (s.V.row(n) - s.V.row(0));
  EXPECT_GT(invertedTriangleFraction(t, s.V, dented), 0.0);
  const auto [lo, hi] = edgeLengthRatioRange(t, s.V, turned);
  EXPECT_NEAR(lo, 1.0, 1e-12);
  EXPECT_NEAR(hi, 1.0, 1e-12);
}
