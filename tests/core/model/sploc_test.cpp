#include "core/model/sploc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

/// Planted data on the edges of a unit icosphere: localized bumps with random weights + noise.
struct Planted {
  TriMesh mesh;
  Topology topo;
  EdgeGeodesicDistance dist;
  std::vector<int> centres;   // planted centre edges
  std::vector<double> radii;  // planted bump radii (m)
  std::vector<Eigen::VectorXd> bumps;
  Eigen::MatrixXd X;  // frames by edges, centred

  explicit Planted(int frames = 60, double noise = 1e-3)
      : mesh(testmesh::icosphere(3)),
        topo(mesh.F, static_cast<int>(mesh.V.rows())),
        dist(topo, mesh.V) {
    const std::vector<Eigen::Vector3d> dirs = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    radii = {0.3, 0.6, 0.3, 0.6};
    const int E = topo.numEdges();
    for (const auto& dir : dirs) {
      int best = 0;
      double bestDot = -2;
      for (int e = 0; e < E; ++e) {
        const Eigen::Vector3d m =
            0.5 * (mesh.V.row(topo.edges()(e, 0)) + mesh.V.row(topo.edges()(e, 1))).transpose();
        if (m.normalized().dot(dir) > bestDot) {
          bestDot = m.normalized().dot(dir);
          best = e;
        }
      }
      centres.push_back(best);
    }
    for (size_t j = 0; j < centres.size(); ++j) {
      const Eigen::VectorXd d = dist.from(centres[j]);
      Eigen::VectorXd b = Eigen::VectorXd::Zero(E);
      for (int i = 0; i < E; ++i)
        if (d(i) < radii[j]) b(i) = std::pow(1.0 - (d(i) / radii[j]) * (d(i) / radii[j]), 2);
      bumps.push_back(b);
    }
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::normal_distribution<double> g(0.0, noise);
    X.setZero(frames, E);
    for (int f = 0; f < frames; ++f) {
      for (const auto& b : bumps) X.row(f) += u(rng) * b.transpose();
      for (int i = 0; i < E; ++i) X(f, i) += g(rng);
    }
    X.rowwise() -= X.colwise().mean();
  }
};

SplocOptions plantedOptions() {
  SplocOptions o;
  o.components = 4;
  o.iterations = 12;
  o.sparsity = 0.05;
  o.minSupport_m = 0.2;
  o.maxSupport_m = 1.2;
  o.threads = 1;
  return o;
}

}  // namespace

TEST(SplocEdgeGeodesicDistance, IsBoundedByStraightLinesAndArcs) {
  const TriMesh s = testmesh::icosphere(2);
  const Topology topo(s.F, static_cast<int>(s.V.rows()));
  const EdgeGeodesicDistance dist(topo, s.V);
  ASSERT_EQ(dist.size(), topo.numEdges());
  auto mid = [&](int e) {
    return Eigen::Vector3d(0.5 * (s.V.row(topo.edges()(e, 0)) + s.V.row(topo.edges()(e, 1))));
  };
  const Eigen::VectorXd d0 = dist.from(0), d7 = dist.from(7);
  EXPECT_EQ(d0(0), 0.0);
  EXPECT_NEAR(d0(7), d7(0), 1e-12);
  for (int e = 0; e < topo.numEdges(); ++e) {
    ASSERT_TRUE(std::isfinite(d0(e)));  // closed, connected mesh
    EXPECT_GE(d0(e) + 1e-12, (mid(e) - mid(0)).norm());
    // Paths zig-zag through midpoints, but stay within a bounded factor of the great circle
    // plus about one edge.
    const double arc =
        std::acos(std::clamp(mid(e).normalized().dot(mid(0).normalized()), -1.0, 1.0));
    EXPECT_LE(d0(e), 1.6 * arc + 0.3);
  }
  EXPECT_THROW(dist.from(-1), Error);
  EXPECT_THROW(dist.from(topo.numEdges()), Error);
  EXPECT_THROW(EdgeGeodesicDistance(topo, Points(3, 3)), Error);
}

TEST(Sploc, RecoversPlantedLocalizedComponents) {
  const Planted p;
  const SplocOptions o = plantedOptions();
  const SplocResult r = computeSplocs(p.X, p.dist, o);
  const int n = p.topo.numEdges(), K = o.components;
  ASSERT_EQ(r.weights.rows(), p.X.rows());
  ASSERT_EQ(r.weights.cols(), K);
  ASSERT_EQ(r.components.rows(), n);
  ASSERT_EQ(r.components.cols(), K);
  ASSERT_EQ(r.centres.size(), static_cast<size_t>(K));
  ASSERT_EQ(r.support_m.size(), static_cast<size_t>(K));
  ASSERT_EQ(r.energy.size(), static_cast<size_t>(o.iterations));

  // Reconstruction: small compared with the data.
  const Eigen::MatrixXd C = Eigen::MatrixXd(r.components);  // n by K
  const Eigen::MatrixXd rec = r.weights * C.transpose();
  EXPECT_LT((p.X - rec).norm(), 0.05 * p.X.norm());
  EXPECT_LE(r.weights.cwiseAbs().maxCoeff(), 1.0 + 1e-12);

  std::vector<bool> matched(p.bumps.size(), false);
  for (int k = 0; k < K; ++k) {
    const Eigen::VectorXd d = p.dist.from(r.centres[static_cast<size_t>(k)]);
    const Eigen::VectorXd c = C.col(k);
    // Sparse and local: every non-zero within the hard cut-off, 95 % of the mass in the support.
    int nnz = 0;
    double mass = 0, inside = 0;
    for (int i = 0; i < n; ++i)
      if (c(i) != 0.0) {
        ++nnz;
        EXPECT_LT(d(i), o.maxSupport_m);
        mass += std::abs(c(i));
        if (d(i) <= r.support_m[static_cast<size_t>(k)]) inside += std::abs(c(i));
      }
    EXPECT_GT(nnz, 0);
    EXPECT_LT(nnz, n / 5);
    EXPECT_GE(inside, 0.95 * mass - 1e-12);
    EXPECT_GE(r.support_m[static_cast<size_t>(k)], o.minSupport_m);
    EXPECT_LE(r.support_m[static_cast<size_t>(k)], o.maxSupport_m);
    // Matches one planted bump: nearly parallel, centred inside it.
    for (size_t j = 0; j < p.bumps.size(); ++j) {
      const double cosine = std::abs(c.dot(p.bumps[j])) / (c.norm() * p.bumps[j].norm());
      if (cosine > 0.95) {
        EXPECT_FALSE(matched[j]) << "bump " << j << " matched twice";
        matched[j] = true;
        EXPECT_LT(d(p.centres[j]), p.radii[j]);
      }
    }
  }
  for (size_t j = 0; j < p.bumps.size(); ++j) EXPECT_TRUE(matched[j]) << "bump " << j;

  // Adaptive supports follow the bumps' sizes: wide bumps get wider supports than narrow ones.
  double narrow = 0, wide = 0;
  for (int k = 0; k < K; ++k) {
    const Eigen::VectorXd c = C.col(k);
    const size_t j = std::abs(c.dot(p.bumps[0])) + std::abs(c.dot(p.bumps[2])) >
                             std::abs(c.dot(p.bumps[1])) + std::abs(c.dot(p.bumps[3]))
                         ? 0
                         : 1;
    (j == 0 ? narrow : wide) =
        std::max(j == 0 ? narrow : wide, r.support_m[static_cast<size_t>(k)]);
  }
  EXPECT_LT(narrow, wide);
}

TEST(Sploc, EnergyNeverIncreases) {
  const Planted p;
  SplocOptions o = plantedOptions();
  o.adaptiveSupport = false;
  o.admmIterations = 3;  // inexact C-steps: the safeguard must still keep E monotone
  std::vector<double> seen;
  o.progress = [&](int iter, double energy) {
    EXPECT_EQ(iter, static_cast<int>(seen.size()));
    seen.push_back(energy);
  };
  const SplocResult r = computeSplocs(p.X, p.dist, o);
  ASSERT_EQ(r.energy.size(), static_cast<size_t>(o.iterations));
  EXPECT_EQ(seen, r.energy);
  for (size_t t = 1; t < r.energy.size(); ++t) EXPECT_LE(r.energy[t], r.energy[t - 1]);
  EXPECT_LT(r.energy.back(), r.energy.front());
  for (double s : r.support_m) EXPECT_EQ(s, o.maxSupport_m);

  // Adaptive supports are only kept within the energy an iteration gains: still monotone.
  o.adaptiveSupport = true;
  o.progress = nullptr;
  const SplocResult a = computeSplocs(p.X, p.dist, o);
  for (size_t t = 1; t < a.energy.size(); ++t) EXPECT_LE(a.energy[t], a.energy[t - 1]);
  EXPECT_LT(a.energy.back(), a.energy.front());
  bool adapted = false;
  for (double s : a.support_m) adapted = adapted || s < o.maxSupport_m;
  EXPECT_TRUE(adapted);
}

TEST(Sploc, SameResultForAnyThreadCount) {
  const Planted p;
  SplocOptions o = plantedOptions();
  o.iterations = 4;
  ASSERT_GT(p.topo.numEdges(), 1024);  // several work blocks
  const SplocResult one = computeSplocs(p.X, p.dist, o);
  o.threads = 2;
  const SplocResult two = computeSplocs(p.X, p.dist, o);
  o.threads = 3;
  const SplocResult three = computeSplocs(p.X, p.dist, o);
  for (const SplocResult* r : {&two, &three}) {
    EXPECT_EQ(one.weights, r->weights);
    EXPECT_EQ(Eigen::MatrixXd(one.components), Eigen::MatrixXd(r->components));
    EXPECT_EQ(one.centres, r->centres);
    EXPECT_EQ(one.support_m, r->support_m);
    EXPECT_EQ(one.energy, r->energy);
  }
}

TEST(Sploc, WeightsOfTrainingDataAreReproduced) {
  const Planted p;
  const SplocResult r = computeSplocs(p.X, p.dist, plantedOptions());
  const Eigen::MatrixXd W = splocWeights(r.components, p.X);
  ASSERT_EQ(W.rows(), r.weights.rows());
  ASSERT_EQ(W.cols(), r.weights.cols());
  EXPECT_LT((W - r.weights).cwiseAbs().maxCoeff(), 1e-8);
  // Columns normalised to max |W| = 1.
  for (int k = 0; k < W.cols(); ++k)
    EXPECT_NEAR(r.weights.col(k).cwiseAbs().maxCoeff(), 1.0, 1e-12);
  // New data made of the components is fitted exactly.
  const Eigen::MatrixXd W2 = Eigen::MatrixXd::Random(5, W.cols());
  const Eigen::MatrixXd X2 = W2 * Eigen::MatrixXd(r.components).transpose();
  EXPECT_LT((splocWeights(r.components, X2) - W2).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Sploc, BadInputThrows) {
  const Planted p(6);
  SplocOptions o = plantedOptions();
  o.iterations = 1;
  o.components = 7;  // more components than frames
  EXPECT_THROW(computeSplocs(p.X, p.dist, o), Error);
  o.components = 0;
  EXPECT_THROW(computeSplocs(p.X, p.dist, o), Error);
  o.components = 2;
  Eigen::MatrixXd bad = p.X;
  bad(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(computeSplocs(bad, p.dist, o), Error);
  EXPECT_THROW(computeSplocs(p.X.leftCols(100), p.dist, o), Error);  // size mismatch
  SplocOptions b = o;
  b.minSupport_m = 2.0;  // > maxSupport_m
  EXPECT_THROW(computeSplocs(p.X, p.dist, b), Error);
  b = o;
  b.rho = 0;
  EXPECT_THROW(computeSplocs(p.X, p.dist, b), Error);
  b = o;
  b.threads = 0;
  EXPECT_THROW(computeSplocs(p.X, p.dist, b), Error);
  EXPECT_NO_THROW(computeSplocs(p.X, p.dist, o));

  const SplocResult r = computeSplocs(p.X, p.dist, o);
  EXPECT_THROW(splocWeights(r.components, p.X.leftCols(10)), Error);
  EXPECT_THROW(splocWeights(r.components, bad), Error);
}
