#include "core/geometry/vertex_normals.h"

#include <Eigen/Geometry>

namespace panoman {

Points vertexNormals(const Points& V, const Triangles& F) {
  Points N = Points::Zero(V.rows(), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const Eigen::Vector3d p0 = V.row(F(t, 0)).transpose(), p1 = V.row(F(t, 1)).transpose(),
                          p2 = V.row(F(t, 2)).transpose();
    const Eigen::RowVector3d cross = (p1 - p0).cross(p2 - p0).transpose();  // 2 * area * n
    for (int k = 0; k < 3; ++k) N.row(F(t, k)) += cross;
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) {
      N.row(i) /= len;
    } else {
      N.row(i) << 0.0, 0.0, 1.0;
    }
  }
  return N;
}

}  // namespace panoman
