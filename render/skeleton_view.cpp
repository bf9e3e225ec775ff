#include "render/skeleton_view.h"

#include <algorithm>

namespace panoman::render {

SkeletonView::SkeletonView(const std::string& shaderDir) {
  lineProgram_ = GlProgram::fromFiles(shaderDir + "/line.vert", shaderDir + "/line.frag");
  pointProgram_ = GlProgram::fromFiles(shaderDir + "/point.vert", shaderDir + "/point.frag");
  vao_ = makeVertexArray();
  buffer_ = makeBuffer();
  glBindVertexArray(vao_.id());
  glBindBuffer(GL_ARRAY_BUFFER, buffer_.id());
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
  glBindVertexArray(0);
}

void SkeletonView::draw(const SkeletonOverlay& o, const OrbitCamera& camera, int x_px, int width_px,
                        int height_px) {
  const std::size_t n = o.joints.size();
  if (n == 0 || o.parents.size() != n) return;
  // One buffer: the bones' end points (pairs), then the joints.
  std::vector<float> p;
  int bones = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const int q = o.parents[j];
    if (q < 0 || static_cast<std::size_t>(q) >= n) continue;
    for (const glm::vec3& v : {o.joints[static_cast<std::size_t>(q)], o.joints[j]})
      p.insert(p.end(), {v.x, v.y, v.z});
    ++bones;
  }
  for (const glm::vec3& v : o.joints) p.insert(p.end(), {v.x, v.y, v.z});
  for (const auto& ring : o.rings)
    for (const glm::vec3& v : ring) p.insert(p.end(), {v.x, v.y, v.z});
  glViewport(x_px, 0, width_px, height_px);
  const double aspect = static_cast<double>(width_px) / std::max(1, height_px);
  const glm::mat4 viewProj(camera.projection(aspect) * camera.view());
  glBindVertexArray(vao_.id());
  glBindBuffer(GL_ARRAY_BUFFER, buffer_.id());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(p.size() * sizeof(float)), p.data(),
               GL_STREAM_DRAW);
  if (o.xray)
    glDisable(GL_DEPTH_TEST);
  else
    glEnable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  lineProgram_.use();
  lineProgram_.set("uViewProj", viewProj);
  lineProgram_.set("uOffset", glm::vec3(0.0f));
  lineProgram_.set("uColour", glm::vec4(0.35f, 0.95f, 0.55f, 0.95f));
  glDrawArrays(GL_LINES, 0, 2 * bones);
  glDisable(GL_BLEND);
  glEnable(GL_PROGRAM_POINT_SIZE);
  pointProgram_.use();
  pointProgram_.set("uViewProj", viewProj);
  pointProgram_.set("uColour", glm::vec3(0.35f, 0.95f, 0.55f));
  pointProgram_.set("uSize", 7.0f);
  glDrawArrays(GL_POINTS, 2 * bones, static_cast<GLsizei>(n));
  if (o.selected >= 0 && static_cast<std::size_t>(o.selected) < n) {
    glDisable(GL_DEPTH_TEST);  // the selected joint always shows
    pointProgram_.set("uColour", glm::vec3(1.0f, 0.55f, 0.1f));
    pointProgram_.set("uSize", 14.0f);
    glDrawArrays(GL_POINTS, 2 * bones + o.selected, 1);
  }
  glDisable(GL_DEPTH_TEST);  // the IK handles always show
  for (int j : o.handles) {
    if (j < 0 || static_cast<std::size_t>(j) >= n) continue;
    const bool active = j == o.activeHandle;
    pointProgram_.set("uColour",
                      active ? glm::vec3(1.0f, 0.85f, 0.2f) : glm::vec3(0.25f, 0.55f, 1.0f));
    pointProgram_.set("uSize", active ? 16.0f : 12.0f);
    glDrawArrays(GL_POINTS, 2 * bones + j, 1);
  }
  // The gizmo's rings, after the joints in the buffer.
  GLint first = 2 * bones + static_cast<GLint>(n);
  const glm::vec4 ringColour[3] = {
      {0.95f, 0.3f, 0.3f, 1.0f}, {0.3f, 0.9f, 0.35f, 1.0f}, {0.35f, 0.5f, 1.0f, 1.0f}};
  lineProgram_.use();
  lineProgram_.set("uViewProj", viewProj);
  lineProgram_.set("uOffset", glm::vec3(0.0f));
  for (int k = 0; k < 3; ++k) {
    const auto count = static_cast<GLsizei>(o.rings[static_cast<std::size_t>(k)].size());
    if (count == 0) continue;
    lineProgram_.set("uColour",
                     k == o.activeRing ? glm::vec4(1.0f, 0.85f, 0.2f, 1.0f) : ringColour[k]);
    glDrawArrays(GL_LINE_LOOP, first, count);
    first += count;
  }
  glEnable(GL_DEPTH_TEST);
  glBindVertexArray(0);
}

}  // namespace panoman::render
