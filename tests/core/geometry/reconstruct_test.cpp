#include "core/geometry/reconstruct.h"

#include <gtest/gtest.h>

#include <random>

#include "core/base/error.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

struct Limb {
  TriMesh mesh = testmesh::limb(3);
  Topology topo{mesh.F, static_cast<int>(mesh.V.rows())};
};

}  // namespace

TEST(Reconstruct, RestRlaGivesTheRestMeshInPlace) {
  Limb l;
  Reconstructor g(l.topo, l.mesh.V);
  const Points V = g.reconstruct(computeRla(l.topo, l.mesh.V, l.mesh.V));
  EXPECT_LT((V - l.mesh.V).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Reconstruct, RoundTripsArticulatedPosesUpToRigidMotion) {
  Limb l;
  Reconstructor g(l.topo, l.mesh.V);
  std::mt19937 rng(1);
  const std::vector<Points> poses = {
      testmesh::bendAndTwist(l.mesh.V, std::numbers::pi / 2, std::numbers::pi / 2),
      testmesh::bendAndTwist(l.mesh.V, -2.0, 2.5),
      testmesh::transformed(testmesh::smoothNoise(l.mesh.V, 0.1, 4),
                            testmesh::randomRigidMotion(rng)),
  };
  for (const Points& pose : poses) {
    const Points V = g.reconstruct(computeRla(l.topo, l.mesh.V, pose));
    EXPECT_LT(rigidAlignedMaxError(V, pose), 1e-9);
    EXPECT_LE(g.lastTimings().frame_iterations, 2);
  }
}

TEST(Reconstruct, SurvivesExtremeScales) {
  for (double s : {1e-6, 1e6}) {
    Limb l;
    const Points rest = l.mesh.V * s;
    const Points pose = testmesh::bendAndTwist(l.mesh.V, 1.0, 1.0) * s;
    const Points V = reconstruct(l.topo, rest, computeRla(l.topo, rest, pose));
    EXPECT_LT(rigidAlignedMaxError(V, pose), 1e-9 * s);
  }
}

TEST(Reconstruct, UnrealisableInputGivesAFiniteLeastSquaresMesh) {
  Limb l;
  Reconstructor g(l.topo, l.mesh.V);
  Rla x = computeRla(l.topo, l.mesh.V, testmesh::bendAndTwist(l.mesh.V, 1.0, 0.5));
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1e-2, 1e-2);
  Rla noisy = x;
  for (Eigen::Index e = 0; e < x.rl.size(); ++e) {
    noisy.rl[e] += u(rng);
    noisy.ra[e] += u(rng);
  }
  const Points V = g.reconstruct(noisy);
  EXPECT_TRUE(V.allFinite());
  // Least squares: the noisy result stays near the clean one.
  EXPECT_LT(rigidAlignedMaxError(V, g.reconstruct(x)), 0.5);

  Rla spike = x;
  spike.rl[17] = 10.0 * (spike.rl[17] + 0.1);
  EXPECT_TRUE(g.reconstruct(spike).allFinite());
  Rla collapse = x;
  collapse.rl.setConstant(-1.0);
  EXPECT_TRUE(g.reconstruct(collapse).allFinite());
}

TEST(Reconstruct, RejectsWrongLengthAndNonFiniteInput) {
  Limb l;
  Reconstructor g(l.topo, l.mesh.V);
  const Eigen::VectorXd ok = Eigen::VectorXd::Zero(l.topo.numEdges());
  EXPECT_THROW(g.reconstruct(Eigen::VectorXd::Zero(3), ok), Error);
  Eigen::VectorXd bad = ok;
  bad[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(g.reconstruct(ok, bad), Error);
  bad[5] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(g.reconstruct(bad, ok), Error);
}

TEST(Reconstruct, RejectsOpenMeshes) {
  Limb l;
  const Triangles open = l.mesh.F.topRows(l.mesh.F.rows() - 1);
  const Topology t(open, static_cast<int>(l.mesh.V.rows()));
  EXPECT_THROW(Reconstructor(t, l.mesh.V), Error);
}

TEST(RigidAlignment, IsZeroForARigidCopyAndPositiveOtherwise) {
  Limb l;
  std::mt19937 rng(3);
  const Points moved = testmesh::transformed(l.mesh.V, testmesh::randomRigidMotion(rng));
  EXPECT_LT(rigidAlignedMaxError(l.mesh.V, moved), 1e-9);
  EXPECT_GT(rigidAlignedMaxError(l.mesh.V, Points(1.1 * moved)), 0.1);
}

TEST(Reconstruct, SetRestMatchesAFreshReconstructor) {
  Limb l;
  Reconstructor g(l.topo, l.mesh.V);
  const Points other = testmesh::smoothNoise(l.mesh.V, 0.2, 21);
  const Rla x = computeRla(l.topo, other, testmesh::bendAndTwist(other, 1.0, 0.7));
  g.setRest(other);
  Reconstructor fresh(l.topo, other);
  EXPECT_EQ(g.reconstruct(x), fresh.reconstruct(x));
  Points bad = other;
  bad(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(g.setRest(bad), Error);
  EXPECT_EQ(g.reconstruct(x), fresh.reconstruct(x));  // the previous rest stays
}

TEST(Reconstruct, TwoThreadsGiveTheSameBitsAsOneAndBadCountsAreRejected) {
  Limb l;
  ReconstructorOptions one, two;
  two.threads = 2;
  Reconstructor g1(l.topo, l.mesh.V, one), g2(l.topo, l.mesh.V, two);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2e-2, 2e-2);
  const Rla clean = computeRla(l.topo, l.mesh.V, testmesh::bendAndTwist(l.mesh.V, 1.2, 0.8));
  for (int run = 0; run < 3; ++run) {
    Rla noisy = clean;  // unrealisable: the frame solve iterates, every parallel loop runs
    for (Eigen::Index e = 0; e < noisy.rl.size(); ++e) {
      noisy.rl[e] += u(rng);
      noisy.ra[e] += u(rng);
    }
    const Points a = g1.reconstruct(noisy), b = g2.reconstruct(noisy);
    EXPECT_GT(g1.lastTimings().frame_iterations, 0);
    EXPECT_EQ(g1.lastTimings().frame_iterations, g2.lastTimings().frame_iterations);
    EXPECT_EQ(a, b);
  }
  for (int bad : {0, 3, -1}) {
    ReconstructorOptions o;
    o.threads = bad;
    EXPECT_THROW(Reconstructor(l.topo, l.mesh.V, o), Error);
  }
}

// A sequence of nearby unrealisable inputs (a dragged slider): the warm-started solve lands where
// the cold one does, within what the frame tolerance allows, in no more frame iterations; and
// setRest forgets the previous frames (the first call after it is the cold solve, bit for bit).
TEST(Reconstruct, WarmStartFollowsASequenceLikeTheColdSolveAndForgetsOnSetRest) {
  Limb l;
  ReconstructorOptions coldOptions, warmOptions;
  coldOptions.frameTolerance = warmOptions.frameTolerance = 1e-10;
  warmOptions.warmStart = true;
  Reconstructor cold(l.topo, l.mesh.V, coldOptions), warm(l.topo, l.mesh.V, warmOptions);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1e-2, 1e-2);
  Eigen::VectorXd noise(l.topo.numEdges());
  for (Eigen::Index e = 0; e < noise.size(); ++e) noise[e] = u(rng);
  int coldIterations = 0, warmIterations = 0, warmStarts = 0;
  for (int step = 0; step < 8; ++step) {
    const double bend = 0.6 + 0.05 * step;
    Rla x = computeRla(l.topo, l.mesh.V, testmesh::bendAndTwist(l.mesh.V, bend, 0.4));
    x.ra += noise;  // never exactly realisable: the frame solve iterates
    const Points a = cold.reconstruct(x), b = warm.reconstruct(x);
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6) << "step " << step;
    coldIterations += cold.lastTimings().frame_iterations;
    warmIterations += warm.lastTimings().frame_iterations;
    warmStarts += warm.lastTimings().warm_start ? 1 : 0;
    EXPECT_FALSE(cold.lastTimings().warm_start);
  }
  EXPECT_GT(warmStarts, 0);
  EXPECT_LE(warmIterations, coldIterations);

  const Points other = testmesh::smoothNoise(l.mesh.V, 0.2, 21);
  const Rla y = computeRla(l.topo, other, testmesh::bendAndTwist(other, 1.0, 0.7));
  warm.setRest(other);
  Reconstructor fresh(l.topo, other, coldOptions);
  EXPECT_EQ(warm.reconstruct(y), fresh.reconstruct(y));
  EXPECT_FALSE(warm.lastTimings().warm_start);
}
