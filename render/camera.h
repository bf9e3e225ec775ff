#pragma once
// The editor's orbit camera: GL-free math (STYLE.md item 6), unit-tested without a window.
// World space is PanoMan's: metres, Y up. The camera looks at `target` from `distance` metres,
// turned by `yaw_rad` about +Y and tilted by `pitch_rad`; yaw = pitch = 0 looks along -Z (the
// camera on the +Z side, where the template faces: the front view).
#include <glm/glm.hpp>

namespace panoman::render {

enum class ViewPreset { Front, Side, Top };

/// A ray in world space; `direction` has unit length.
struct Ray {
  glm::dvec3 origin{0.0};
  glm::dvec3 direction{0.0, 0.0, -1.0};
};

struct OrbitCamera {
  glm::dvec3 target{0.0, 1.0, 0.0};  ///< the point orbited (m)
  double distance_m = 3.0;           ///< from the eye to target, > 0
  double yaw_rad = 0.0;
  double pitch_rad = 0.0;           ///< kept within +-(pi/2 - 0.01)
  double fovY_rad = 0.7;            ///< vertical field of view

  glm::dvec3 eye() const;
  /// Unit vectors of the camera frame in world space: forward (eye to target), right, up.
  glm::dvec3 forward() const;
  glm::dvec3 right() const;
  glm::dvec3 up() const;
  /// World to eye (right-handed, looking down -Z of the eye).
  glm::dmat4 view() const;
  /// Eye to clip (OpenGL conventions, depth in [-1, 1]); near and far follow distance_m.
  /// aspect = width / height > 0.
  glm::dmat4 projection(double aspect) const;

  /// Turns the camera by a mouse motion of (dx, dy) pixels: 0.01 rad per pixel, dragging right
  /// turns the scene to the right, dragging down tilts it towards the viewer.
  void orbit(double dx_px, double dy_px);
  /// Moves target (and eye) so that the point under the cursor follows a mouse motion of
  /// (dx, dy) pixels in a viewport `height_px` tall, at the target's depth.
  void pan(double dx_px, double dy_px, int height_px);
  /// Moves towards target: distance *= 0.85^steps (a wheel step is 1), within [1 cm, 1 km].
  void zoom(double steps);
  /// Looks at the box [lo, hi] so that it fits the view (aspect = width / height), keeping the
  /// direction of view. Precondition: lo <= hi componentwise, finite.
  void frame(const glm::dvec3& lo, const glm::dvec3& hi, double aspect);
  /// Front (along -Z), side (along -X: the camera on +X) or top (along -Y) view, keeping target
  /// and distance.
  void setView(ViewPreset preset);
};

/// The ray through pixel (x_px, y_px) of a width_px by height_px viewport (x from the left,
/// y from the top, pixel centres at +0.5), starting at the eye.
Ray pickRay(const OrbitCamera& camera, double x_px, double y_px, int width_px, int height_px);

/// Where world point p appears: (x_px, y_px) as pickRay takes them, and the depth along the view
/// direction in metres (negative: behind the eye).
glm::dvec3 projectToScreen(const OrbitCamera& camera, const glm::dvec3& p, int width_px,
                           int height_px);

/// The point where the ray through pixel (x_px, y_px) meets the plane through `anchor` facing
/// the camera (normal = forward()): where a dragged handle goes. Returns anchor if the ray is
/// parallel to the plane.
glm::dvec3 dragPoint(const OrbitCamera& camera, const glm::dvec3& anchor, double x_px,
                     double y_px, int width_px, int height_px);

}  // namespace panoman::render
