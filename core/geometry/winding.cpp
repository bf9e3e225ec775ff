#include "core/geometry/winding.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace panoman {

double windingNumber(const Points& V, const Triangles& F, const Eigen::Vector3d& p) {
  double total = 0;
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const Eigen::Vector3d a = V.row(F(t, 0)).transpose() - p;
    const Eigen::Vector3d b = V.row(F(t, 1)).transpose() - p;
    const Eigen::Vector3d c = V.row(F(t, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    // tan(Omega / 2) = det[a b c] / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)
    const double det = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(det, den);
  }
  return total / (4.0 * std::numbers::pi);
}

Eigen::VectorXd windingNumbers(const Points& V, const Triangles& F, const Points& P) {
  Eigen::VectorXd w(P.rows());
  for (Eigen::Index i = 0; i < P.rows(); ++i) w[i] = windingNumber(V, F, P.row(i).transpose());
  return w;
}

}  // namespace panoman
