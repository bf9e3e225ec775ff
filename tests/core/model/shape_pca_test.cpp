#include "core/model/shape_pca.h"

#include <gtest/gtest.h>

#include <random>

#include "core/base/error.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

TEST(ShapePca, RecoversALowDimensionalFamily) {
  // Shapes = sphere + a * bump1 + b * bump2: two components explain everything.
  const TriMesh s = testmesh::icosphere(2);
  const Points bump1 = testmesh::smoothNoise(s.V, 0.1, 1) - s.V;
  const Points bump2 = testmesh::smoothNoise(s.V, 0.1, 2) - s.V;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  std::vector<Points> shapes;
  for (int i = 0; i < 40; ++i) shapes.push_back(s.V + n(rng) * bump1 + 0.5 * n(rng) * bump2);
  const ShapePca pca = computeShapePca(shapes, 3);
  EXPECT_NEAR(pca.explainedVariance.head(2).sum(), 1.0, 1e-9);
  EXPECT_LT(pca.explainedVariance[2], 1e-9);
  EXPECT_GE(pca.explainedVariance[0], pca.explainedVariance[1]);
  for (const Points& x : shapes) {
    const Points back = shapeFromAlpha(pca, alphaFromShape(pca, x));
    EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Basis rows (of the components that carry variance) are orthogonal with norms equal to the
  // standard deviations.
  const Eigen::MatrixXd G = pca.basis * pca.basis.transpose();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      EXPECT_NEAR(G(i, j), i == j ? pca.stddev[i] * pca.stddev[i] : 0.0, 1e-9);
}

TEST(ShapePca, RejectsTooFewShapes) {
  const TriMesh s = testmesh::icosphere(1);
  EXPECT_THROW(computeShapePca({s.V, s.V}, 2), Error);
  EXPECT_THROW(shapeFromAlpha(computeShapePca({s.V, s.V, s.V}, 1), Eigen::VectorXd::Zero(2)),
               Error);
}
