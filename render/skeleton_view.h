#pragma once
// The skeleton drawn over the body (issue 19): bones as lines from each joint to its parent and
// joints as dots, the selected joint larger and in the handles' highlight colour, the IK handles
// (core/solve/ik_handle.h) as larger blue dots, always in front. Drawn after
// the mesh, with the mesh's depth buffer (bones hidden where the body is in front) or X-ray
// (depth test off: the whole skeleton through the body). It uses the renderer's line and point
// shaders and buffers of its own; draw() uploads the joints each frame (a few hundred floats).
#include <array>
#include <string>
#include <vector>

#include "render/camera.h"
#include "render/gl_objects.h"

namespace panoman::render {

struct SkeletonOverlay {
  std::vector<glm::vec3> joints;  ///< #J positions (m)
  std::vector<int> parents;       ///< #J parents, -1 for the root
  int selected = -1;              ///< highlighted joint, -1: none
  std::vector<int> handles;       ///< joints with an IK handle, drawn as larger blue dots
  int activeHandle = -1;          ///< the joint of the IK handle being dragged, -1: none
  /// The selected joint's rotation gizmo: three closed rings (x red, y green, z blue), drawn in
  /// front of everything; the dragged one in yellow. Empty: none.
  std::array<std::vector<glm::vec3>, 3> rings;
  int activeRing = -1;
  bool xray = true;               ///< drawn through the body
};

class SkeletonView {
 public:
  /// Loads line.vert/.frag and point.vert/.frag from `shaderDir` (current GL 3.3 context).
  explicit SkeletonView(const std::string& shaderDir);
  /// Draws into the viewport (x_px, width_px, height_px) of `camera`, over what is there.
  void draw(const SkeletonOverlay& overlay, const OrbitCamera& camera, int x_px, int width_px,
            int height_px);

 private:
  GlProgram lineProgram_, pointProgram_;
  GlVertexArray vao_;
  GlBuffer buffer_;
};

}  // namespace panoman::render
