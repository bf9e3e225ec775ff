#version 330 core
// Handle markers: screen-sized points.
layout(location = 0) in vec3 aPosition;
uniform mat4 uViewProj;
uniform float uSize;
void main() {
  gl_Position = uViewProj * vec4(aPosition, 1.0);
  gl_PointSize = uSize;
}
