#include "render/picking.h"

#include <cmath>
#include <limits>

namespace panoman::render {

std::optional<PickHit> pickMesh(const Points& V, const Triangles& F, const Ray& ray) {
  const glm::dvec3 o = ray.origin, d = ray.direction;
  double best = std::numeric_limits<double>::infinity();
  int bestF = -1;
  double bestU = 0, bestV = 0;
  auto at = [&V](int i) { return glm::dvec3(V(i, 0), V(i, 1), V(i, 2)); };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const glm::dvec3 a = at(F(f, 0)), e1 = at(F(f, 1)) - a, e2 = at(F(f, 2)) - a;
    const glm::dvec3 p = glm::cross(d, e2);
    const double det = glm::dot(e1, p);
    if (std::abs(det) < 1e-14) continue;
    const double inv = 1.0 / det;
    const glm::dvec3 s = o - a;
    const double u = glm::dot(s, p) * inv;
    if (u < 0.0 || u > 1.0) continue;
    const glm::dvec3 q = glm::cross(s, e1);
    const double v = glm::dot(d, q) * inv;
    if (v < 0.0 || u + v > 1.0) continue;
    const double t = glm::dot(e2, q) * inv;
    if (t > 0.0 && t < best) {
      best = t;
      bestF = static_cast<int>(f);
      bestU = u;
      bestV = v;
    }
  }
  if (bestF < 0) return std::nullopt;
  PickHit hit;
  hit.triangle = bestF;
  hit.distance_m = best;
  hit.point = o + best * d;
  // Barycentric weights of the corners: (1 - u - v, u, v); the largest is the closest corner
  // in the triangle's own barycentric sense, which for the template's near-regular triangles is
  // the nearest corner.
  const double w[3] = {1.0 - bestU - bestV, bestU, bestV};
  int c = 0;
  for (int k = 1; k < 3; ++k)
    if (w[k] > w[c]) c = k;
  hit.vertex = F(bestF, c);
  return hit;
}

int pickPoint(const std::vector<glm::dvec3>& positions, const OrbitCamera& camera, double x_px,
              double y_px, int width_px, int height_px, double radius_px) {
  int best = -1;
  double bestDepth = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const glm::dvec3 s = projectToScreen(camera, positions[i], width_px, height_px);
    if (s.z <= 0.0) continue;
    const double dx = s.x - x_px, dy = s.y - y_px;
    if (dx * dx + dy * dy <= radius_px * radius_px && s.z < bestDepth) {
      bestDepth = s.z;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace panoman::render
