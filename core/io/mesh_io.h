#pragma once
// Reading and writing triangle meshes as Wavefront OBJ, PLY, OFF, STL and binary glTF (.glb,
// through core/io/gltf_io.h), keeping the file's vertices exactly: same count, same order, no
// dropped or reordered faces (STL, which stores no shared vertices, is welded). Every PanoMan
// mesh shares the template's vertex order, so a reader that reorders would silently break models.
//
// OBJ and PLY are parsed and written by our own strict code, bit-exact in double precision;
// OpenMesh 9.0 reads and writes both as float32 and accepts lines it cannot parse. OFF and STL
// go through OpenMesh (core/io/openmesh_formats.h), with our checks around it. OpenMesh's .om is
// refused: its reader trusts the file's connectivity. docs/formats.md gives the reasons in full.
// Numbers are read and written with std::from_chars / std::to_chars, which ignore the C locale.

#include <string>

#include "core/geometry/mesh.h"
#include "core/geometry/uv_seams.h"

namespace panoman {

/// Read a triangle mesh from a .obj, .ply, .off, .stl or .glb file (extension compared
/// case-insensitively).
///
/// Inputs:
///   path  the file to read:
///         .obj  `v x y z` lines (extra numbers on the line, e.g. w or colours, are ignored) and
///               `f` lines with 3 or more corners written `a`, `a/t`, `a//n` or `a/t/n`; a is
///               1-based, or negative for relative to the vertices defined so far. vt, vn, vp,
///               g, o, s, l, p, mtllib, usemtl and comments are ignored; a trailing backslash
///               continues a line; any other statement is an error.
///         .ply  ascii, binary_little_endian or binary_big_endian 1.0, with an element "vertex"
///               holding scalar properties x, y, z (any type; other properties are skipped) and
///               an element "face" holding a list property vertex_indices (or vertex_index) of
///               an integer type; other elements and properties are skipped. Data after the
///               last element is an error: it means the header's counts do not match the data.
///         .off  ASCII OFF as readOffPolygons (core/io/openmesh_formats.h) reads it through
///               OpenMesh: "OFF", the counts, 3 numbers per vertex, "n i_1 ... i_n" per face
///               (0-based), no comments or colours; positions rounded to float32.
///         .stl  binary or ASCII STL through OpenMesh, corners welded: equal positions become one
///               vertex, numbered in order of first appearance (STL keeps no vertex order);
///               float32 positions. A triangle with two equal corners, or one that welding makes
///               non-manifold, is refused.
///         .glb  binary glTF 2.0 as readGlb reads it (one mesh, one triangle primitive); its
///               normals and morph targets are dropped. Positions are float32 in the file.
/// Returns
///   V  #V by 3 positions, row i = the i-th vertex of the file
///   F  #F by 3 triangles, the file's faces in order, polygons split by triangulatePolygons
///      (quads along the shorter diagonal, so a quad gives two consecutive rows)
/// Throws panoman::Error naming the file, and the line (OBJ, ASCII PLY header and data) or the
/// element (binary PLY), if the file is missing, the extension is unknown, a line does not
/// parse, a face has fewer than 3 corners or an index outside the vertices, a coordinate is NaN
/// or infinite, the file has no faces, or binary data is truncated; for .off and .stl, also if
/// OpenMesh could not build a face as the file gives it (a repeated corner, a non-manifold edge
/// or vertex); for .glb, whatever readGlb rejects; for .om, always (see above).
TriMesh readMesh(const std::string& path);

/// readMesh on a file's bytes already in memory: `name` (a path or any label) picks the format
/// by its extension, as in readMesh, and names the input in errors. The same checks, the same
/// result.
TriMesh parseMesh(const std::string& bytes, const std::string& name);

/// Write a triangle mesh to a .obj, .ply, .off, .stl or .glb file (extension compared
/// case-insensitively).
///
/// Inputs:
///   path  the file to write; it is written to a temporary file in the same folder and then
///         renamed over `path`, so readers see either the old or the complete new file. On
///         failure the temporary is removed and an existing `path` is left as it was. The new
///         file gets default permissions (0666 minus the umask), not those of the file replaced.
///         .obj  `v` lines with the shortest decimal text that reads back to the same double
///               (so readMesh returns bit-identical positions), then 1-based `f a b c` lines.
///         .ply  binary_little_endian 1.0: vertex x, y, z as `property double`, faces as
///               `property list uchar int vertex_indices`.
///         .off  ASCII OFF written by OpenMesh: positions rounded to float32 (printed exactly),
///               faces "3 a b c" (0-based).
///         .stl  binary STL written by OpenMesh: float32 positions and face normals.
///         .glb  binary glTF 2.0 written by writeGlb (without morph targets): positions rounded
///               to float32 (so readMesh returns them to within float32 precision, not
///               bit-identical), area-weighted vertex normals, uint32 indices.
///   mesh  the mesh to write: V #V by 3 finite positions, F #F by 3 indices into V, #F > 0
///         (readMesh rejects files without faces, so writeMesh never produces one)
/// Throws panoman::Error naming the file if the extension is unknown, the mesh breaks the
/// conditions above (checked before anything is written), or the file cannot be written; for
/// .glb, .off and .stl, also if a coordinate is beyond the float32 range; for .off and .stl, also
/// if a triangle repeats a vertex or makes an edge or vertex non-manifold (OpenMesh's mesh cannot
/// hold it, and readMesh would refuse the file).
void writeMesh(const std::string& path, const TriMesh& mesh);

/// writeMesh's .obj with texture coordinates: the `v` lines, then one `vt u v` line per row of
/// uv.uv (#T by 2, finite), then `f a/ta b/tb c/tc` with ta = uv.corner(f, 0) + 1, ...
///   uv  corner #F by 3 indices into uv.uv
/// Throws panoman::Error as writeMesh does, and if the UVs do not fit the triangles.
void writeObjWithUvs(const std::string& path, const TriMesh& mesh, const UvCorners& uv);

/// The checks every mesh writer makes before writing anything.
///
/// Inputs:
///   path  the file about to be written; only named in the message
///   V     #V by 3 positions
///   F     #F by 3 vertex indices
/// Throws panoman::Error "PATH: not written: ..." unless #F > 0, every coordinate of V is finite
/// and every index of F is in [0, #V); the message names the first offending vertex or triangle.
void checkWritableMesh(const std::string& path, const Points& V, const Triangles& F);

}  // namespace panoman
