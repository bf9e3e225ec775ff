#include "render/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace panoman::render {

namespace {
constexpr double kPitchLimit = 1.5607963267948966;  // pi / 2 - 0.01
}

glm::dvec3 OrbitCamera::forward() const {
  const double cp = std::cos(pitch_rad), sp = std::sin(pitch_rad);
  const double cy = std::cos(yaw_rad), sy = std::sin(yaw_rad);
  // yaw = pitch = 0: (0, 0, -1). Positive yaw moves the eye round towards +X (yaw = pi / 2
  // is the side view); positive pitch raises the eye and looks down.
  return {-sy * cp, -sp, -cy * cp};
}

glm::dvec3 OrbitCamera::eye() const { return target - distance_m * forward(); }

glm::dvec3 OrbitCamera::right() const {
  const double cy = std::cos(yaw_rad), sy = std::sin(yaw_rad);
  return {cy, 0.0, -sy};
}

glm::dvec3 OrbitCamera::up() const { return glm::cross(right(), forward()); }

glm::dmat4 OrbitCamera::view() const { return glm::lookAt(eye(), target, up()); }

glm::dmat4 OrbitCamera::projection(double aspect) const {
  const double nearPlane = std::max(1e-3, distance_m * 0.01);
  const double farPlane = distance_m * 100.0 + 10.0;
  return glm::perspective(fovY_rad, aspect, nearPlane, farPlane);
}

void OrbitCamera::orbit(double dx_px, double dy_px) {
  yaw_rad -= 0.01 * dx_px;
  pitch_rad = std::clamp(pitch_rad + 0.01 * dy_px, -kPitchLimit, kPitchLimit);
}

void OrbitCamera::pan(double dx_px, double dy_px, int height_px) {
  const double metresPerPixel =
      2.0 * distance_m * std::tan(0.5 * fovY_rad) / std::max(1, height_px);
  target += metresPerPixel * (-dx_px * right() + dy_px * up());
}

void OrbitCamera::zoom(double steps) {
  distance_m = std::clamp(distance_m * std::pow(0.85, steps), 0.01, 1000.0);
}

void OrbitCamera::frame(const glm::dvec3& lo, const glm::dvec3& hi, double aspect) {
  target = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * glm::length(hi - lo), 1e-3);
  const double halfFov = 0.5 * std::min(fovY_rad, 2.0 * std::atan(std::tan(0.5 * fovY_rad) *
                                                                   std::max(aspect, 1e-3)));
  distance_m = std::clamp(radius / std::sin(halfFov) * 1.05, 0.01, 1000.0);
}

void OrbitCamera::setView(ViewPreset preset) {
  switch (preset) {
    case ViewPreset::Front: yaw_rad = 0.0; pitch_rad = 0.0; break;
    case ViewPreset::Side: yaw_rad = 0.5 * 3.14159265358979323846; pitch_rad = 0.0; break;
    case ViewPreset::Top: yaw_rad = 0.0; pitch_rad = kPitchLimit; break;
  }
}

Ray pickRay(const OrbitCamera& camera, double x_px, double y_px, int width_px, int height_px) {
  const double w = std::max(1, width_px), h = std::max(1, height_px);
  const double ndcX = 2.0 * x_px / w - 1.0, ndcY = 1.0 - 2.0 * y_px / h;
  const double t = std::tan(0.5 * camera.fovY_rad);
  Ray r;
  r.origin = camera.eye();
  r.direction = glm::normalize(camera.forward() + ndcX * t * (w / h) * camera.right() +
                               ndcY * t * camera.up());
  return r;
}

glm::dvec3 projectToScreen(const OrbitCamera& camera, const glm::dvec3& p, int width_px,
                           int height_px) {
  const double w = std::max(1, width_px), h = std::max(1, height_px);
  const glm::dvec3 d = p - camera.eye();
  const double depth = glm::dot(d, camera.forward());
  const double t = std::tan(0.5 * camera.fovY_rad);
  const double safe = std::abs(depth) < 1e-12 ? 1e-12 : depth;
  const double ndcX = glm::dot(d, camera.right()) / (safe * t * (w / h));
  const double ndcY = glm::dot(d, camera.up()) / (safe * t);
  return {0.5 * (ndcX + 1.0) * w, 0.5 * (1.0 - ndcY) * h, depth};
}

glm::dvec3 dragPoint(const OrbitCamera& camera, const glm::dvec3& anchor, double x_px,
                     double y_px, int width_px, int height_px) {
  const Ray r = pickRay(camera, x_px, y_px, width_px, height_px);
  const glm::dvec3 n = camera.forward();
  const double denom = glm::dot(r.direction, n);
  if (std::abs(denom) < 1e-12) return anchor;
  const double s = glm::dot(anchor - r.origin, n) / denom;
  return r.origin + s * r.direction;
}

}  // namespace panoman::render
