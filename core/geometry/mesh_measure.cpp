#include "core/geometry/mesh_measure.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/rla.h"

namespace panoman {

double crossSectionArea(const Points& V, const Triangles& F, const Eigen::Vector3d& point,
                        const Eigen::Vector3d& normal, double radius) {
  const Eigen::Vector3d n = normal.normalized();
  double area = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d p[3];
    double s[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = V.row(F(f, k)).transpose();
      s[k] = (p[k] - point).dot(n);
    }
    // Crossing points in corner order: the edge k -> k+1 that goes from below to above the plane
    // gives the segment's end, the edge from above to below its start, or the reverse; the
    // triangle's orientation fixes which, and we orient so that outward normals give + area.
    Eigen::Vector3d up = Eigen::Vector3d::Zero(), down = Eigen::Vector3d::Zero();
    int found = 0;
    for (int k = 0; k < 3; ++k) {
      const int l = (k + 1) % 3;
      const bool a = s[k] < 0, b = s[l] < 0;
      if (a == b) continue;
      const Eigen::Vector3d x = p[k] + (s[k] / (s[k] - s[l])) * (p[l] - p[k]);
      (a ? up : down) = x;  // a below, l above: the boundary goes up here
      ++found;
    }
    if (found != 2) continue;
    if ((up - point).norm() > radius && (down - point).norm() > radius) continue;
    // Signed area of the triangle (point, down, up) in the plane, seen along n.
    area += 0.5 * (down - point).cross(up - point).dot(n);
  }
  return std::abs(area);
}

std::vector<int> flippedTriangles(const Topology& topo, const Points& rest, const Points& pose) {
  const Triangles& F = topo.faces();
  auto normals = [&](const Points& V) {
    Points n(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      n.row(f) = (b - a).cross(c - a).normalized().transpose();
    }
    return n;
  };
  const Points n0 = normals(rest), n1 = normals(pose);
  // Agreement of a face's normal with the sum of its neighbours' normals.
  auto agrees = [&](const Points& n, int f) {
    Eigen::RowVector3d around = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k)
      if (topo.faceNeighbors()(f, k) >= 0) around += n.row(topo.faceNeighbors()(f, k));
    return n.row(f).dot(around) > 0;
  };
  std::vector<int> flipped;
  for (int f = 0; f < topo.numFaces(); ++f)
    if (agrees(n0, f) && !agrees(n1, f)) flipped.push_back(f);
  return flipped;
}

double invertedTriangleFraction(const Topology& topo, const Points& rest, const Points& pose) {
  const auto F = topo.numFaces();
  return F ? static_cast<double>(flippedTriangles(topo, rest, pose).size()) / F : 0.0;
}

std::pair<double, double> edgeLengthRatioRange(const Topology& topo, const Points& rest,
                                               const Points& pose) {
  const Eigen::VectorXd r =
      computeEdgeLengths(topo, pose).cwiseQuotient(computeEdgeLengths(topo, rest));
  return {r.minCoeff(), r.maxCoeff()};
}

}  // namespace panoman
