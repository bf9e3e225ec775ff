#include "render/gl_objects.h"

#include <fstream>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>
#include <vector>

#include "core/base/error.h"

namespace panoman::render {

void deleteBuffer(GLuint id) { glDeleteBuffers(1, &id); }
void deleteVertexArray(GLuint id) { glDeleteVertexArrays(1, &id); }
void deleteProgram(GLuint id) { glDeleteProgram(id); }

GlBuffer makeBuffer() {
  GLuint id = 0;
  glGenBuffers(1, &id);
  return GlBuffer(id);
}

GlVertexArray makeVertexArray() {
  GLuint id = 0;
  glGenVertexArrays(1, &id);
  return GlVertexArray(id);
}

namespace {

std::string readSource(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read the shader (is the shaders/ folder there?)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string firstLine(const std::string& log) {
  const std::string line = log.substr(0, log.find('\n'));
  return line.empty() ? std::string("no log") : line;
}

GLuint compile(GLenum type, const std::string& path) {
  const std::string source = readSource(path);
  const GLuint shader = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::vector<char> log(static_cast<std::size_t>(std::max(length, 1)));
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    glDeleteShader(shader);
    throw Error(path + ": shader does not compile: " + firstLine(log.data()));
  }
  return shader;
}

}  // namespace

GlProgram GlProgram::fromFiles(const std::string& vertexPath, const std::string& fragmentPath) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertexPath);
  GLuint fs = 0;
  try {
    fs = compile(GL_FRAGMENT_SHADER, fragmentPath);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  GlProgram p;
  p.program_ = GlName<deleteProgram>(glCreateProgram());
  glAttachShader(p.program_.id(), vs);
  glAttachShader(p.program_.id(), fs);
  glLinkProgram(p.program_.id());
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p.program_.id(), GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetProgramiv(p.program_.id(), GL_INFO_LOG_LENGTH, &length);
    std::vector<char> log(static_cast<std::size_t>(std::max(length, 1)));
    glGetProgramInfoLog(p.program_.id(), length, nullptr, log.data());
    throw Error(vertexPath + " + " + fragmentPath + ": shaders do not link: " +
                firstLine(log.data()));
  }
  return p;
}

void GlProgram::use() const { glUseProgram(program_.id()); }
void GlProgram::set(const char* name, const glm::mat4& m) const {
  glUniformMatrix4fv(glGetUniformLocation(program_.id(), name), 1, GL_FALSE, glm::value_ptr(m));
}
void GlProgram::set(const char* name, const glm::mat3& m) const {
  glUniformMatrix3fv(glGetUniformLocation(program_.id(), name), 1, GL_FALSE, glm::value_ptr(m));
}
void GlProgram::set(const char* name, const glm::vec3& v) const {
  glUniform3fv(glGetUniformLocation(program_.id(), name), 1, glm::value_ptr(v));
}
void GlProgram::set(const char* name, const glm::vec4& v) const {
  glUniform4fv(glGetUniformLocation(program_.id(), name), 1, glm::value_ptr(v));
}
void GlProgram::set(const char* name, float f) const {
  glUniform1f(glGetUniformLocation(program_.id(), name), f);
}
void GlProgram::set(const char* name, int i) const {
  glUniform1i(glGetUniformLocation(program_.id(), name), i);
}

}  // namespace panoman::render
