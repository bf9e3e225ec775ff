#pragma once
// A small random PanoMan model on a given mesh, for tests of the model file, the evaluator and
// the programs that read models. Every value is float32-exact, so save -> load is lossless.

#include <Eigen/SparseCore>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/geometry/topology.h"
#include "core/model/model.h"
#include "tests/support/test_meshes.h"

namespace panoman::testmodel {

// A double that float32 represents exactly, so save -> load is lossless.
inline double q(double x) { return static_cast<double>(static_cast<float>(x)); }

// #rows by #cols random sparse matrix, each entry present with probability `density`.
inline Eigen::SparseMatrix<double> randomSparse(int rows, int cols, double density, double scale,
                                                std::mt19937& rng) {
  std::bernoulli_distribution present(density);
  std::normal_distribution<double> n(0.0, scale);
  std::vector<Eigen::Triplet<double>> t;
  for (int c = 0; c < cols; ++c)
    for (int r = 0; r < rows; ++r)
      if (present(rng)) t.emplace_back(r, c, q(n(rng)));
  Eigen::SparseMatrix<double> m(rows, cols);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  return m;
}

inline Eigen::MatrixXd randomDense(Eigen::Index rows, Eigen::Index cols, double scale,
                                   std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, scale);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r) m(r, c) = q(n(rng));
  return m;
}

struct SynthSizes {
  int k[kModelGroups] = {4, 3, 2};  // components per group (both kinds)
  double density = 0.1;             // of the components
  int hidden = 5, coeffs = 3;       // H, P
  bool betaNeutral = true;
  int thetaHidden[2] = {4, 5};  // H1, H2 of the theta MLP; 0: none
  int expressions = 2;          // #X of the theta MLP
};

// A small random model on `mesh`: every value float32-exact.
inline PanoManModel syntheticModel(const TriMesh& mesh, const SynthSizes& s, unsigned seed) {
  std::mt19937 rng(seed);
  const Topology topo(mesh.F, static_cast<int>(mesh.V.rows()));
  const int nv = static_cast<int>(mesh.V.rows()), ne = topo.numEdges();
  PanoManModel m;
  m.faces = mesh.F;
  m.edges = topo.edges();
  m.shapeMean = mesh.V.unaryExpr([](double x) { return q(x); });
  m.shapeBasis = randomDense(kModelShapeComponents, 3 * nv, 0.01, rng);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      m.components[k][g].mean = randomDense(ne, 1, 0.001, rng);
      m.components[k][g].comp = randomSparse(ne, s.k[g], s.density, 0.01, rng);
    }
  const int nb = s.k[kGroupBody];
  m.mlp.w1 = randomDense(s.hidden, 2 * nb, 0.5, rng);
  m.mlp.b1 = randomDense(s.hidden, 1, 0.5, rng);
  m.mlp.w2 = randomDense(s.coeffs, s.hidden, 0.5, rng);
  m.mlp.b2 = randomDense(s.coeffs, 1, 0.5, rng);
  m.mlp.basis = randomDense(s.coeffs, 2 * ne, 0.001, rng);
  if (s.hidden > 0)
    m.mlp.basisMean = randomDense(2 * ne, 1, 0.001, rng);
  else
    m.mlp.basisMean = Eigen::VectorXd::Zero(2 * ne);
  if (s.betaNeutral) {
    m.betaNeutral.emplace();
    for (int k = 0; k < kModelKinds; ++k)
      for (int g = 0; g < kModelGroups; ++g)
        (*m.betaNeutral)[k][g] = randomDense(s.k[g], 1, 1.0, rng);
  }
  m.jointNames = {"pelvis", "épaule_l", "手"};
  m.jointParents = {-1, 0, 1};
  m.jointRegressor = randomSparse(3, nv, 0.05, 0.1, rng);
  if (s.thetaHidden[0] > 0) {
    ThetaMlp& t = m.thetaMlp;
    const int d = kModelShapeComponents + 3 * (3 - 1) + s.expressions;
    const int outputs = 2 * (s.k[0] + s.k[1] + s.k[2]);
    t.expressions = s.expressions;
    t.inputOffset = randomDense(d, 1, 0.1, rng);
    t.inputScale =
        randomDense(d, 1, 0.1, rng).unaryExpr([](double x) { return q(std::abs(x) + 0.5); });
    t.w1 = randomDense(s.thetaHidden[0], d, 0.5, rng);
    t.b1 = randomDense(s.thetaHidden[0], 1, 0.5, rng);
    t.w2 = randomDense(s.thetaHidden[1], s.thetaHidden[0], 0.5, rng);
    t.b2 = randomDense(s.thetaHidden[1], 1, 0.5, rng);
    t.w3 = randomDense(outputs, s.thetaHidden[1], 0.5, rng);
    t.b3 = randomDense(outputs, 1, 0.5, rng);
  }
  m.trainingData = "synthetic test model (seed " + std::to_string(seed) + ")";
  m.date = "2026-12-12T08:30:00Z";
  return m;
}

/// A small model on a twice-subdivided icosphere (642 vertices), made once: for the editor's
/// tests, which need a model but not the template.
inline const PanoManModel& icosphereModel() {
  static const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 11);
  return m;
}

}  // namespace panoman::testmodel
