// The editor's camera and picking (render/camera.h, render/picking.h): GL-free, no window.
#include "render/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/picking.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
using namespace panoman::render;

namespace {

constexpr int kW = 1280, kH = 800;

OrbitCamera randomCamera(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  OrbitCamera c;
  c.target = {u(rng), 1.0 + u(rng), u(rng)};
  c.distance_m = 2.0 + 1.5 * u(rng);
  c.yaw_rad = 3.0 * u(rng);
  c.pitch_rad = 1.2 * u(rng);
  return c;
}

double distanceToRay(const Ray& r, const glm::dvec3& p) {
  const glm::dvec3 d = p - r.origin;
  return glm::length(d - glm::dot(d, r.direction) * r.direction);
}

}  // namespace

TEST(OrbitCamera, FrameIsOrthonormalAndLooksAtTarget) {
  std::mt19937 rng(1);
  for (int i = 0; i < 50; ++i) {
    const OrbitCamera c = randomCamera(rng);
    EXPECT_NEAR(glm::length(c.forward()), 1.0, 1e-12);
    EXPECT_NEAR(glm::length(c.right()), 1.0, 1e-12);
    EXPECT_NEAR(glm::length(c.up()), 1.0, 1e-12);
    EXPECT_NEAR(glm::dot(c.forward(), c.right()), 0.0, 1e-12);
    EXPECT_NEAR(glm::dot(c.forward(), c.up()), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(c.eye() - c.target), c.distance_m, 1e-12);
    EXPECT_GT(c.up().y, 0.0) << "the world's up stays up on screen";
    // The view matrix takes the target onto the eye's -Z axis at the camera distance.
    const glm::dvec4 t = c.view() * glm::dvec4(c.target, 1.0);
    EXPECT_NEAR(t.x, 0.0, 1e-9);
    EXPECT_NEAR(t.y, 0.0, 1e-9);
    EXPECT_NEAR(t.z, -c.distance_m, 1e-9);
  }
}

TEST(OrbitCamera, PresetsLookAlongTheAxes) {
  OrbitCamera c;
  c.setView(ViewPreset::Front);
  EXPECT_NEAR(c.forward().z, -1.0, 1e-12);
  c.setView(ViewPreset::Side);
  EXPECT_NEAR(c.forward().x, -1.0, 1e-12);
  c.setView(ViewPreset::Top);
  EXPECT_LT(c.forward().y, -0.99);
}

TEST(OrbitCamera, PickRayAndProjectionAreInverse) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> px(0.0, kW), py(0.0, kH);
  for (int i = 0; i < 200; ++i) {
    const OrbitCamera c = randomCamera(rng);
    const double x = px(rng), y = py(rng);
    const Ray r = pickRay(c, x, y, kW, kH);
    EXPECT_NEAR(glm::length(r.direction), 1.0, 1e-12);
    const glm::dvec3 p = r.origin + 1.7 * r.direction;
    const glm::dvec3 s = projectToScreen(c, p, kW, kH);
    EXPECT_NEAR(s.x, x, 1e-7);
    EXPECT_NEAR(s.y, y, 1e-7);
    EXPECT_GT(s.z, 0.0);
  }
  // The centre pixel looks along forward; the target projects to the centre.
  const OrbitCamera c = randomCamera(rng);
  EXPECT_NEAR(glm::length(pickRay(c, kW / 2.0, kH / 2.0, kW, kH).direction - c.forward()), 0.0, 1e-12);
  const glm::dvec3 t = projectToScreen(c, c.target, kW, kH);
  EXPECT_NEAR(t.x, kW / 2.0, 1e-9);
  EXPECT_NEAR(t.y, kH / 2.0, 1e-9);
  EXPECT_NEAR(t.z, c.distance_m, 1e-9);
  // Agrees with the GL matrices: clip -> NDC of the projection matrix.
  const glm::dvec3 p = c.target + 0.3 * c.right() + 0.2 * c.up();
  const glm::dvec4 clip = c.projection(static_cast<double>(kW) / kH) * c.view() * glm::dvec4(p, 1.0);
  const glm::dvec3 s = projectToScreen(c, p, kW, kH);
  EXPECT_NEAR(0.5 * (clip.x / clip.w + 1.0) * kW, s.x, 1e-6);
  EXPECT_NEAR(0.5 * (1.0 - clip.y / clip.w) * kH, s.y, 1e-6);
}

TEST(OrbitCamera, OrbitKeepsTargetAndDistance) {
  std::mt19937 rng(3);
  OrbitCamera c = randomCamera(rng);
  const glm::dvec3 t = c.target;
  const double d = c.distance_m;
  c.orbit(120.0, -45.0);
  EXPECT_EQ(c.target, t);
  EXPECT_EQ(c.distance_m, d);
  for (int i = 0; i < 100; ++i) c.orbit(0.0, 500.0);  // the pitch is clamped short of the pole
  EXPECT_LT(c.pitch_rad, 1.5707963267948966);
  EXPECT_GT(c.up().y, 0.0);
}

TEST(OrbitCamera, PanMovesThePointUnderTheCursorWithIt) {
  std::mt19937 rng(4);
  OrbitCamera c = randomCamera(rng);
  const glm::dvec3 p = c.target;  // at the target's depth
  const glm::dvec3 before = projectToScreen(c, p, kW, kH);
  c.pan(37.0, -21.0, kH);
  const glm::dvec3 after = projectToScreen(c, p, kW, kH);
  EXPECT_NEAR(after.x - before.x, 37.0, 1e-6);
  EXPECT_NEAR(after.y - before.y, -21.0, 1e-6);
}

TEST(OrbitCamera, ZoomIsMonotoneAndBounded) {
  OrbitCamera c;
  const double d = c.distance_m;
  c.zoom(1.0);
  EXPECT_LT(c.distance_m, d);
  c.zoom(-2.0);
  EXPECT_GT(c.distance_m, d);
  c.zoom(1e6);
  EXPECT_GE(c.distance_m, 0.01);
  c.zoom(-1e6);
  EXPECT_LE(c.distance_m, 1000.0);
}

TEST(OrbitCamera, FrameShowsTheWholeBox) {
  std::mt19937 rng(5);
  for (double scale : {1e-2, 1.0, 50.0}) {
    OrbitCamera c = randomCamera(rng);
    const glm::dvec3 lo = glm::dvec3(-0.3, 0.0, -0.2) * scale, hi = glm::dvec3(0.3, 1.7, 0.2) * scale;
    c.frame(lo, hi, static_cast<double>(kW) / kH);
    for (int k = 0; k < 8; ++k) {
      const glm::dvec3 p((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
      const glm::dvec3 s = projectToScreen(c, p, kW, kH);
      EXPECT_GT(s.z, 0.0);
      EXPECT_GE(s.x, 0.0);
      EXPECT_LE(s.x, kW);
      EXPECT_GE(s.y, 0.0);
      EXPECT_LE(s.y, kH);
    }
  }
}

TEST(OrbitCamera, DragPointStaysInTheViewPlaneUnderTheCursor) {
  std::mt19937 rng(6);
  const OrbitCamera c = randomCamera(rng);
  const glm::dvec3 anchor = c.target + glm::dvec3(0.1, -0.2, 0.05);
  const glm::dvec3 p = dragPoint(c, anchor, 300.0, 200.0, kW, kH);
  EXPECT_NEAR(glm::dot(p - anchor, c.forward()), 0.0, 1e-9);
  const glm::dvec3 s = projectToScreen(c, p, kW, kH);
  EXPECT_NEAR(s.x, 300.0, 1e-6);
  EXPECT_NEAR(s.y, 200.0, 1e-6);
  // Where the anchor is drawn, the drag point is the anchor itself.
  const glm::dvec3 a = projectToScreen(c, anchor, kW, kH);
  EXPECT_NEAR(glm::length(dragPoint(c, anchor, a.x, a.y, kW, kH) - anchor), 0.0, 1e-9);
}

TEST(Picking, HitsTheNearSideOfASphere) {
  const TriMesh sphere = testmesh::icosphere(3);
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    OrbitCamera c = randomCamera(rng);
    c.target = {0.0, 0.0, 0.0};
    c.distance_m += 2.0;  // outside the unit sphere
    const Ray r = pickRay(c, kW / 2.0 + 20.0, kH / 2.0 - 10.0, kW, kH);
    const auto hit = pickMesh(sphere.V, sphere.F, r);
    ASSERT_TRUE(hit.has_value());
    EXPECT_LT(distanceToRay(r, hit->point), 1e-9);
    // The near side: closer to the eye than the sphere's centre.
    EXPECT_LT(hit->distance_m, c.distance_m);
    bool corner = false;
    for (int k = 0; k < 3; ++k) corner = corner || sphere.F(hit->triangle, k) == hit->vertex;
    EXPECT_TRUE(corner);
    // The picked vertex is near the hit point (the triangles of a level-3 icosphere are small).
    const glm::dvec3 v(sphere.V(hit->vertex, 0), sphere.V(hit->vertex, 1), sphere.V(hit->vertex, 2));
    EXPECT_LT(glm::length(v - hit->point), 0.25);
  }
  // A ray that passes beside the sphere, and one pointing away from it, hit nothing.
  Ray beside{{5.0, 0.0, 5.0}, {0.0, 0.0, -1.0}};
  EXPECT_FALSE(pickMesh(sphere.V, sphere.F, beside).has_value());
  Ray away{{0.0, 0.0, 5.0}, {0.0, 0.0, 1.0}};
  EXPECT_FALSE(pickMesh(sphere.V, sphere.F, away).has_value());
}

TEST(Picking, PickPointTakesTheNearestWithinTheRadius) {
  OrbitCamera c;
  c.target = {0.0, 0.0, 0.0};
  c.distance_m = 3.0;
  const std::vector<glm::dvec3> points = {{0.0, 0.0, -0.5}, {0.0, 0.0, 0.5}, {0.5, 0.0, 0.0}};
  // Points 0 and 1 cover the centre pixel; point 1 is nearer the eye (on +Z).
  EXPECT_EQ(pickPoint(points, c, kW / 2.0, kH / 2.0, kW, kH, 5.0), 1);
  const glm::dvec3 s = projectToScreen(c, points[2], kW, kH);
  EXPECT_EQ(pickPoint(points, c, s.x + 3.0, s.y, kW, kH, 5.0), 2);
  EXPECT_EQ(pickPoint(points, c, s.x + 30.0, s.y, kW, kH, 5.0), -1);
}
