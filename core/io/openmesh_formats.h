#pragma once
// OFF and STL meshes through OpenMesh (libopenmesh-dev 9.0), behind readMesh / parseMesh /
// writeMesh (core/io/mesh_io.h, which documents the formats for users). OpenMesh's types stay
// in the .cpp: OpenMesh is a private dependency of panoman_io.
//
// OpenMesh's readers report success on much bad input (a vertex line that does not parse reads
// as garbage, a face with an index out of range is dropped, a non-manifold face gets copies of
// its vertices), so each reader here first checks the file itself (syntax, counts, indices;
// one-line errors naming the file and line) and then refuses the mesh OpenMesh built unless its
// counts are the file's. OpenMesh's own messages (omerr, omlog, omout) are switched off.

#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// A mesh as the file lists it, before triangulation: OpenMesh's PolyMesh turned into arrays.
///   V         #V by 3 positions, row i = the file's i-th vertex (for STL: the i-th distinct
///             position, in order of first appearance)
///   polygons  #P corner lists into V, the file's faces in order, each starting at the file's
///             first corner
struct PolygonMesh {
  Points V;
  std::vector<std::vector<int>> polygons;
};

/// ASCII OFF: the line "OFF", then "#V #F #E", then #V lines of 3 numbers, then #F lines
/// "n i_1 ... i_n" with n >= 3 and 0-based indices; blank lines may stand anywhere, nothing may
/// follow the last face. No comments ('#'), colours or other OFF variants: OpenMesh's reader
/// would misread them. Positions are rounded to float32 (OpenMesh's OFF reader stores floats).
/// Throws panoman::Error naming `path` and the line.
PolygonMesh readOffPolygons(const std::string& path, const std::string& bytes);

/// STL, binary (80-byte header, uint32 count, 50 bytes per triangle, nothing after) or ASCII
/// ("solid", then facet / outer loop / 3 vertex / endloop / endfacet blocks, then "endsolid").
/// STL repeats each corner's position, so the corners are welded: equal positions become one
/// vertex, numbered in order of first appearance. Throws panoman::Error naming `path` if the
/// file breaks that syntax, a triangle has two equal corners, or welding makes an edge or a
/// vertex non-manifold (OpenMesh would then drop the triangle or copy its vertices).
PolygonMesh readStlPolygons(const std::string& path, const std::string& bytes);

/// The bytes of `mesh` as written by OpenMesh's writer for `extension` (".off": ASCII, positions
/// as float32 with 9 significant digits, exact for a float; ".stl": binary, float32 positions
/// and face normals).
/// Precondition: checkWritableMesh(path, mesh.V, mesh.F) holds.
/// Throws panoman::Error "PATH: not written: ..." if a triangle repeats a vertex or makes an edge
/// or vertex non-manifold (OpenMesh's halfedge mesh cannot hold it; readMesh would refuse such a
/// file), or a coordinate is beyond the float32 range.
std::string openMeshBytes(const std::string& path, const std::string& extension,
                          const TriMesh& mesh);

}  // namespace panoman
