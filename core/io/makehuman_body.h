#pragma once
// What exports add to the template body from MakeHuman's assets (assets/makehuman/): the default
// UV layout of base.obj on the template's triangles, and the eyeballs of eyes/ at rest.

#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/uv_seams.h"
#include "core/io/makehuman.h"

namespace panoman {

/// MakeHuman's default UV layout on the template's triangles.
///   base    base.obj (its first kMhBodyVertexCount vertices are the template's, in order)
///   F       #F by 3 triangles over the template's vertices, each inside one face of base.obj
///           (as human.zae's triangles are: MakeHuman's quads split in two)
///   source  names base.obj in messages
/// Returns uv = base.obj's vt table and corner(f, k) = the vt of vertex F(f, k) in the base.obj
/// face holding triangle f. Throws Error naming `source` if some triangle lies in no face of
/// base.obj or that face has no UVs.
UvCorners mhTemplateUvs(const MhBaseMesh& base, const Triangles& F, const std::string& source);

/// A fitted mesh (clothes, eyes) in the template's frame.
struct MhFittedMesh {
  Points V;      ///< #E by 3 positions (m): the .mhclo fit on base.obj, in template metres
  Triangles F;   ///< #Q by 3, the mesh's quads split along the diagonal from their first corner
  UvCorners uv;  ///< per-corner UVs of F (empty if the mesh has none)
};

/// Reads a .mhclo and the mesh it names (obj_file, beside it), and fits it to base.obj's rest
/// positions (without the default macro targets, so within a few mm of the template).
/// Throws Error naming the file at fault, or if the .mhclo lists other than one vertex per
/// vertex of the mesh.
MhFittedMesh loadMhFittedMesh(const std::string& mhcloPath, const MhBaseMesh& base);

}  // namespace panoman
