#pragma once
// Binary glTF 2.0 (.glb) export and import of one triangle mesh, through tinygltf (Debian's
// libtinygltf-dev). glTF is Y-up in metres, like PanoMan's meshes, so positions are stored as
// they are. The vertex order is kept: row i of V is vertex i of the file, in both directions.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/uv_seams.h"

namespace panoman {

/// A glTF metallic-roughness material, optionally with a base colour texture.
struct GlbMaterial {
  std::string name = "skin";
  /// Linear RGBA in [0, 1] (glTF's baseColorFactor is linear, not sRGB): a light skin tone.
  /// With a texture, it multiplies the texture's colour.
  std::array<double, 4> baseColour{0.80, 0.52, 0.40, 1.0};
  /// The bytes of a PNG file embedded as the base colour texture (read through TEXCOORD_0), or
  /// empty for none. Not decoded: it must be a PNG.
  std::string texturePng;
  double roughness = 0.55;  ///< [0, 1]
  double metallic = 0.0;    ///< [0, 1]
  /// Equal materials of a file are written once (the eyes' two nodes share their texture).
  bool operator==(const GlbMaterial&) const = default;
};

/// A further mesh of the file (e.g. the eyeballs), with its own node and material.
struct GlbPart {
  std::string name;  ///< the mesh's and the node's name; not "body"
  Points V;          ///< #P by 3 positions (m), finite, within float32
  Triangles F;       ///< #Q by 3 indices into V, #Q > 0
  UvCorners uv;      ///< empty, or per-corner UVs of F (split at seams as for the body)
  GlbMaterial material;
  /// With GlbOptions::skin: empty (the part is not skinned), or #P joint indices, vertex i bound
  /// rigidly (weight 1) to joint skinJoint[i] (the eyes to eye_l / eye_r).
  std::vector<int> skinJoint;
  /// The node's transform (TRS, a uniform scale): V is in the node's frame, x_parent =
  /// translation + scale * rotation * x. Identity for a part whose V is where it shows. A skinned
  /// part keeps the identity (glTF ignores a skinned node's transform).
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< unit
  double scale = 1;                                              ///< > 0
  /// A child of the body node, so that the body node's transform and its animation channels move
  /// the part too (the eyes of an animation with root motion); otherwise a scene root. Not for a
  /// skinned part.
  bool childOfBody = false;
};

/// The keys of a part's node: each channel #K (the animation's key times) or empty for none.
struct GlbNodeKeys {
  Points translation;                        ///< #K by 3 (m), or 0 rows
  std::vector<Eigen::Quaterniond> rotation;  ///< #K unit quaternions, or empty
  std::vector<double> scale;                 ///< #K uniform scales > 0, or empty
};

/// A skeleton the body is bound to (a glTF skin, linear blend skinning). Each joint is a node
/// named after it, a child of its parent's node, translated from it by the rest offset and not
/// rotated: the joints' frames are the rest pose's world axes, as SkeletonPose's rotations are
/// (core/rig/skinning.h), and inverse bind matrix j is the translation by -restJoints.row(j).
struct GlbSkin {
  std::vector<std::string> jointNames;  ///< #J unique, non-empty names
  std::vector<int> parents;             ///< #J: -1 for joint 0 only, parents[j] in [0, j)
  Points restJoints;                    ///< #J by 3 rest (bind) positions (m)
  /// #V by #J skin weights of the body's vertices (rows in V's order), finite and >= 0, every row
  /// with a positive sum. The kMaxInfluences largest of a row are kept and renormalised
  /// (JOINTS_0 / WEIGHTS_0, then JOINTS_1 / WEIGHTS_1 when a vertex has more than 4).
  Eigen::SparseMatrix<double, Eigen::RowMajor> weights;
  static constexpr int kMaxInfluences = 8;
};

/// Keyframes the file plays (one glTF animation), every channel on the same key times.
struct GlbAnimation {
  std::string name = "clip";
  std::vector<double> times_s;  ///< #K >= 1 key times (s), finite, >= 0, strictly increasing
  /// #K by #T weights of the body's morph targets (a "weights" channel of the body node), or
  /// 0 columns for none. #T must be the number of morph targets.
  Eigen::MatrixXd morphWeights;
  /// With a skin: per joint, #K local rotations (rest-relative, as SkeletonPose::local, so the
  /// node's rotation itself) or empty for a joint that is not animated; empty for none.
  std::vector<std::vector<Eigen::Quaterniond>> jointRotations;
  /// #K by 3 positions (m) of joint 0 (with a skin) or of the body node (without), or 0 rows.
  Points rootTranslation;
  /// Without a skin: #K rotations of the body node, or empty.
  std::vector<Eigen::Quaterniond> bodyRotation;
  /// Empty, or one per GlbOptions::parts (in their order): the keys of that part's node, on the
  /// same times (a part that is not animated: all channels empty). Not for a skinned part.
  std::vector<GlbNodeKeys> partKeys;
};

/// What writeGlb stores besides positions, normals and triangles.
struct GlbOptions {
  /// Morph targets as (name, positions): each Points is #V by 3 absolute positions (m) of the
  /// mesh with that target fully applied, in the mesh's vertex order. Written as glTF POSITION
  /// displacements (target - V); the names go to mesh.extras.targetNames, the convention that
  /// Blender and three.js read. Names need not be unique and may be empty.
  std::vector<std::pair<std::string, Points>> morphTargets;
  /// Per-corner UVs of F (uv.corner #F by 3), or empty for none. glTF keeps one UV per vertex,
  /// so the mesh is split at the UV seams (splitUvSeams): the file then holds #S >= #V vertices,
  /// vertex i < #V being V's vertex i, and mesh.extras.templateVertex lists, for each of the #S
  /// vertices, the vertex of V it copies (docs/formats.md, "glTF export").
  UvCorners uv;
  GlbMaterial material;         ///< the body's material
  std::vector<GlbPart> parts;  ///< further meshes, each its own node (the eyes)
  /// Morph target displacements: a target in which at most a quarter of the vertices move by
  /// more than this (m, any coordinate) is stored as a sparse accessor of those vertices only
  /// (the others read as 0). Negative: every target dense, exact.
  double sparseTolerance_m = -1;
  /// Bind the body (and the parts with skinJoint) to this skeleton; nodes "skeleton" roots it.
  std::optional<GlbSkin> skin;
  /// An animation of the morph weights and (with a skin) the joints.
  std::optional<GlbAnimation> animation;
  /// Written as mesh.extras of the body, beside targetNames and templateVertex (e.g. what drives
  /// each corrective): a JSON object's text, or empty.
  std::string bodyExtrasJson;
};

/// Write a triangle mesh as a binary glTF 2.0 file (.glb; the extension is not checked).
///
/// Inputs:
///   path     the file to write; written to a temporary file in the same folder and renamed
///            over `path`, so on any failure an existing `path` is left as it was and no
///            half-written file is left behind
///   V        #V by 3 positions (m), finite and within the range of float32
///   F        #F by 3 vertex indices in [0, #V), counter-clockwise seen from outside; #F > 0
///   options  optional morph targets (see GlbOptions); each #V by 3, finite, within float32
/// The file holds one scene with a node and mesh "body" of one primitive (mode TRIANGLES) with
///   POSITION  float32 VEC3, V rounded to float32, with accessor min / max
///   NORMAL    float32 VEC3, vertexNormals(V, F) (unit, area-weighted; (0, 0, 1) for a vertex
///             no triangle gives a normal), computed before the seams are split, so the seams
///             do not show in the shading
///   TEXCOORD_0  float32 VEC2 (u, 1 - v) when options.uv is given (glTF's v points down)
///   indices   UNSIGNED_INT SCALAR, the rows of F in order
///   material  options.material (pbrMetallicRoughness)
///   targets   one per morph target, a POSITION float32 VEC3 displacement with min / max;
///             mesh.weights all 0 and mesh.extras.targetNames the names
/// then one node and mesh per part (with its translation / rotation / scale where they are not the
/// identity; a child of the body node with childOfBody, else a scene root; equal materials
/// written once), in one buffer (the GLB's BIN chunk), one bufferView per
/// accessor, tightly packed (no byteStride), with target ARRAY_BUFFER or ELEMENT_ARRAY_BUFFER (none
/// for sparse, animation and inverse-bind data). asset.version is "2.0", asset.generator "PanoMan
/// Studio". With options.skin the body's primitive also has JOINTS_0 / WEIGHTS_0 (UNSIGNED_SHORT
/// and float32 VEC4; JOINTS_1 / WEIGHTS_1 when some vertex has more than 4 influences), float32
/// weights summing to 1 in float32, unused slots joint 0 with weight 0; the joints are nodes
/// under one scene root node "skeleton" (no transform), the skin's inverseBindMatrices float32
/// MAT4 and its skeleton the root joint. The skinned body node is a scene root without transform.
/// With options.animation, one animation whose samplers share one input accessor (float32, with
/// min / max), LINEAR, with a "weights" channel of the body node and a rotation channel per
/// animated joint, a translation channel of joint 0 (or of the body node without a skin), a
/// rotation channel of the body node and translation / rotation / scale channels (scale VEC3, the
/// uniform scale thrice) of the parts' nodes that partKeys animates.
/// Throws panoman::Error naming the file if the mesh, a morph target, the skin or the animation
/// breaks the conditions above (checked before anything is written) or the file cannot be written.
void writeGlb(const std::string& path, const Points& V, const Triangles& F,
              const GlbOptions& options = {});

/// A mesh read from a .glb file.
struct GlbMesh {
  Points V;                              ///< #V by 3 positions (m), float32 values as doubles
  Triangles F;                           ///< #F by 3 vertex indices in [0, #V)
  Points normals;                        ///< #V by 3 NORMAL as stored, or 0 rows if none
  std::vector<std::string> targetNames;  ///< one per target ("" where the file names none)
  std::vector<Points> targets;           ///< #V by 3 absolute positions: V + displacement
  Uvs uv;  ///< #V by 2 TEXCOORD_0 as (u, 1 - t) of the file (v up, as in OBJ), or 0 rows
  /// mesh.extras.templateVertex when the file has it (one index >= 0 per vertex), else empty.
  std::vector<int> templateVertex;
};

/// The mesh of `g` welded back through g.templateVertex: #T by 3 positions (T = the largest
/// index + 1), row t = the position of the first exported vertex that copies t, and F over
/// those. Throws Error naming `source` if g has no templateVertex or some index in [0, T) has
/// no vertex.
TriMesh weldByTemplateVertex(const GlbMesh& g, const std::string& source);

/// Read the mesh of a binary glTF 2.0 file (.glb), as writeGlb writes it.
///
/// Inputs:
///   path  a .glb holding exactly one mesh, or several of which exactly one is named "body"
///         (writeGlb's file with parts): that mesh is read. It has one primitive of mode TRIANGLES, with
///         POSITION (float32 VEC3, finite), optionally NORMAL (float32 VEC3), optionally indices
///         (UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT SCALAR; without them every three
///         vertices make a triangle), optionally TEXCOORD_0 (float32 VEC2) and
///         mesh.extras.templateVertex, and optionally morph targets, each with a POSITION
///         displacement (float32 VEC3; other target attributes are ignored). Accessors may be
///         strided but not sparse. Materials, textures, images, cameras, skins and animations
///         are ignored, and so are node transforms: positions are the accessor's values.
///         targetNames come from mesh.extras.targetNames when it lists one string per target.
/// Returns the mesh (see GlbMesh). The file's vertex order is kept, and no vertices are welded.
/// Throws panoman::Error naming the file if it is missing or not a regular file, is not binary
/// glTF 2.0 (or is truncated), has no mesh, several and not one "body", or several primitives, the primitive is
/// not triangles, an accessor is of another type, out of its buffer or sparse, a position is
/// not finite, or an index is outside the vertices.
GlbMesh readGlb(const std::string& path);

/// readGlb on a .glb file's bytes already in memory; `source` (a path or any label) names the
/// input in errors, and buffers given by URI are looked for beside it, as readGlb looks for them
/// beside the file. The same checks, the same result.
GlbMesh parseGlb(std::span<const std::uint8_t> bytes, const std::string& source);

}  // namespace panoman
