#include "core/io/makehuman_body.h"

#include <algorithm>
#include <filesystem>

#include "core/base/error.h"

namespace panoman {

UvCorners mhTemplateUvs(const MhBaseMesh& base, const Triangles& F, const std::string& source) {
  // Faces of base.obj around each template vertex.
  std::vector<std::vector<int>> facesOf(kMhBodyVertexCount);
  for (int f = 0; f < base.faceCount(); ++f) {
    for (int c = base.faceStart[f]; c < base.faceStart[f + 1]; ++c) {
      const int v = base.cornerVertex[c];
      if (v < kMhBodyVertexCount) facesOf[static_cast<std::size_t>(v)].push_back(f);
    }
  }
  UvCorners out;
  out.uv = base.uvs;
  out.corner.resize(F.rows(), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    int face = -1;
    const int a = F(t, 0);
    if (a < 0 || a >= kMhBodyVertexCount) {
      throw Error(source + ": triangle " + std::to_string(t) + " uses vertex " + std::to_string(a) +
                  ", not one of the template's " + std::to_string(kMhBodyVertexCount));
    }
    for (int f : facesOf[static_cast<std::size_t>(a)]) {
      const auto first = base.cornerVertex.begin() + base.faceStart[f];
      const auto last = base.cornerVertex.begin() + base.faceStart[f + 1];
      if (std::find(first, last, F(t, 1)) != last && std::find(first, last, F(t, 2)) != last) {
        face = f;
        break;
      }
    }
    if (face < 0) {
      throw Error(source + ": triangle " + std::to_string(t) +
                  " lies in no face of the base mesh; is the mesh MakeHuman's (the template)?");
    }
    for (int k = 0; k < 3; ++k) {
      for (int c = base.faceStart[face]; c < base.faceStart[face + 1]; ++c) {
        if (base.cornerVertex[c] != F(t, k)) continue;
        if (base.cornerUv[c] < 0) {
          throw Error(source + ": face " + std::to_string(face) + " has no UVs");
        }
        out.corner(t, k) = base.cornerUv[c];
      }
    }
  }
  return out;
}

MhFittedMesh loadMhFittedMesh(const std::string& mhcloPath, const MhBaseMesh& base) {
  const MhClothes clo = readMhClothes(mhcloPath, static_cast<int>(base.positions.rows()));
  const std::string objPath =
      (std::filesystem::path(mhcloPath).parent_path() / clo.objFile).string();
  const MhBaseMesh obj = readMhBaseMesh(objPath);
  if (static_cast<std::size_t>(obj.positions.rows()) != clo.vertices.size()) {
    throw Error(mhcloPath + ": fits " + std::to_string(clo.vertices.size()) + " vertices, but " +
                objPath + " has " + std::to_string(obj.positions.rows()));
  }
  MhFittedMesh out;
  out.V = mhToTemplateMetres(fitMhClothes(clo, base.positions, mhcloPath));
  std::vector<std::array<int, 3>> tris, uvTris;
  bool hasUv = obj.uvs.rows() > 0;
  for (int f = 0; f < obj.faceCount(); ++f) {
    const int s = obj.faceStart[f], n = obj.faceStart[f + 1] - s;
    for (int k = 1; k + 1 < n; ++k) {
      tris.push_back({obj.cornerVertex[s], obj.cornerVertex[s + k], obj.cornerVertex[s + k + 1]});
      uvTris.push_back({obj.cornerUv[s], obj.cornerUv[s + k], obj.cornerUv[s + k + 1]});
      for (int u : uvTris.back()) hasUv = hasUv && u >= 0;
    }
  }
  out.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k)
      out.F(static_cast<Eigen::Index>(t), k) = tris[t][static_cast<std::size_t>(k)];
  if (hasUv) {
    out.uv.uv = obj.uvs;
    out.uv.corner.resize(out.F.rows(), 3);
    for (std::size_t t = 0; t < uvTris.size(); ++t)
      for (int k = 0; k < 3; ++k)
        out.uv.corner(static_cast<Eigen::Index>(t), k) = uvTris[t][static_cast<std::size_t>(k)];
  }
  return out;
}

}  // namespace panoman
