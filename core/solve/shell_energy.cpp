#include "core/solve/shell_energy.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/base/error.h"
#include "core/geometry/rla.h"

namespace panoman {
namespace {

using Eigen::Index;
using Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;

Vec3 point(const Points& V, int i) { return V.row(i).transpose(); }

/// Gradients of one edge's length (2 vertices) and dihedral angle (4 vertices) at V, as in
/// core/geometry/rla.cpp (edgeLengthGradients, dihedralAngleGradients), plus the values themselves.
struct EdgeLocal {
  double length, angle;
  Vec3 gl[2];  // d l / d x for edges(e,0), edges(e,1)
  Vec3 ga[4];  // d a / d x for edges(e,0), edges(e,1), opposite(e,0), opposite(e,1)
};

EdgeLocal edgeLocal(const Points& V, int i0, int i1, int o0, int o1) {
  EdgeLocal r;
  const Vec3 x1 = point(V, i0), x2 = point(V, i1), p0 = point(V, o0), p1 = point(V, o1);
  const Vec3 d = x2 - x1;
  const double dd = d.squaredNorm();
  const double len = std::sqrt(dd);
  r.length = len;
  const Vec3 u = len > 0 ? Vec3(d / len) : Vec3::Zero();
  r.gl[0] = -u;
  r.gl[1] = u;
  // Face 0 runs x1 -> x2 -> p0, face 1 runs x2 -> x1 -> p1 (Topology's convention).
  const Vec3 N0 = d.cross(p0 - x1);
  const Vec3 N1 = (x1 - x2).cross(p1 - x2);
  r.angle = len > 0 ? std::atan2(N0.cross(N1).dot(d) / len, N0.dot(N1)) : 0.0;
  const double n0 = N0.squaredNorm(), n1 = N1.squaredNorm();
  if (n0 <= 0 || n1 <= 0 || dd <= 0) {
    for (auto& g : r.ga) g.setZero();  // a degenerate hinge has no angle to bend
    return r;
  }
  const Vec3 g0 = -len * N0 / n0;
  const Vec3 g1 = -len * N1 / n1;
  const double s0 = (p0 - x1).dot(d) / dd, s1 = (p1 - x1).dot(d) / dd;
  r.ga[0] = -(1.0 - s0) * g0 - (1.0 - s1) * g1;
  r.ga[1] = -s0 * g0 - s1 * g1;
  r.ga[2] = g0;
  r.ga[3] = g1;
  return r;
}

/// wrapAngle of the difference of an angle in [-pi, pi] and a target in (-2 pi, 2 pi], without
/// std::remainder (a tenth of a gradient evaluation's time).
double wrapDifference(double a) {
  constexpr double pi = std::numbers::pi;
  if (!(std::abs(a) < 4 * pi)) return wrapAngle(a);
  if (a > pi) a -= 2 * pi;
  if (a > pi) a -= 2 * pi;
  if (a <= -pi) a += 2 * pi;
  if (a <= -pi) a += 2 * pi;
  return a;
}

void requireFinite(const VectorXd& x, int n, const char* what) {
  if (x.size() != n)
    throw Error(std::string("shell energy: ") + what + " has " + std::to_string(x.size()) +
                " entries, expected " + std::to_string(n));
  if (!x.allFinite()) throw Error(std::string("shell energy: ") + what + " is not finite");
}

}  // namespace

ShellEnergy::ShellEnergy(const Topology& topo, const Points& rest) : topo_(topo) {
  if (!topo.isClosed())
    throw Error("shell energy: the mesh has " + std::to_string(topo.numBoundaryEdges()) +
                " boundary edges; it must be closed");
  const VectorXd zero = VectorXd::Zero(topo.numEdges());
  setTargets(rest, zero, zero);
  buildPattern();
}

void ShellEnergy::setTargets(const Points& rest, const VectorXd& rl, const VectorXd& ra) {
  const int ne = topo_.numEdges();
  if (rest.rows() != topo_.numVertices() || !rest.allFinite())
    throw Error("shell energy: the rest shape must be " + std::to_string(topo_.numVertices()) +
                " finite points");
  VectorXd length = computeEdgeLengths(topo_, rest);
  VectorXd angle = computeDihedralAngles(topo_, rest);
  VectorXd area(topo_.numFaces());
  const Triangles& F = topo_.faces();
  for (int f = 0; f < topo_.numFaces(); ++f) {
    const Vec3 a = point(rest, F(f, 0)), b = point(rest, F(f, 1)), c = point(rest, F(f, 2));
    area[f] = 0.5 * (b - a).cross(c - a).norm();
    if (!(area[f] > 0)) throw Error("shell energy: rest triangle " + std::to_string(f) + " is degenerate");
  }
  VectorXd w(ne);
  for (int e = 0; e < ne; ++e) {
    const double A = area[topo_.edgeFaces()(e, 0)] + area[topo_.edgeFaces()(e, 1)];
    w[e] = length[e] * length[e] / A;
  }
  restLength_ = std::move(length);
  restAngle_ = std::move(angle);
  bendWeight_ = std::move(w);
  sqrtBend_ = bendWeight_.cwiseSqrt();
  setTargets(rl, ra);
}

void ShellEnergy::setTargets(const VectorXd& rl, const VectorXd& ra) {
  requireFinite(rl, topo_.numEdges(), "RL");
  requireFinite(ra, topo_.numEdges(), "RA");
  targetLength_ = restLength_.cwiseProduct((1.0 + rl.array()).matrix());
  targetAngle_ = restAngle_ + ra;
}

void ShellEnergy::setConstraints(std::vector<PointConstraint> constraints, double lambda) {
  if (!(lambda > 0) || !std::isfinite(lambda))
    throw Error("shell energy: lambda must be positive and finite");
  std::vector<std::vector<int>> verts(constraints.size());
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const PointConstraint& c = constraints[k];
    const std::string what = "constraint " + std::to_string(k) + (c.name.empty() ? "" : " (" + c.name + ")");
    if (c.coefficients.empty()) throw Error("shell energy: " + what + " has no vertices");
    if (!c.target.allFinite() || !std::isfinite(c.weight) || c.weight < 0)
      throw Error("shell energy: " + what + " has a target or weight that is not finite, or a negative weight");
    for (const auto& [v, coef] : c.coefficients) {
      if (v < 0 || v >= topo_.numVertices())
        throw Error("shell energy: " + what + " names vertex " + std::to_string(v) +
                    ", out of range [0, " + std::to_string(topo_.numVertices()) + ")");
      if (!std::isfinite(coef)) throw Error("shell energy: " + what + " has a non-finite coefficient");
      verts[k].push_back(v);
    }
    std::sort(verts[k].begin(), verts[k].end());
    if (std::adjacent_find(verts[k].begin(), verts[k].end()) != verts[k].end())
      throw Error("shell energy: " + what + " repeats a vertex");
  }
  constraints_ = std::move(constraints);
  lambda_ = lambda;
  if (verts != constraintVertices_) {
    constraintVertices_ = std::move(verts);
    buildPattern();
  } else {
    buildConstraintBlocks();  // same vertices, perhaps in another order
  }
}

void ShellEnergy::setConstraintTarget(int k, const Eigen::Vector3d& target) {
  if (k < 0 || k >= static_cast<int>(constraints_.size()) || !target.allFinite())
    throw Error("shell energy: constraint " + std::to_string(k) + " does not exist or the target is not finite");
  constraints_[static_cast<std::size_t>(k)].target = target;
}

std::int64_t ShellEnergy::blockOffset(int a, int b) const {
  const auto first = blockRows_.begin() + blockStart_[static_cast<std::size_t>(b)];
  const auto last = blockRows_.begin() + blockStart_[static_cast<std::size_t>(b) + 1];
  const auto it = std::lower_bound(first, last, a);
  return 9 * static_cast<std::int64_t>(blockStart_[static_cast<std::size_t>(b)]) +
         3 * static_cast<std::int64_t>(it - first);
}

void ShellEnergy::buildPattern() {
  const int nv = topo_.numVertices();
  const auto& E = topo_.edges();
  const auto& O = topo_.edgeOpposite();
  std::vector<std::vector<int>> cols(static_cast<std::size_t>(nv));
  auto couple = [&](const int* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) cols[static_cast<std::size_t>(v[j])].push_back(v[i]);
  };
  for (int e = 0; e < topo_.numEdges(); ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    couple(v, 4);
  }
  for (const auto& cv : constraintVertices_) couple(cv.data(), cv.size());
  blockStart_.assign(static_cast<std::size_t>(nv) + 1, 0);
  blockRows_.clear();
  for (int b = 0; b < nv; ++b) {
    auto& c = cols[static_cast<std::size_t>(b)];
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    blockRows_.insert(blockRows_.end(), c.begin(), c.end());
    blockStart_[static_cast<std::size_t>(b) + 1] = static_cast<int>(blockRows_.size());
  }
  // Scalar pattern: column 3b + c holds rows 3a .. 3a + 2 of every block row a of column b.
  const Index n = 3 * static_cast<Index>(nv);
  const Index nnz = 9 * static_cast<Index>(blockRows_.size());
  pattern_ = Eigen::SparseMatrix<double>(n, n);
  pattern_.resizeNonZeros(nnz);
  auto* outer = pattern_.outerIndexPtr();
  auto* inner = pattern_.innerIndexPtr();
  Index pos = 0;
  for (int b = 0; b < nv; ++b) {
    for (int c = 0; c < 3; ++c) {
      outer[3 * b + c] = static_cast<int>(pos);
      for (int k = blockStart_[static_cast<std::size_t>(b)]; k < blockStart_[static_cast<std::size_t>(b) + 1]; ++k)
        for (int r = 0; r < 3; ++r) inner[pos++] = 3 * blockRows_[static_cast<std::size_t>(k)] + r;
    }
  }
  outer[n] = static_cast<int>(pos);
  std::fill(pattern_.valuePtr(), pattern_.valuePtr() + nnz, 0.0);
  edgeBlocks_.resize(static_cast<std::size_t>(topo_.numEdges()) * 16);
  for (int e = 0; e < topo_.numEdges(); ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        edgeBlocks_[static_cast<std::size_t>(e) * 16 + static_cast<std::size_t>(4 * i + j)] = blockOffset(v[i], v[j]);
  }
  buildConstraintBlocks();
  ++patternVersion_;
}

void ShellEnergy::buildConstraintBlocks() {
  constraintBlocks_.assign(constraints_.size(), {});
  for (std::size_t k = 0; k < constraints_.size(); ++k) {
    // In the order of the constraint's coefficients (not sorted), so assembly can pair them.
    const auto& co = constraints_[k].coefficients;
    auto& blocks = constraintBlocks_[k];
    for (const auto& ci : co)
      for (const auto& cj : co) blocks.push_back(blockOffset(ci.first, cj.first));
  }
}

ShellEnergyParts ShellEnergy::energy(const Points& V) const {
  const VectorXd r = residuals(V);
  const Index ne = topo_.numEdges();
  ShellEnergyParts p;
  p.stretch = r.head(ne).squaredNorm();
  p.bend = r.segment(ne, ne).squaredNorm();
  p.constraint = r.tail(r.size() - 2 * ne).squaredNorm();
  return p;
}

VectorXd ShellEnergy::residuals(const Points& V) const {
  if (V.rows() != topo_.numVertices()) throw Error("shell energy: wrong vertex count");
  const int ne = topo_.numEdges();
  const VectorXd l = computeEdgeLengths(topo_, V);
  const VectorXd a = computeDihedralAngles(topo_, V);
  VectorXd r(2 * static_cast<Index>(ne) + 3 * static_cast<Index>(constraints_.size()));
  for (int e = 0; e < ne; ++e) {
    r[e] = (l[e] - targetLength_[e]) / restLength_[e];
    r[ne + e] = sqrtBend_[e] * wrapAngle(a[e] - targetAngle_[e]);
  }
  for (std::size_t k = 0; k < constraints_.size(); ++k) {
    const PointConstraint& c = constraints_[k];
    Vec3 p = Vec3::Zero();
    for (const auto& [v, coef] : c.coefficients) p += coef * point(V, v);
    r.segment<3>(2 * ne + 3 * static_cast<Index>(k)) = std::sqrt(lambda_ * c.weight) * (p - c.target);
  }
  return r;
}

Eigen::SparseMatrix<double, Eigen::RowMajor> ShellEnergy::jacobian(const Points& V) const {
  if (V.rows() != topo_.numVertices()) throw Error("shell energy: wrong vertex count");
  const int ne = topo_.numEdges();
  const auto& E = topo_.edges();
  const auto& O = topo_.edgeOpposite();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(ne) * 18);
  for (int e = 0; e < ne; ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    const EdgeLocal x = edgeLocal(V, v[0], v[1], v[2], v[3]);
    for (int i = 0; i < 2; ++i)
      for (int c = 0; c < 3; ++c) t.emplace_back(e, 3 * v[i] + c, x.gl[i][c] / restLength_[e]);
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) t.emplace_back(ne + e, 3 * v[i] + c, sqrtBend_[e] * x.ga[i][c]);
  }
  for (std::size_t k = 0; k < constraints_.size(); ++k) {
    const double s = std::sqrt(lambda_ * constraints_[k].weight);
    for (const auto& [vi, coef] : constraints_[k].coefficients)
      for (int c = 0; c < 3; ++c)
        t.emplace_back(2 * ne + 3 * static_cast<int>(k) + c, 3 * vi + c, s * coef);
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor> J(
      2 * static_cast<Index>(ne) + 3 * static_cast<Index>(constraints_.size()),
      3 * static_cast<Index>(topo_.numVertices()));
  J.setFromTriplets(t.begin(), t.end());
  return J;
}

ShellEnergyParts ShellEnergy::normalEquations(const Points& V, Eigen::SparseMatrix<double>& H,
                                              VectorXd& g) const {
  if (V.rows() != topo_.numVertices()) throw Error("shell energy: wrong vertex count");
  if (H.rows() != pattern_.rows() || H.nonZeros() != pattern_.nonZeros() ||
      !std::equal(H.outerIndexPtr(), H.outerIndexPtr() + H.outerSize() + 1, pattern_.outerIndexPtr()))
    H = pattern_;
  double* h = H.valuePtr();
  std::fill(h, h + H.nonZeros(), 0.0);
  g.setZero(3 * static_cast<Index>(topo_.numVertices()));
  const int ne = topo_.numEdges();
  const auto& E = topo_.edges();
  const auto& O = topo_.edgeOpposite();
  auto stride = [&](int b) {
    return 3 * static_cast<std::int64_t>(blockStart_[static_cast<std::size_t>(b) + 1] -
                                         blockStart_[static_cast<std::size_t>(b)]);
  };
  // Adds s * u v^T into block (a, b) at offset `off` (entry (3a + r, 3b + c)).
  auto addOuter = [&](std::int64_t off, int b, double s, const Vec3& u, const Vec3& v) {
    const std::int64_t st = stride(b);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) h[off + c * st + r] += s * u[r] * v[c];
  };
  ShellEnergyParts parts;
  for (int e = 0; e < ne; ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    const EdgeLocal x = edgeLocal(V, v[0], v[1], v[2], v[3]);
    const std::int64_t* blocks = &edgeBlocks_[static_cast<std::size_t>(e) * 16];
    // Stretch: r = (l - l*) / l_rest, dr/dx = gl / l_rest.
    const double il = 1.0 / restLength_[e];
    const double rs = (x.length - targetLength_[e]) * il;
    parts.stretch += rs * rs;
    for (int i = 0; i < 2; ++i) {
      g.segment<3>(3 * v[i]) += rs * il * x.gl[i];
      for (int j = 0; j < 2; ++j) addOuter(blocks[4 * i + j], v[j], il * il, x.gl[i], x.gl[j]);
    }
    // Bend: r = sqrt(w) wrap(a - a*), dr/dx = sqrt(w) ga.
    const double rb = wrapAngle(x.angle - targetAngle_[e]);
    const double w = bendWeight_[e];
    parts.bend += w * rb * rb;
    for (int i = 0; i < 4; ++i) {
      g.segment<3>(3 * v[i]) += w * rb * x.ga[i];
      for (int j = 0; j < 4; ++j) addOuter(blocks[4 * i + j], v[j], w, x.ga[i], x.ga[j]);
    }
  }
  for (std::size_t k = 0; k < constraints_.size(); ++k) {
    const PointConstraint& c = constraints_[k];
    const double s = lambda_ * c.weight;
    Vec3 p = -c.target;
    for (const auto& [vi, coef] : c.coefficients) p += coef * point(V, vi);
    parts.constraint += s * p.squaredNorm();
    const auto& co = c.coefficients;
    const std::int64_t* blocks = constraintBlocks_[k].data();
    for (std::size_t i = 0; i < co.size(); ++i) {
      g.segment<3>(3 * co[i].first) += s * co[i].second * p;
      for (std::size_t j = 0; j < co.size(); ++j) {
        const std::int64_t off = blocks[i * co.size() + j];
        const std::int64_t st = stride(co[j].first);
        const double val = s * co[i].second * co[j].second;
        for (int d = 0; d < 3; ++d) h[off + d * st + d] += val;
      }
    }
  }
  return parts;
}

}  // namespace panoman

namespace panoman {

ShellEnergyParts ShellEnergy::gradient(const Points& V, VectorXd& g, VectorXd* angleErrors) const {
  if (V.rows() != topo_.numVertices()) throw Error("shell energy: wrong vertex count");
  const int ne = topo_.numEdges();
  const auto& E = topo_.edges();
  const auto& O = topo_.edgeOpposite();
  g.setZero(3 * static_cast<Index>(topo_.numVertices()));
  if (angleErrors) angleErrors->resize(ne);
  ShellEnergyParts parts;
  for (int e = 0; e < ne; ++e) {
    const int v[4] = {E(e, 0), E(e, 1), O(e, 0), O(e, 1)};
    const EdgeLocal x = edgeLocal(V, v[0], v[1], v[2], v[3]);
    const double il = 1.0 / restLength_[e];
    const double rs = (x.length - targetLength_[e]) * il;
    parts.stretch += rs * rs;
    for (int i = 0; i < 2; ++i) g.segment<3>(3 * v[i]) += rs * il * x.gl[i];
    const double rb = wrapDifference(x.angle - targetAngle_[e]);
    if (angleErrors) (*angleErrors)[e] = rb;
    const double w = bendWeight_[e];
    parts.bend += w * rb * rb;
    for (int i = 0; i < 4; ++i) g.segment<3>(3 * v[i]) += w * rb * x.ga[i];
  }
  for (const PointConstraint& c : constraints_) {
    const double s = lambda_ * c.weight;
    Vec3 p = -c.target;
    for (const auto& [vi, coef] : c.coefficients) p += coef * point(V, vi);
    parts.constraint += s * p.squaredNorm();
    for (const auto& [vi, coef] : c.coefficients) g.segment<3>(3 * vi) += s * coef * p;
  }
  return parts;
}

}  // namespace panoman
