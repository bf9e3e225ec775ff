#pragma once
// Picking for the editor, GL-free (STYLE.md item 6): which triangle and vertex of the mesh lie
// under the cursor, and which handle.
#include <optional>
#include <vector>

#include "core/geometry/mesh.h"
#include "render/camera.h"

namespace panoman::render {

struct PickHit {
  int triangle = -1;  ///< the nearest triangle the ray meets (either side)
  int vertex = -1;    ///< the corner of that triangle closest to the hit point
  double distance_m = 0.0;  ///< along the ray, from its origin
  glm::dvec3 point{0.0};    ///< the hit point (m)
};

/// The first triangle of (V, F) that `ray` meets in front of its origin, or nothing.
///   V  #V by 3 positions (m);  F  #F by 3 indices in [0, #V)
/// Brute force over all triangles (Moller-Trumbore): ~27k triangles in well under a frame.
std::optional<PickHit> pickMesh(const Points& V, const Triangles& F, const Ray& ray);

/// The handle drawn within `radius_px` of pixel (x_px, y_px) and nearest the eye among those,
/// or -1. `positions` are world points (m).
int pickPoint(const std::vector<glm::dvec3>& positions, const OrbitCamera& camera, double x_px,
              double y_px, int width_px, int height_px, double radius_px);

}  // namespace panoman::render
