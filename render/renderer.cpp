#include "render/renderer.h"

#include <cmath>
#include <utility>
#include <glm/gtc/matrix_transform.hpp>

#include "core/base/error.h"

namespace panoman::render {

namespace {

constexpr GLuint kPosition = 0, kNormal = 1, kColour = 2;

void vertexAttribute(GLuint location, GLuint buffer) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  glEnableVertexAttribArray(location);
  glVertexAttribPointer(location, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
}

}  // namespace

Renderer::Renderer(const std::string& shaderDir) {
  meshProgram_ = GlProgram::fromFiles(shaderDir + "/mesh.vert", shaderDir + "/mesh.frag");
  lineProgram_ = GlProgram::fromFiles(shaderDir + "/line.vert", shaderDir + "/line.frag");
  pointProgram_ = GlProgram::fromFiles(shaderDir + "/point.vert", shaderDir + "/point.frag");
  meshVao_ = makeVertexArray();
  lineVao_ = makeVertexArray();
  pointVao_ = makeVertexArray();
  positions_ = makeBuffer();
  normals_ = makeBuffer();
  colours_ = makeBuffer();
  triangles_ = makeBuffer();
  edges_ = makeBuffer();
  gridBuffer_ = makeBuffer();
  pointBuffer_ = makeBuffer();
  glBindVertexArray(meshVao_.id());
  vertexAttribute(kPosition, positions_.id());
  vertexAttribute(kNormal, normals_.id());
  vertexAttribute(kColour, colours_.id());
  glBindVertexArray(lineVao_.id());
  vertexAttribute(kPosition, gridBuffer_.id());
  glBindVertexArray(pointVao_.id());
  vertexAttribute(kPosition, pointBuffer_.id());
  partVao_ = makeVertexArray();
  partPositions_ = makeBuffer();
  partNormals_ = makeBuffer();
  partTriangles_ = makeBuffer();
  glBindVertexArray(partVao_.id());
  vertexAttribute(kPosition, partPositions_.id());
  vertexAttribute(kNormal, partNormals_.id());
  glBindVertexArray(0);
  buildGrid();
}

void Renderer::buildGrid() {
  // Lines every 10 cm over 4 m x 4 m in the plane y = 0 (moved to the ground by a uniform).
  std::vector<float> g;
  for (int i = -20; i <= 20; ++i) {
    const float c = 0.1f * static_cast<float>(i);
    g.insert(g.end(), {c, 0.f, -2.f, c, 0.f, 2.f, -2.f, 0.f, c, 2.f, 0.f, c});
  }
  numGridVertices_ = static_cast<int>(g.size() / 3);
  glBindBuffer(GL_ARRAY_BUFFER, gridBuffer_.id());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(g.size() * sizeof(float)), g.data(),
               GL_STATIC_DRAW);
}

void Renderer::setTopology(int numVertices, const Triangles& F,
                           const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edges) {
  numVertices_ = numVertices;
  const auto bytes = static_cast<GLsizeiptr>(3 * sizeof(float) * static_cast<std::size_t>(numVertices));
  for (const GlBuffer* b : {&positions_, &normals_, &colours_}) {
    glBindBuffer(GL_ARRAY_BUFFER, b->id());
    glBufferData(GL_ARRAY_BUFFER, bytes, nullptr, GL_DYNAMIC_DRAW);
  }
  std::vector<GLuint> tri(static_cast<std::size_t>(F.size())), edg(static_cast<std::size_t>(edges.size()));
  for (Eigen::Index i = 0; i < F.size(); ++i) tri[static_cast<std::size_t>(i)] = static_cast<GLuint>(F.data()[i]);
  for (Eigen::Index i = 0; i < edges.size(); ++i) edg[static_cast<std::size_t>(i)] = static_cast<GLuint>(edges.data()[i]);
  numTriangleIndices_ = static_cast<int>(tri.size());
  numEdgeIndices_ = static_cast<int>(edg.size());
  glBindBuffer(GL_ARRAY_BUFFER, triangles_.id());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(tri.size() * sizeof(GLuint)), tri.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, edges_.id());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(edg.size() * sizeof(GLuint)), edg.data(), GL_STATIC_DRAW);
}

namespace {
void upload(GLuint buffer, const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& X,
            std::vector<float>& scratch) {
  scratch.resize(static_cast<std::size_t>(X.size()));
  for (Eigen::Index i = 0; i < X.size(); ++i) scratch[static_cast<std::size_t>(i)] = static_cast<float>(X.data()[i]);
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(scratch.size() * sizeof(float)), scratch.data());
}
}  // namespace

void Renderer::setGeometry(const Points& V, const Points& N) {
  if (V.rows() != numVertices_ || N.rows() != numVertices_)
    throw Error("renderer: geometry of " + std::to_string(V.rows()) + " vertices for a mesh of " +
                std::to_string(numVertices_));
  upload(positions_.id(), V, scratch_);
  upload(normals_.id(), N, scratch_);
}

void Renderer::setPart(const Points& V, const Points& N, const Triangles& F,
                       const glm::vec3& colour) {
  if (N.rows() != V.rows())
    throw Error("renderer: part of " + std::to_string(V.rows()) + " vertices with " +
                std::to_string(N.rows()) + " normals");
  partColour_ = colour;
  for (const auto& [buffer, X] : {std::pair{partPositions_.id(), &V}, std::pair{partNormals_.id(), &N}}) {
    glBindBuffer(GL_ARRAY_BUFFER, buffer);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(X->size() * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
    upload(buffer, *X, scratch_);
  }
  std::vector<GLuint> tri(static_cast<std::size_t>(F.size()));
  for (Eigen::Index i = 0; i < F.size(); ++i) tri[static_cast<std::size_t>(i)] = static_cast<GLuint>(F.data()[i]);
  glBindBuffer(GL_ARRAY_BUFFER, partTriangles_.id());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(tri.size() * sizeof(GLuint)), tri.data(), GL_DYNAMIC_DRAW);
  numPartIndices_ = V.rows() > 0 ? static_cast<int>(tri.size()) : 0;
}

void Renderer::setColours(const VertexColours& C) {
  if (C.rows() != numVertices_)
    throw Error("renderer: " + std::to_string(C.rows()) + " colours for a mesh of " +
                std::to_string(numVertices_) + " vertices");
  glBindBuffer(GL_ARRAY_BUFFER, colours_.id());
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(C.size() * sizeof(float)),
                  C.data());
}

void Renderer::draw(const SceneView& view) {
  // The whole framebuffer is cleared (the panel beside the viewport is drawn over it).
  glViewport(view.x_px, 0, view.width_px, view.height_px);
  glClearColor(view.background.r, view.background.g, view.background.b, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  const double aspect = static_cast<double>(view.width_px) / std::max(1, view.height_px);
  const glm::mat4 viewM(view.camera.view());
  const glm::mat4 viewProj(view.camera.projection(aspect) * view.camera.view());

  if (numTriangleIndices_ > 0) {
    meshProgram_.use();
    meshProgram_.set("uViewProj", viewProj);
    meshProgram_.set("uView", viewM);
    meshProgram_.set("uUseColours", view.colours ? 1 : 0);
    meshProgram_.set("uBaseColour", glm::vec3(0.78f, 0.74f, 0.70f));
    glBindVertexArray(meshVao_.id());
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, triangles_.id());
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
    glDrawElements(GL_TRIANGLES, numTriangleIndices_, GL_UNSIGNED_INT, nullptr);
    if (numPartIndices_ > 0) {
      meshProgram_.set("uUseColours", 0);
      meshProgram_.set("uBaseColour", partColour_);
      glBindVertexArray(partVao_.id());
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, partTriangles_.id());
      glDrawElements(GL_TRIANGLES, numPartIndices_, GL_UNSIGNED_INT, nullptr);
      glBindVertexArray(meshVao_.id());
    }
    glDisable(GL_POLYGON_OFFSET_FILL);
    if (view.wireframe) {
      lineProgram_.use();
      lineProgram_.set("uViewProj", viewProj);
      lineProgram_.set("uOffset", glm::vec3(0.0f));
      lineProgram_.set("uColour", glm::vec4(0.08f, 0.08f, 0.10f, 0.55f));
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, edges_.id());
      glDrawElements(GL_LINES, numEdgeIndices_, GL_UNSIGNED_INT, nullptr);
      glDisable(GL_BLEND);
    }
  }
  if (view.grid) {
    lineProgram_.use();
    lineProgram_.set("uViewProj", viewProj);
    lineProgram_.set("uOffset", glm::vec3(0.0f, static_cast<float>(view.groundY_m), 0.0f));
    lineProgram_.set("uColour", glm::vec4(0.42f, 0.44f, 0.48f, 0.6f));
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glBindVertexArray(lineVao_.id());
    glDrawArrays(GL_LINES, 0, numGridVertices_);
    glDisable(GL_BLEND);
  }
  if (!view.handles.empty()) {
    // Handles are drawn over everything, so one behind the body can still be grabbed.
    std::vector<float> p;
    for (const HandleMarker& h : view.handles)
      p.insert(p.end(), {static_cast<float>(h.position.x), static_cast<float>(h.position.y),
                         static_cast<float>(h.position.z)});
    glBindBuffer(GL_ARRAY_BUFFER, pointBuffer_.id());
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(p.size() * sizeof(float)), p.data(),
                 GL_STREAM_DRAW);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_PROGRAM_POINT_SIZE);
    pointProgram_.use();
    pointProgram_.set("uViewProj", viewProj);
    glBindVertexArray(pointVao_.id());
    for (std::size_t i = 0; i < view.handles.size(); ++i) {
      pointProgram_.set("uColour", view.handles[i].active ? glm::vec3(1.0f, 0.55f, 0.1f)
                                                          : glm::vec3(0.2f, 0.55f, 1.0f));
      pointProgram_.set("uSize", view.handles[i].active ? 14.0f : 11.0f);
      glDrawArrays(GL_POINTS, static_cast<GLint>(i), 1);
    }
    glEnable(GL_DEPTH_TEST);
  }
  glBindVertexArray(0);
}

Image Renderer::readPixels(int width_px, int height_px) const {
  Image img;
  img.width = width_px;
  img.height = height_px;
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_px, height_px, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  img.rgb.resize(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px) * 3);
  for (int y = 0; y < height_px; ++y)
    for (int x = 0; x < width_px; ++x) {
      const std::size_t src = (static_cast<std::size_t>(height_px - 1 - y) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(x)) * 4;
      const std::size_t dst = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(x)) * 3;
      for (int c = 0; c < 3; ++c) img.rgb[dst + static_cast<std::size_t>(c)] = rgba[src + static_cast<std::size_t>(c)];
    }
  return img;
}

}  // namespace panoman::render
