// g and RLA on the real template (13380 vertices): round trips on articulated poses.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "core/geometry/reconstruct.h"
#include "core/io/template_mesh.h"
#include "core/rig/articulation.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

struct TemplateFixture : ::testing::Test {
  static void SetUpTestSuite() {
    mesh = new TriMesh(loadTemplate());
    topo = new Topology(mesh->F, static_cast<int>(mesh->V.rows()), "template");
    g = new Reconstructor(*topo, mesh->V);
  }
  static void TearDownTestSuite() {
    delete g;
    delete topo;
    delete mesh;
  }
  static TriMesh* mesh;
  static Topology* topo;
  static Reconstructor* g;
};
TriMesh* TemplateFixture::mesh = nullptr;
Topology* TemplateFixture::topo = nullptr;
Reconstructor* TemplateFixture::g = nullptr;

}  // namespace

TEST_F(TemplateFixture, TopologyIsAClosedGenusZeroSurface) {
  EXPECT_TRUE(topo->isClosed());
  EXPECT_EQ(topo->numVertices() - topo->numEdges() + topo->numFaces(), 2);
  EXPECT_NO_THROW(topo->requireClosedConnected("template"));
}

TEST_F(TemplateFixture, RoundTripsArticulatedPosesToAMicrometre) {
  const double pi = std::numbers::pi;
  std::mt19937 rng(5);
  const LimbChain arm = templateLeftArm();
  const std::vector<Points> poses = {
      articulateLimb(mesh->V, arm, pi / 2, pi / 2),
      articulateLimb(mesh->V, arm, -0.5, -pi / 2),
      testmesh::transformed(articulateLimb(mesh->V, arm, 1.0, 2.5),
                            testmesh::randomRigidMotion(rng)),
      testmesh::smoothNoise(mesh->V, 0.01, 9),
  };
  for (const Points& pose : poses) {
    const Points V = g->reconstruct(computeRla(*topo, mesh->V, pose));
    EXPECT_LT(rigidAlignedMaxError(V, pose), 1e-6);
  }
}

TEST_F(TemplateFixture, ArticulationMovesOnlyTheArm) {
  const Points pose = articulateLimb(mesh->V, templateLeftArm(), 1.0, 1.0);
  const Rla x = computeRla(*topo, mesh->V, pose);
  int changed = 0;
  for (Eigen::Index e = 0; e < x.rl.size(); ++e)
    changed += std::abs(x.rl[e]) > 1e-9 || std::abs(x.ra[e]) > 1e-9;
  EXPECT_GT(changed, 0);
  EXPECT_LT(changed, topo->numEdges() / 5);
}

TEST_F(TemplateFixture, NoisyRlaGivesAFiniteMesh) {
  const Points pose = articulateLimb(mesh->V, templateLeftArm(), 1.5, 1.5);
  Rla x = computeRla(*topo, mesh->V, pose);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1e-2, 1e-2);
  for (Eigen::Index e = 0; e < x.rl.size(); ++e) {
    x.rl[e] += u(rng);
    x.ra[e] += u(rng);
  }
  EXPECT_TRUE(g->reconstruct(x).allFinite());
  x.rl[1234] *= 10.0;
  EXPECT_TRUE(g->reconstruct(x).allFinite());
}
