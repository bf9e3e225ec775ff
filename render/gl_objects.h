#pragma once
// Move-only RAII owners of OpenGL objects (STYLE.md item 4). Every GL handle of the editor lives
// in one of these; each needs a current OpenGL 3.3 core context for its whole life.
#include <epoxy/gl.h>

#include <glm/glm.hpp>
#include <string>
#include <utility>

namespace panoman::render {

/// Owns one GL name, deleted by `Deleter` when the owner dies.
template <void (*Deleter)(GLuint)>
class GlName {
 public:
  GlName() = default;
  explicit GlName(GLuint id) : id_(id) {}
  ~GlName() {
    if (id_ != 0) Deleter(id_);
  }
  GlName(GlName&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  GlName& operator=(GlName&& o) noexcept {
    if (this != &o) {
      if (id_ != 0) Deleter(id_);
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  GlName(const GlName&) = delete;
  GlName& operator=(const GlName&) = delete;
  GLuint id() const { return id_; }

 private:
  GLuint id_ = 0;
};

void deleteBuffer(GLuint id);
void deleteVertexArray(GLuint id);
void deleteProgram(GLuint id);

using GlBuffer = GlName<deleteBuffer>;
using GlVertexArray = GlName<deleteVertexArray>;

GlBuffer makeBuffer();
GlVertexArray makeVertexArray();

/// A linked vertex + fragment shader program.
class GlProgram {
 public:
  GlProgram() = default;
  /// Compiles and links the GLSL sources read from the two files. Throws panoman::Error naming
  /// the file and quoting the first line of the compiler's log when a file is missing or does
  /// not compile, or naming both when they do not link.
  static GlProgram fromFiles(const std::string& vertexPath, const std::string& fragmentPath);
  void use() const;
  void set(const char* name, const glm::mat4& m) const;
  void set(const char* name, const glm::mat3& m) const;
  void set(const char* name, const glm::vec3& v) const;
  void set(const char* name, const glm::vec4& v) const;
  void set(const char* name, float f) const;
  void set(const char* name, int i) const;
  GLuint id() const { return program_.id(); }

 private:
  GlName<deleteProgram> program_;
};

}  // namespace panoman::render
