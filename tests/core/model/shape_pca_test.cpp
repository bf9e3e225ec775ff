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

TEST(ShapePca, SliderFirstSpansTheChosenShapesFirst) {
  // The chosen shapes vary along bump1 and bump2 only; every other shape adds bump3. The first two
  // components must span the chosen family exactly, the third must be bump3's direction, and the
  // two stages must be orthogonal.
  const TriMesh s = testmesh::icosphere(2);
  const Points b1 = testmesh::smoothNoise(s.V, 0.1, 1) - s.V;
  const Points b2 = testmesh::smoothNoise(s.V, 0.1, 2) - s.V;
  const Points b3 = testmesh::smoothNoise(s.V, 0.3, 3) - s.V;
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  std::vector<Points> shapes;
  std::vector<std::int32_t> chosen;
  for (int i = 0; i < 40; ++i) {
    Points x = s.V + n(rng) * b1 + 0.5 * n(rng) * b2;
    if (i % 2 == 1) x += 2.0 * n(rng) * b3;  // the largest variance, but not the sliders'
    if (i % 2 == 0) chosen.push_back(i);
    shapes.push_back(x);
  }
  const ShapePca pca = sliderFirstShapePca(shapes, chosen, s.V, 3, 2);
  ASSERT_EQ(pca.basis.rows(), 3);
  ShapePca first = pca;
  first.basis = pca.basis.topRows(2);
  for (const std::int32_t i : chosen) {
    const Points back = shapeFromAlpha(first, alphaFromShape(first, shapes[i]));
    EXPECT_LT((back - shapes[i]).cwiseAbs().maxCoeff(), 1e-9);
  }
  const Eigen::VectorXd u3 = pca.basis.row(2).normalized().transpose();
  const Eigen::VectorXd d3 = Eigen::Map<const Eigen::VectorXd>(b3.data(), b3.size()).normalized();
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(pca.basis.row(i).normalized().dot(u3), 0.0, 1e-9);
  // bump3 minus its part in the sliders' span is the third direction.
  Eigen::MatrixXd Q = pca.basis.topRows(2).transpose();
  const Eigen::VectorXd r3 =
      (d3 - Q * (Q.transpose() * Q).ldlt().solve(Q.transpose() * d3)).normalized();
  EXPECT_NEAR(std::abs(u3.dot(r3)), 1.0, 1e-9);
  // Without a usable choice it is the one-stage PCA.
  const ShapePca plain = computeShapePcaAbout(shapes, s.V, 3);
  const ShapePca none = sliderFirstShapePca(shapes, {}, s.V, 3, 2);
  EXPECT_LT((none.basis - plain.basis).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(sliderFirstShapePca(shapes, {0, 2, 99}, s.V, 3, 2), Error);
}
