#pragma once
// Draws what the editor hands it (STYLE.md item 3): the mesh (smooth shaded, optionally coloured
// per vertex), a wireframe overlay, a ground grid and handle markers. The topology is uploaded
// once; a pose change re-uploads positions and normals only (setGeometry), a colour map the
// colours only (setColours). CPU -> GPU protocol: set*() copy into GL buffers at once, draw()
// reads them.
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/io/mesh_image.h"
#include "render/camera.h"
#include "render/gl_objects.h"

namespace panoman::render {

/// A handle marker: where, and how it is drawn.
struct HandleMarker {
  glm::dvec3 position{0.0};  ///< m
  bool active = false;       ///< the handle being dragged or selected
};

/// What one frame shows.
struct SceneView {
  OrbitCamera camera;
  int x_px = 0;                     ///< left edge of the viewport in the framebuffer
  int width_px = 1, height_px = 1;  ///< the viewport (bottom-aligned in the framebuffer)
  bool wireframe = false;
  bool grid = true;
  double groundY_m = 0.0;   ///< height of the grid plane
  bool colours = false;     ///< use the per-vertex colours of setColours
  std::vector<HandleMarker> handles;
  glm::vec3 background{0.16f, 0.17f, 0.19f};
};

class Renderer {
 public:
  /// Loads mesh.vert/.frag, line.vert/.frag and point.vert/.frag from `shaderDir`. Needs a
  /// current OpenGL 3.3 core context. Throws panoman::Error naming the shader file at fault.
  explicit Renderer(const std::string& shaderDir);

  /// The triangles and edges of the mesh (#F by 3, #E by 2); sizes the vertex buffers for #V.
  void setTopology(int numVertices, const Triangles& F,
                   const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edges);
  /// Positions and normals (#V by 3 each) of the current mesh.
  void setGeometry(const Points& V, const Points& N);
  /// Per-vertex sRGB colours in [0, 1] (#V by 3), shown when SceneView::colours is set.
  void setColours(const VertexColours& C);

  /// A second, small mesh drawn with the body in one colour (the eyeballs): #P by 3 positions
  /// and normals, #Q by 3 triangles, all uploaded at each call. 0 rows: nothing is drawn.
  void setPart(const Points& V, const Points& N, const Triangles& F, const glm::vec3& colour);

  void draw(const SceneView& view);

  /// The current framebuffer's pixels as an RGB picture (top row first).
  Image readPixels(int width_px, int height_px) const;

 private:
  GlProgram meshProgram_, lineProgram_, pointProgram_;
  GlVertexArray meshVao_, lineVao_, pointVao_, partVao_;
  GlBuffer positions_, normals_, colours_, triangles_, edges_, gridBuffer_, pointBuffer_;
  GlBuffer partPositions_, partNormals_, partTriangles_;
  int numVertices_ = 0, numTriangleIndices_ = 0, numEdgeIndices_ = 0, numGridVertices_ = 0;
  int numPartIndices_ = 0;
  glm::vec3 partColour_{1.0f};
  std::vector<float> scratch_;
  void buildGrid();
};

}  // namespace panoman::render
