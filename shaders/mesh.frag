#version 330 core
// Two lights fixed to the camera (key from the upper left, fill from the right) and a little
// specular; back faces (inside of an open or folded surface) are tinted so they stand out.
in vec3 vNormalEye;
in vec3 vPositionEye;
in vec3 vColour;
uniform int uUseColours;
uniform vec3 uBaseColour;
out vec4 fragColour;
void main() {
  vec3 n = normalize(vNormalEye);
  vec3 toEye = normalize(-vPositionEye);
  bool back = dot(n, toEye) < 0.0;
  if (back) n = -n;
  vec3 key = normalize(vec3(-0.4, 0.6, 0.7));
  vec3 fill = normalize(vec3(0.6, 0.1, 0.4));
  float diffuse = 0.72 * max(dot(n, key), 0.0) + 0.25 * max(dot(n, fill), 0.0);
  float specular = 0.18 * pow(max(dot(reflect(-key, n), toEye), 0.0), 24.0);
  vec3 base = uUseColours != 0 ? vColour : uBaseColour;
  if (back) base = vec3(0.75, 0.25, 0.25);
  // Colours arrive sRGB-encoded; shade in linear light and encode again.
  vec3 linearBase = pow(base, vec3(2.2));
  vec3 colour = linearBase * (0.16 + diffuse) + vec3(specular);
  fragColour = vec4(pow(clamp(colour, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
