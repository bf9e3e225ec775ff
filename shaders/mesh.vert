#version 330 core
// The body: positions and normals in world space (m), optional per-vertex colours.
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec3 aColour;
uniform mat4 uViewProj;
uniform mat4 uView;
out vec3 vNormalEye;
out vec3 vPositionEye;
out vec3 vColour;
void main() {
  vNormalEye = mat3(uView) * aNormal;
  vPositionEye = (uView * vec4(aPosition, 1.0)).xyz;
  vColour = aColour;
  gl_Position = uViewProj * vec4(aPosition, 1.0);
}
