#include "core/solve/arap.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/base/error.h"
#include "core/base/parallel.h"

namespace panoman {
namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

/// The rotation part of A (the R maximising tr(R^T A)), improving the warm start q in place by
/// the iteration of Müller, Bender, Chentanez & Macklin 2016 ("A robust method to extract the
/// rotational part of deformations"): q stays a unit quaternion throughout, converges from any
/// start and, warm-started from the last ARAP iteration's rotation, in one or two steps.
void rotationPart(const Matrix3d& A, Eigen::Quaterniond& q) {
  for (int it = 0; it < 20; ++it) {
    const Matrix3d R = q.toRotationMatrix();
    const Vec3 num = R.col(0).cross(A.col(0)) + R.col(1).cross(A.col(1)) + R.col(2).cross(A.col(2));
    const double den = std::abs(R.col(0).dot(A.col(0)) + R.col(1).dot(A.col(1)) + R.col(2).dot(A.col(2)));
    const Vec3 omega = num / (den + 1e-12);
    const double w = omega.norm();
    if (!(w > 1e-9)) break;
    q = (Eigen::Quaterniond(Eigen::AngleAxisd(w, omega / w)) * q).normalized();
  }
}

}  // namespace

struct ArapDeformer::Impl {
  const Topology& topo;
  int threads;
  Eigen::VectorXd w;                      ///< per edge
  std::vector<std::vector<int>> incident; ///< per vertex: incident edges
  Eigen::SparseMatrix<double> L;          ///< weighted graph Laplacian
  std::vector<PointConstraint> constraints;
  double lambda = 0;
  Eigen::CholmodSimplicialLLT<Eigen::SparseMatrix<double>> llt;
  bool factored = false;
  int factorizations = 0;
  std::vector<Matrix3d> R;
  std::vector<Eigen::Quaterniond> q;  ///< R as quaternions: the warm start of the next local step

  Impl(const Topology& t, const Points& ref, int th) : topo(t), threads(std::max(1, th)) {
    const auto& E = t.edges();
    const auto& O = t.edgeOpposite();
    const int ne = t.numEdges(), nv = t.numVertices();
    if (ref.rows() != nv || !ref.allFinite())
      throw Error("arap: the reference shape must be " + std::to_string(nv) + " finite points");
    w.resize(ne);
    incident.assign(static_cast<std::size_t>(nv), {});
    std::vector<Eigen::Triplet<double>> trip;
    for (int e = 0; e < ne; ++e) {
      const Vec3 a = ref.row(E(e, 0)).transpose(), b = ref.row(E(e, 1)).transpose();
      double cot = 0;
      for (int s = 0; s < 2; ++s) {
        if (O(e, s) < 0) continue;
        const Vec3 c = ref.row(O(e, s)).transpose();
        const Vec3 u = a - c, v = b - c;
        cot += u.dot(v) / std::max(u.cross(v).norm(), 1e-300);
      }
      w[e] = std::max(0.5 * cot, 1e-3);
      incident[static_cast<std::size_t>(E(e, 0))].push_back(e);
      incident[static_cast<std::size_t>(E(e, 1))].push_back(e);
      trip.emplace_back(E(e, 0), E(e, 0), w[e]);
      trip.emplace_back(E(e, 1), E(e, 1), w[e]);
      trip.emplace_back(E(e, 0), E(e, 1), -w[e]);
      trip.emplace_back(E(e, 1), E(e, 0), -w[e]);
    }
    L.resize(nv, nv);
    L.setFromTriplets(trip.begin(), trip.end());
    R.assign(static_cast<std::size_t>(nv), Matrix3d::Identity());
    q.assign(static_cast<std::size_t>(nv), Eigen::Quaterniond::Identity());
  }

  void factor() {
    std::vector<Eigen::Triplet<double>> trip;
    const double s = 0.5 * lambda;
    for (const PointConstraint& c : constraints)
      for (const auto& [i, ci] : c.coefficients)
        for (const auto& [j, cj] : c.coefficients) trip.emplace_back(i, j, s * c.weight * ci * cj);
    Eigen::SparseMatrix<double> C(L.rows(), L.cols());
    C.setFromTriplets(trip.begin(), trip.end());
    Eigen::SparseMatrix<double> A = L + C;
    // A tiny ridge keeps the system definite without constraints.
    const double eps = 1e-9 * L.diagonal().mean();
    for (Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += eps;
    llt.compute(A);
    if (llt.info() != Eigen::Success) throw Error("arap: the system could not be factorised");
    factored = true;
    ++factorizations;
  }
};

ArapDeformer::ArapDeformer(const Topology& topo, const Points& reference, int threads)
    : impl_(std::make_unique<Impl>(topo, reference, threads)) {}
ArapDeformer::~ArapDeformer() = default;
ArapDeformer::ArapDeformer(ArapDeformer&&) noexcept = default;
ArapDeformer& ArapDeformer::operator=(ArapDeformer&&) noexcept = default;
int ArapDeformer::factorizations() const { return impl_->factorizations; }
void ArapDeformer::resetRotations() {
  std::fill(impl_->q.begin(), impl_->q.end(), Eigen::Quaterniond::Identity());
}

void ArapDeformer::setConstraints(const std::vector<PointConstraint>& constraints, double lambda) {
  Impl& s = *impl_;
  // Validate exactly as the shell energy does.
  if (!(lambda > 0) || !std::isfinite(lambda)) throw Error("arap: lambda must be positive and finite");
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const PointConstraint& c = constraints[k];
    if (c.coefficients.empty() || !c.target.allFinite() || !std::isfinite(c.weight) || c.weight < 0)
      throw Error("arap: constraint " + std::to_string(k) + " is empty or not finite");
    for (const auto& [v, coef] : c.coefficients)
      if (v < 0 || v >= s.topo.numVertices() || !std::isfinite(coef))
        throw Error("arap: constraint " + std::to_string(k) + " names vertex " + std::to_string(v) +
                    ", out of range");
  }
  bool same = s.factored && lambda == s.lambda && constraints.size() == s.constraints.size();
  for (std::size_t k = 0; same && k < constraints.size(); ++k)
    same = constraints[k].coefficients == s.constraints[k].coefficients &&
           constraints[k].weight == s.constraints[k].weight;
  s.constraints = constraints;
  s.lambda = lambda;
  if (!same) s.factor();
}

void ArapDeformer::setConstraintTarget(int k, const Eigen::Vector3d& target) {
  Impl& s = *impl_;
  if (k < 0 || k >= static_cast<int>(s.constraints.size()) || !target.allFinite())
    throw Error("arap: constraint " + std::to_string(k) + " does not exist or the target is not finite");
  s.constraints[static_cast<std::size_t>(k)].target = target;
}

double ArapDeformer::solve(const Points& G, Points& V, int iterations) {
  Impl& s = *impl_;
  const int nv = s.topo.numVertices();
  if (G.rows() != nv || V.rows() != nv || !G.allFinite() || !V.allFinite())
    throw Error("arap: the guidance and start meshes must be " + std::to_string(nv) + " finite points");
  if (!s.factored) s.factor();
  const auto& E = s.topo.edges();
  const double half = 0.5 * s.lambda;
  Eigen::MatrixXd rhs(nv, 3);
  auto localStep = [&] {
    const int chunks = s.threads;
    parallelFor(chunks, s.threads, "", {}, [&](int c) {
      const int lo = static_cast<int>(static_cast<std::int64_t>(nv) * c / chunks);
      const int hi = static_cast<int>(static_cast<std::int64_t>(nv) * (c + 1) / chunks);
      for (int i = lo; i < hi; ++i) {
        // A = sum_j w_ij (v_i - v_j)(g_i - g_j)^T; R_i maximises tr(R^T A).
        Matrix3d A = Matrix3d::Zero();
        for (int e : s.incident[static_cast<std::size_t>(i)]) {
          const int j = E(e, 0) == i ? E(e, 1) : E(e, 0);
          A += s.w[e] * (V.row(i) - V.row(j)).transpose() * (G.row(i) - G.row(j));
        }
        rotationPart(A, s.q[static_cast<std::size_t>(i)]);
        s.R[static_cast<std::size_t>(i)] = s.q[static_cast<std::size_t>(i)].toRotationMatrix();
      }
    });
  };
  double energy = 0;
  for (int it = 0; it < iterations; ++it) {
    localStep();
    rhs.setZero();
    for (int e = 0; e < s.topo.numEdges(); ++e) {
      const int i = E(e, 0), j = E(e, 1);
      const Vec3 d = G.row(i).transpose() - G.row(j).transpose();
      const Vec3 r = 0.5 * s.w[e] * (s.R[static_cast<std::size_t>(i)] + s.R[static_cast<std::size_t>(j)]) * d;
      rhs.row(i) += r.transpose();
      rhs.row(j) -= r.transpose();
    }
    for (const PointConstraint& c : s.constraints)
      for (const auto& [v, coef] : c.coefficients) rhs.row(v) += half * c.weight * coef * c.target.transpose();
    const Eigen::MatrixXd x = s.llt.solve(rhs);
    if (!x.allFinite()) throw Error("arap: the solve produced a non-finite mesh");
    V = x;
  }
  // Energy at the result with its own rotations.
  localStep();
  for (int e = 0; e < s.topo.numEdges(); ++e) {
    const int i = E(e, 0), j = E(e, 1);
    const Vec3 d = G.row(i).transpose() - G.row(j).transpose();
    const Vec3 x = V.row(i).transpose() - V.row(j).transpose();
    energy += s.w[e] * ((x - s.R[static_cast<std::size_t>(i)] * d).squaredNorm() +
                        (x + s.R[static_cast<std::size_t>(j)] * (-d)).squaredNorm());
  }
  for (const PointConstraint& c : s.constraints) {
    Vec3 p = -c.target;
    for (const auto& [v, coef] : c.coefficients) p += coef * V.row(v).transpose();
    energy += s.lambda * c.weight * p.squaredNorm();
  }
  return energy;
}

}  // namespace panoman
