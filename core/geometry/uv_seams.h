#pragma once
// Texture coordinates given per triangle corner, and the split along UV seams that formats with
// one UV per vertex (glTF) need.

#include <Eigen/Core>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// #N by 2 texture coordinates (u, v), v up as in OBJ.
using Uvs = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// Texture coordinates per triangle corner: corner(f, k) indexes the UV of vertex F(f, k).
struct UvCorners {
  Uvs uv;            ///< #T by 2
  Triangles corner;  ///< #F by 3 indices into uv
  bool empty() const { return corner.rows() == 0; }
};

/// A mesh split along its UV seams: one output vertex per distinct (vertex, UV index) pair.
struct UvSplit {
  /// #S: the input vertex each output vertex copies. Output vertex i < #V is input vertex i
  /// (with the UV of its first corner in face order); the copies a seam needs follow, in the
  /// order of their first corner.
  std::vector<int> source;
  Triangles F;  ///< #F by 3 triangles over the output vertices, the input's in order
  Uvs uv;       ///< #S by 2, one UV per output vertex
};

/// Splits a mesh along its UV seams.
///   numVertices  #V
///   F            #F by 3 vertex indices in [0, #V)
///   uv           corner #F by 3 indices into uv.uv (#T by 2)
/// A vertex no triangle uses keeps its place with UV (0, 0). Asserts the sizes and indices.
UvSplit splitUvSeams(int numVertices, const Triangles& F, const UvCorners& uv);

}  // namespace panoman
