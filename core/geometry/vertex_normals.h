#pragma once
// Per-vertex normals of a triangle mesh, shared by the renderer and the file writers.

#include "core/geometry/mesh.h"

namespace panoman {

/// Area-weighted unit vertex normals.
///
/// Inputs:
///   V  #V by 3 vertex positions (m), finite
///   F  #F by 3 vertex indices in [0, #V), counter-clockwise seen from outside
/// Returns #V by 3 normals: row i is the sum over the triangles using vertex i of their
/// (p1 - p0) x (p2 - p0), i.e. each face normal weighted by twice its area, scaled to unit
/// length. A vertex whose sum is zero (used by no triangle, or only by degenerate ones, or by
/// triangles that cancel) gets (0, 0, 1), so every row is a unit vector.
/// Precondition (not checked): the indices are in range.
Points vertexNormals(const Points& V, const Triangles& F);

}  // namespace panoman
