#include "core/geometry/rla.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <vector>

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

Vec3 point(const Points& V, int i) { return V.row(i).transpose(); }

}  // namespace

double wrapAngle(double a) {
  constexpr double pi = std::numbers::pi;
  a = std::remainder(a, 2.0 * pi);  // in [-pi, pi]
  return a <= -pi ? a + 2.0 * pi : a;
}

Eigen::VectorXd computeEdgeLengths(const Topology& topo, const Points& V) {
  const auto& E = topo.edges();
  Eigen::VectorXd l(topo.numEdges());
  for (int e = 0; e < topo.numEdges(); ++e) l[e] = (V.row(E(e, 1)) - V.row(E(e, 0))).norm();
  return l;
}

Eigen::VectorXd computeDihedralAngles(const Topology& topo, const Points& V) {
  const auto& E = topo.edges();
  const auto& O = topo.edgeOpposite();
  Eigen::VectorXd a = Eigen::VectorXd::Zero(topo.numEdges());
  for (int e = 0; e < topo.numEdges(); ++e) {
    if (O(e, 0) < 0 || O(e, 1) < 0) continue;
    const Vec3 x1 = point(V, E(e, 0)), x2 = point(V, E(e, 1));
    const Vec3 d = x2 - x1;
    // Face 0 runs x1 -> x2 -> p0, face 1 runs x2 -> x1 -> p1.
    const Vec3 n0 = d.cross(point(V, O(e, 0)) - x1);
    const Vec3 n1 = (x1 - x2).cross(point(V, O(e, 1)) - x2);
    const double s = n0.cross(n1).dot(d) / d.norm();
    a[e] = std::atan2(s, n0.dot(n1));
  }
  return a;
}

RlaRest computeRlaRest(const Topology& topo, const Points& rest) {
  return {computeEdgeLengths(topo, rest), computeDihedralAngles(topo, rest)};
}

Rla computeRla(const Topology& topo, const RlaRest& rest, const Points& pose) {
  Rla x;
  x.rl = computeEdgeLengths(topo, pose).cwiseQuotient(rest.lengths).array() - 1.0;
  x.ra = computeDihedralAngles(topo, pose) - rest.angles;
  for (Eigen::Index e = 0; e < x.ra.size(); ++e) x.ra[e] = wrapAngle(x.ra[e]);
  return x;
}

Rla computeRla(const Topology& topo, const Points& rest, const Points& pose) {
  return computeRla(topo, computeRlaRest(topo, rest), pose);
}

Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> edgeLengthGradients(const Topology& topo,
                                                                              const Points& V) {
  const auto& E = topo.edges();
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> g(topo.numEdges(), 6);
  for (int e = 0; e < topo.numEdges(); ++e) {
    const Vec3 u = (point(V, E(e, 1)) - point(V, E(e, 0))).normalized();
    g.block<1, 3>(e, 0) = -u.transpose();
    g.block<1, 3>(e, 3) = u.transpose();
  }
  return g;
}

Eigen::Matrix<double, Eigen::Dynamic, 12, Eigen::RowMajor> dihedralAngleGradients(
    const Topology& topo, const Points& V) {
  const auto& E = topo.edges();
  const auto& O = topo.edgeOpposite();
  Eigen::Matrix<double, Eigen::Dynamic, 12, Eigen::RowMajor> g =
      Eigen::Matrix<double, Eigen::Dynamic, 12, Eigen::RowMajor>::Zero(topo.numEdges(), 12);
  for (int e = 0; e < topo.numEdges(); ++e) {
    if (O(e, 0) < 0 || O(e, 1) < 0) continue;
    const Vec3 x1 = point(V, E(e, 0)), x2 = point(V, E(e, 1));
    const Vec3 p0 = point(V, O(e, 0)), p1 = point(V, O(e, 1));
    const Vec3 d = x2 - x1;
    const double dd = d.squaredNorm();
    // Unnormalised normals; |N| = 2 * area = |d| * height, so N / |N|^2 = n / (|d| h).
    const Vec3 N0 = d.cross(p0 - x1);
    const Vec3 N1 = (x1 - x2).cross(p1 - x2);
    const double len = std::sqrt(dd);
    // Moving an opposite vertex along its face's outward normal flattens the hinge:
    // d a / d p_s = -n_s / h_s.
    const Vec3 g0 = -len * N0 / N0.squaredNorm();
    const Vec3 g1 = -len * N1 / N1.squaredNorm();
    // Edge vertices take the opposite share by lever rule (translation invariance).
    const double s0 = (p0 - x1).dot(d) / dd, s1 = (p1 - x1).dot(d) / dd;
    g.block<1, 3>(e, 0) = (-(1.0 - s0) * g0 - (1.0 - s1) * g1).transpose();
    g.block<1, 3>(e, 3) = (-s0 * g0 - s1 * g1).transpose();
    g.block<1, 3>(e, 6) = g0.transpose();
    g.block<1, 3>(e, 9) = g1.transpose();
  }
  return g;
}

namespace {

template <int Cols>
Eigen::SparseMatrix<double> assembleJacobian(
    const Topology& topo, const Eigen::Matrix<double, Eigen::Dynamic, Cols, Eigen::RowMajor>& g,
    const Eigen::VectorXd* scale) {
  const auto& E = topo.edges();
  const auto& O = topo.edgeOpposite();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(topo.numEdges()) * Cols);
  for (int e = 0; e < topo.numEdges(); ++e) {
    const int verts[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    const double s = scale ? 1.0 / (*scale)[e] : 1.0;
    for (int b = 0; b < Cols / 3; ++b) {
      if (verts[b] < 0) continue;
      for (int c = 0; c < 3; ++c) {
        const double v = g(e, 3 * b + c);
        if (v != 0.0) t.emplace_back(e, 3 * verts[b] + c, s * v);
      }
    }
  }
  Eigen::SparseMatrix<double> J(topo.numEdges(), 3 * topo.numVertices());
  J.setFromTriplets(t.begin(), t.end());
  return J;
}

}  // namespace

Eigen::SparseMatrix<double> rlJacobian(const Topology& topo, const Points& rest,
                                       const Points& pose) {
  const Eigen::VectorXd l0 = computeEdgeLengths(topo, rest);
  return assembleJacobian<6>(topo, edgeLengthGradients(topo, pose), &l0);
}

Eigen::SparseMatrix<double> raJacobian(const Topology& topo, const Points& pose) {
  return assembleJacobian<12>(topo, dihedralAngleGradients(topo, pose), nullptr);
}

}  // namespace panoman
