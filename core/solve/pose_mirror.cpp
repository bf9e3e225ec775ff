#include "core/solve/pose_mirror.h"

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "core/base/error.h"

namespace panoman {
namespace {

/// Higham's scaled Newton iteration for the matrix sign function: X <- (mu X + (mu X)^-1) / 2,
/// mu = |det X|^(-1/n); converges quadratically to sign(A) for A with no eigenvalue on the
/// imaginary axis. A (numerically) singular A is nudged by 1e-9 I, so a component the mirror
/// sends to nothing keeps itself.
Eigen::MatrixXd matrixSign(Eigen::MatrixXd X) {
  const Eigen::Index n = X.rows();
  if (n == 0) return X;
  for (int it = 0; it < 100; ++it) {
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(X);
    double logDet = 0;
    const Eigen::MatrixXd& LU = lu.matrixLU();
    bool singular = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = std::abs(LU(i, i));
      if (!(d > 1e-300)) singular = true;
      logDet += std::log(std::max(d, 1e-300));
    }
    if (singular) {
      X += 1e-9 * Eigen::MatrixXd::Identity(n, n);
      continue;
    }
    const double mu = std::exp(-logDet / static_cast<double>(n));
    const Eigen::MatrixXd next = 0.5 * (mu * X + lu.inverse() / mu);
    const double change = (next - X).norm();
    X = next;
    if (change <= 1e-13 * std::max(1.0, X.norm())) break;
  }
  return X;
}

}  // namespace

std::vector<int> mirrorEdgeMap(const Topology& topo, const std::vector<int>& m) {
  const auto& E = topo.edges();
  if (static_cast<int>(m.size()) != topo.numVertices())
    throw Error("mirror: the vertex mirror map has " + std::to_string(m.size()) +
                " entries, the mesh " + std::to_string(topo.numVertices()) + " vertices");
  std::unordered_map<long long, int> index;
  index.reserve(static_cast<std::size_t>(E.rows()));
  const long long nv = topo.numVertices();
  for (Eigen::Index e = 0; e < E.rows(); ++e) index[E(e, 0) * nv + E(e, 1)] = static_cast<int>(e);
  std::vector<int> out(static_cast<std::size_t>(E.rows()));
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    int a = m[static_cast<std::size_t>(E(e, 0))], b = m[static_cast<std::size_t>(E(e, 1))];
    if (a > b) std::swap(a, b);
    const auto it = index.find(a * nv + b);
    if (it == index.end())
      throw Error("mirror: the mirror of edge " + std::to_string(E(e, 0)) + "-" +
                  std::to_string(E(e, 1)) + " is not an edge (the mesh is not mirror-symmetric)");
    out[static_cast<std::size_t>(e)] = it->second;
  }
  return out;
}

Points mirrorMesh(const Points& V, const std::vector<int>& m) {
  Points out(V.rows(), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    out.row(i) = V.row(m[static_cast<std::size_t>(i)]);
    out(i, 0) = -out(i, 0);
  }
  return out;
}

BetaMirror::BetaMirror(const PanoManModel& model, const std::vector<int>& vertexMirror)
    : model_(model) {
  const Topology topo(model.faces, model.numVertices());
  const std::vector<int> perm = mirrorEdgeMap(topo, vertexMirror);
  const Eigen::Index ne = topo.numEdges();
  // P x: (P x)(e) = x(perm(e)).
  std::vector<Eigen::Triplet<double>> pt;
  pt.reserve(static_cast<std::size_t>(ne));
  for (Eigen::Index e = 0; e < ne; ++e) pt.emplace_back(e, perm[static_cast<std::size_t>(e)], 1.0);
  Eigen::SparseMatrix<double> P(ne, ne);
  P.setFromTriplets(pt.begin(), pt.end());

  double asym2 = 0, norm2 = 0;
  for (int k = 0; k < kModelKinds; ++k) {
    // Every group of the kind stacked, as BetaFitter stacks them.
    Eigen::Index K = 0;
    for (int g = 0; g < kModelGroups; ++g) K += model.numComponents(k, g);
    std::vector<Eigen::Triplet<double>> ct;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(ne);
    Eigen::Index at = 0;
    for (int g = 0; g < kModelGroups; ++g) {
      const ModelComponents& c = model.components[k][g];
      mean += c.mean;
      for (int col = 0; col < c.comp.outerSize(); ++col)
        for (Eigen::SparseMatrix<double>::InnerIterator it(c.comp, col); it; ++it)
          ct.emplace_back(it.row(), at + col, it.value());
      at += c.numComponents();
    }
    Eigen::SparseMatrix<double> C(ne, K);
    C.setFromTriplets(ct.begin(), ct.end());
    const Eigen::SparseMatrix<double> PC = P * C;
    const Eigen::MatrixXd N = Eigen::MatrixXd(C.transpose() * C);
    const Eigen::MatrixXd G = Eigen::MatrixXd(C.transpose() * PC);
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> solve(N);
    const Eigen::MatrixXd A = solve.solve(G);
    const Eigen::VectorXd a = solve.solve(C.transpose() * (P * mean - mean));
    H_[k] = matrixSign(A);
    b_[k] = 0.5 * (a - H_[k] * a);
    involutionError_ = std::max(
        involutionError_, (H_[k] * H_[k] - Eigen::MatrixXd::Identity(K, K)).cwiseAbs().maxCoeff());
    // |P C - C A|^2 = |C|^2 - 2 tr(A^T G) + tr(A^T N A) (P is orthogonal).
    const double c2 = C.squaredNorm();
    asym2 += std::max(0.0, c2 - 2 * (A.transpose() * G).trace() + (A.transpose() * N * A).trace());
    norm2 += c2;
  }
  spanAsymmetry_ = norm2 > 0 ? std::sqrt(asym2 / norm2) : 0.0;
}

ModelParams BetaMirror::mirror(const ModelParams& p) const {
  ModelParams out = p;
  for (int k = 0; k < kModelKinds; ++k) {
    Eigen::VectorXd beta(H_[k].rows());
    Eigen::Index at = 0;
    for (int g = 0; g < kModelGroups; ++g) {
      const Eigen::Index K = model_.numComponents(k, g);
      if (p.beta[k][g].size() != K)
        throw Error("mirror: beta." + std::string(kModelGroupNames[g]) + "." + kModelKindNames[k] +
                    " has " + std::to_string(p.beta[k][g].size()) + " weights, the model " +
                    std::to_string(K));
      beta.segment(at, K) = p.beta[k][g];
      at += K;
    }
    const Eigen::VectorXd m = H_[k] * beta + b_[k];
    at = 0;
    for (int g = 0; g < kModelGroups; ++g) {
      const Eigen::Index K = model_.numComponents(k, g);
      out.beta[k][g] = m.segment(at, K);
      at += K;
    }
  }
  return out;
}

}  // namespace panoman
