#pragma once
// The built-in template: the MakeHuman base mesh that Debian's assimp-testmodels package ships as
// a zipped COLLADA file. Every model in PanoMan shares its vertex order and its triangles.
//
// The template is read with our own libzip + pugixml reader, not with Assimp: Assimp permutes
// the vertices, and the vertex order of the file is the identity of the template.

#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// Where Debian's assimp-testmodels package installs the template (a .zae, i.e. a zip archive
/// holding human.dae).
inline constexpr const char* kTemplatePath = "/usr/share/assimp/models/Collada/human.zae";

/// Split polygons into triangles deterministically, keeping each polygon's orientation.
///
/// Inputs:
///   V         #V by 3 vertex positions; only read to choose the diagonal of quads
///   polygons  #P lists of vertex indices into V, each listing one polygon's corners in order
///             (at least 3 corners, every index in [0, #V))
/// Returns #T by 3 triangles, emitted in polygon order:
///   - a triangle (a, b, c) passes through unchanged (one row);
///   - a quad (a, b, c, d) is split along its shorter diagonal into two consecutive rows:
///     if |a - c| <= |b - d| (compared as squared distances) into (a, b, c), (a, c, d),
///     else into (a, b, d), (b, c, d);
///   - an n-gon with n > 4 is fan-triangulated from its first corner into n - 2 rows
///     (p0, p1, p2), (p0, p2, p3), ..., (p0, p[n-2], p[n-1]). This is only right for convex,
///     planar-ish polygons; the template and our own files contain none.
/// Throws panoman::Error if a polygon has fewer than 3 corners or an index outside [0, #V).
/// File readers check both first, so that their message can name the file and line.
Triangles triangulatePolygons(const Points& V, const std::vector<std::vector<int>>& polygons);

/// Load the template mesh from the MakeHuman COLLADA file.
///
/// Inputs:
///   path  a .zae (zip archive holding one .dae, or a manifest.xml naming it) or a .dae file
///         (COLLADA 1.4); the format is recognised from the file's first bytes
/// Returns the geometry "human-baseMesh" (the eyes geometry is ignored):
///   V  #V by 3 positions in metres, Y up; row i is the i-th position of the float_array of the
///      geometry's POSITION source, exactly as written in the file (parsed as double). The
///      transform of the node instancing the geometry and the asset's unit are applied only when
///      they are not the identity (they are the identity in the template).
///   F  #F by 3 triangles from triangulatePolygons, in the order of the file's polygons: polygon
///      k of the polylist gives the next one (triangle) or two (quad) rows. Orientation is the
///      file's own: the template's quads are counter-clockwise seen from outside, so the closed
///      surface has positive signed volume and no flip is applied.
/// For the template: #V = 13380, #F = 26756 (13378 quads), closed and genus 0.
/// Throws panoman::Error naming the file if it is missing (with the apt-get hint), is neither a
/// zip nor XML, holds no .dae, has no geometry "human-baseMesh", or its counts or indices are
/// inconsistent.
TriMesh loadTemplate(const std::string& path = kTemplatePath);

}  // namespace panoman
