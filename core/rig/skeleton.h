#pragma once
// The skeleton of the template: 55 named joints in a tree rooted at the pelvis, each joint a fixed
// affine combination of template vertices (a joint regressor). Every identity is a deformation
// of the template with the same vertex order, so the same regressor places the joints of any
// identity: regressJoints(skeleton, V) = regressor * V.
//
// computeTemplateSkeleton derives the regressor from the template mesh itself (no typed-in
// coordinates): limb axes from cross-section rings (isolines of geodesic distance from an
// extremity, or plane sections), joints where the axes bend or the sections narrow, and
// anthropometric proportions where the surface shows no joint. Each joint's weights are the
// smallest (least-squares) affine weights over the vertices of the cross-section band through
// the joint (for the eyes: the socket's vertices) that reproduce the joint on the template, so
// the joint follows the local shape of that band. See README.md, "The skeleton", for how each
// joint is located. Left and right joints are exact mirror images through mirrorMap; joints on the
// midline have mirror-symmetric weights. The file assets/skeleton.json is this function's output
// (`panoman skeleton --out assets/skeleton.json`).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// Joints, their tree and the joint regressor.
struct Skeleton {
  /// #J joint names, unique (for the template skeleton: kTemplateJointNames, in that order).
  std::vector<std::string> names;
  /// #J parent indices: parents[j] < j, and -1 for the root (joint 0) only.
  std::vector<int> parents;
  /// #J by #V joint regressor: row j holds joint j's weights on the vertices, finite and summing
  /// to 1 (an affine combination), so joints = regressor * V moves with rigid motions and
  /// uniform scaling of V exactly as the vertices do.
  Eigen::SparseMatrix<double, Eigen::RowMajor> regressor;

  int numJoints() const { return static_cast<int>(names.size()); }
  /// Index of the joint called `name`; throws Error if there is none.
  int index(const std::string& name) const;
};

/// The 55 joints of the template skeleton, in order (parents before children). Side suffix _l is
/// the character's left (+x), _r its right. Per hand: thumb1 = CMC, thumb2 = MCP, thumb3 = IP;
/// index1 / middle1 / ring1 / pinky1 = MCP knuckle, ...2 = PIP, ...3 = DIP.
inline constexpr int kTemplateJointCount = 55;
extern const char* const kTemplateJointNames[kTemplateJointCount];
/// Parent of each joint of kTemplateJointNames (index into it), -1 for the pelvis.
extern const int kTemplateJointParents[kTemplateJointCount];

/// Computes the template skeleton from the template mesh (the tool behind assets/skeleton.json).
///
/// Inputs:
///   V  #V by 3 positions of the template (metres, Y up, feet at the lowest y, facing +z, its
///      left at +x), mirror-symmetric about x = 0 (see mirrorMap)
///   F  #F by 3 triangles: a closed, connected, consistently oriented surface
/// Returns the skeleton with kTemplateJointNames / kTemplateJointParents and a #J by #V
/// regressor. Deterministic: the same input gives bit-identical output. Every joint lies inside
/// the surface (winding number > 1/2) except eye_l / eye_r, which are the centres of the eye
/// sockets: those are spherical pockets of the skin, so their centres lie in the pocket, just
/// outside the closed surface, where the (separate) eyeball sits.
/// Throws Error if the mesh is not symmetric or not closed, or its shape does not show the
/// features the construction looks for (five fingertips per hand, eye sockets, ears, a crotch,
/// ...), naming what was not found.
Skeleton computeTemplateSkeleton(const Points& V, const Triangles& F);

/// Joint positions of an identity or pose with the template's vertex order.
///   V  #V by 3 positions, #V = skeleton.regressor.cols()
/// Returns #J by 3 positions (m), row j = sum_i regressor(j, i) * V.row(i).
/// Throws Error if #V does not match.
Points regressJoints(const Skeleton& skeleton, const Points& V);

/// Mirror partner of each vertex through the plane x = 0.
///
/// Inputs:
///   V    #V by 3 positions
///   tol  largest accepted distance (m) between (-x, y, z) of a vertex and its partner
/// Returns #V indices: result[i] is the vertex nearest to (-V(i,0), V(i,1), V(i,2)); vertices on
/// the plane are their own partners. The map is an involution (result[result[i]] == i).
/// Throws Error if some vertex has no partner within tol or two vertices claim the same partner.
std::vector<int> mirrorMap(const Points& V, double tol = 1e-5);

/// Checks the invariants of Skeleton (names unique and non-empty, parents[0] == -1 and
/// parents[j] in [0, j) otherwise, regressor #J rows, weights finite, each row summing to 1
/// within 1e-9, numVertices columns). Throws Error starting with `what` and naming the joint.
void validateSkeleton(const Skeleton& skeleton, int numVertices, const std::string& what);

/// Writes the skeleton as JSON, atomically (temporary file in the same folder, then renamed over
/// `path`). Layout:
///   {"format": "panoman-skeleton", "version": 1, "vertices": #V,
///    "joints": [{"name": "pelvis", "parent": null, "vertices": [i, ...],
///                "weights": [w, ...]}, {"name": "spine1", "parent": "pelvis", ...}, ...]}
/// Joints in order, parents by name, each joint's vertex indices increasing with their weights
/// (shortest decimal text that reads back to the same double). Throws Error naming the file if
/// validateSkeleton fails or the file cannot be written; an existing file is then left as it was.
void writeSkeleton(const std::string& path, const Skeleton& skeleton);

/// Reads a file written by writeSkeleton, for a mesh of `numVertices` vertices.
/// Throws Error with a one-line message naming the file (and the joint, where there is one) when
/// the file is missing or not JSON, the layout differs, "vertices" is not numVertices, a name is
/// empty or repeated, a parent is unknown, the parents form a cycle or a parent is listed after
/// its child, there is not exactly one root, a vertex index is out of range or repeated, the
/// vertex and weight lists differ in length, or a joint's weights are not finite or do not sum
/// to 1 within 1e-9.
Skeleton readSkeleton(const std::string& path, int numVertices);

}  // namespace panoman
