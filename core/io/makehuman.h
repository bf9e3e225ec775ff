#pragma once
// MakeHuman's own file formats (MakeHuman 1.x, CC0 assets; docs/formats.md "MakeHuman"): strict
// readers for `.target`, the base mesh `base.obj`, the skeleton `.mhskel`, the skin weights
// `.mhw` and `modeling_modifiers.json`; the conversion of MakeHuman's BVH files to the project's
// axes and units; and the macro model (gender, age, muscle, weight, ethnic mix) as MakeHuman
// blends its targets.
//
// Units and axes. MakeHuman's base mesh and targets are in decimetres, Y up, the character
// facing +z with its left ("l-", ".L") at +x. The template human.zae is
// mhToTemplateMetres(base + default targets): 0.1 x the decimetres, shifted up by
// kMhTemplateOffsetY_m. MakeHuman's BVH files are Z up (facing -y), in decimetres.
//
// Every parseX(text, source) reads a file's bytes held in memory; readX(path) reads the file and
// calls it with source = path. All throw panoman::Error with a one-line message
// "<source>[:<line>]: <problem>" on bad input.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/io/bvh.h"
#include "core/geometry/mesh.h"

namespace panoman {

/// Vertices of MakeHuman's base mesh base.obj (hm08): the body, then helpers and joint cubes.
inline constexpr int kMhBaseVertexCount = 19158;
/// Vertices 0 .. kMhBodyVertexCount - 1 of base.obj are the template's, in its order.
inline constexpr int kMhBodyVertexCount = 13380;
/// Height (m) that mhToTemplateMetres adds: the template stands on y = 0, base.obj is centred.
inline constexpr double kMhTemplateOffsetY_m = 0.8183;

/// Float rows of 3 (target offsets, in decimetres).
using MhOffsets = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// ---------------------------------------------------------------------------------------------
// .target

/// A morph target: displacements of some base.obj vertices.
struct MhTarget {
  std::vector<std::int32_t> indices;  ///< #N base.obj vertex indices, strictly increasing, >= 0
  MhOffsets offsets;                  ///< #N by 3 displacements in decimetres, row i of indices[i]
};

/// Parses a .target file: lines "index dx dy dz" (index a non-negative integer, the offsets
/// finite decimals), blank lines, and '#' comments (whole lines or the rest of a line). Lines
/// may come in any order; the result is sorted by index.
///   vertexCount  when >= 0, every index must be < vertexCount
/// Throws on a line with other than 4 fields, a bad or negative index, an index out of range, a
/// non-finite or malformed offset, or an index given twice.
MhTarget parseMhTarget(std::string_view text, const std::string& source, int vertexCount = -1);
MhTarget readMhTarget(const std::string& path, int vertexCount = -1);

// ---------------------------------------------------------------------------------------------
// base.obj

/// A face group of base.obj ("g NAME"); a name may appear on several `g` lines, one group.
struct MhGroup {
  std::string name;
  std::vector<int> faces;     ///< faces of the group, increasing
  std::vector<int> vertices;  ///< distinct vertices of those faces, increasing
};

/// MakeHuman's base mesh with what a plain OBJ reader drops: groups and UV corners.
struct MhBaseMesh {
  Points positions;  ///< #V by 3 ("v" lines), decimetres
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> uvs;  ///< #UV by 2 ("vt" lines)
  /// Faces as corner lists: face f has corners faceStart[f] .. faceStart[f+1] - 1 (3 or 4).
  std::vector<int> faceStart;     ///< #F + 1 offsets, faceStart[0] = 0
  std::vector<int> cornerVertex;  ///< per corner a vertex index in [0, #V)
  std::vector<int> cornerUv;      ///< per corner a UV index in [0, #UV), or -1 for "f v" corners
  std::vector<int> faceGroup;     ///< per face an index into groups, -1 before any `g` line
  std::vector<MhGroup> groups;    ///< in order of first appearance

  int faceCount() const { return static_cast<int>(faceStart.size()) - 1; }
  /// Index of the group called `name`, -1 if there is none.
  int groupIndex(std::string_view name) const;
};

/// Parses an OBJ file as MakeHuman writes it: "v x y z", "vt u v", "f" with 3 or 4 corners
/// "v" or "v/vt" (1-based, positive; the same form in every corner of a face), "g NAME", and the
/// ignored statements "s", "o", "usemtl", "mtllib", "vn"; '#' comments. A "v/vt/vn" or "v//vn"
/// corner keeps v and vt. Throws on any other keyword, a malformed or non-finite number, an index
/// out of range, zero or negative, a face with other than 3 or 4 corners or a repeated vertex.
MhBaseMesh parseMhBaseMesh(std::string_view text, const std::string& source);
MhBaseMesh readMhBaseMesh(const std::string& path);

// ---------------------------------------------------------------------------------------------
// .mhclo (proxies, clothes and eyes fitted to the base mesh)

/// One vertex of a fitted mesh: a blend of three base.obj vertices plus a scaled offset.
struct MhClothesVertex {
  std::array<int, 3> ref{};          ///< base.obj vertex indices
  std::array<double, 3> weight{};    ///< blend weights of ref (as in the file; a single-index
                                     ///< line gives weights 1, 0, 0)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< in units of the axis scales below
};

/// An axis scale "x_scale A B SIZE": the offset's component on that axis is multiplied by
/// |base[A] - base[B]| (on that axis) / SIZE, so the fitted mesh follows the body's size.
struct MhClothesScale {
  int a = -1, b = -1;  ///< base.obj vertex indices; a < 0 when the file gives none (scale 1)
  double size = 1.0;   ///< > 0, decimetres
};

/// A MakeHuman .mhclo file: the mesh it fits (obj_file) and how each of its vertices follows
/// the base mesh.
struct MhClothes {
  std::string name, uuid, objFile, material;  ///< as in the file; objFile relative to it
  std::array<MhClothesScale, 3> scale;        ///< x_scale, y_scale, z_scale
  std::vector<MhClothesVertex> vertices;      ///< one per vertex of objFile, in its order
  std::vector<int> deleteVertices;            ///< base.obj vertices it hides ("delete_verts")
  /// Other "key value" header lines (tag, z_depth, basemesh, ...), in file order.
  std::vector<std::pair<std::string, std::string>> other;
};

/// Parses a .mhclo: header lines "key value ..." ('#' comments), then "verts N" followed by one
/// line per vertex, either "i" (the vertex sits on base.obj vertex i) or "i j k wi wj wk dx dy
/// dz", then optionally "delete_verts" followed by vertex indices and ranges "a - b".
///   vertexCount  when >= 0, every base.obj index must be < vertexCount
/// Throws on a vertex line with other than 1 or 9 fields, a bad, negative or out-of-range index,
/// a non-finite or malformed number, a scale line other than "A B SIZE" with SIZE > 0, a header
/// key given twice, no "verts" section, or no obj_file.
MhClothes parseMhClothes(std::string_view text, const std::string& source, int vertexCount = -1);
MhClothes readMhClothes(const std::string& path, int vertexCount = -1);

/// The fitted positions (decimetres, #vertices by 3) of `clothes` on base.obj positions `base`
/// (#V by 3, decimetres; every index of the file must be < #V): sum_k weight_k base[ref_k] +
/// (sx, sy, sz) * offset. Throws Error naming `source` (the .mhclo) if an index is outside
/// `base` or a scale is degenerate (its two vertices coincide on its axis).
Points fitMhClothes(const MhClothes& clothes, const Points& base, const std::string& source);

// ---------------------------------------------------------------------------------------------
// .mhskel

struct MhBone {
  std::string name;
  std::string head, tail;      ///< joint names (MhSkeleton::joints)
  std::string parent;          ///< parent bone's name, empty for a root
  int parentIndex = -1;        ///< index into MhSkeleton::bones, -1 for a root
  std::string rotationPlane;   ///< a plane name (MhSkeleton::planes)
  std::string reference;       ///< as in the file; empty for null
};

struct MhSkeleton {
  std::string name;
  int version = 0;
  std::vector<MhBone> bones;  ///< in file order (parents may come after their children)
  /// Joint name to base.obj vertex indices (non-empty): the joint is their mean.
  std::map<std::string, std::vector<int>> joints;
  /// Plane name to three joint names.
  std::map<std::string, std::array<std::string, 3>> planes;
  std::string weightsFile;  ///< "weights_file", may be empty

  /// Index of the bone called `name`, -1 if there is none.
  int boneIndex(std::string_view boneName) const;
  /// The mean of joint `name`'s vertices in `V` (#V by 3). Throws if the joint is unknown or an
  /// index is outside V.
  Eigen::Vector3d jointPosition(const std::string& jointName, const Points& V) const;
};

/// Parses a .mhskel (JSON object: "bones": {name: {head, tail, parent, rotation_plane,
/// reference}}, "joints": {name: [vertex, ...]}, "planes": {name: [joint, joint, joint]}, and
/// optional "name", "version", "weights_file", ...). Checks: no duplicate keys, the types of
/// every field, parents exist and form no cycle, at least one root, head / tail / plane joints
/// exist, plane names exist, joint lists are non-empty non-negative integers, and < vertexCount
/// when that is >= 0.
MhSkeleton parseMhSkeleton(std::string_view text, const std::string& source, int vertexCount = -1);
MhSkeleton readMhSkeleton(const std::string& path, int vertexCount = -1);

// ---------------------------------------------------------------------------------------------
// .mhw

struct MhWeights {
  std::string name;
  /// Bone name to (vertex, weight) pairs, vertices distinct per bone, weights finite and >= 0.
  std::map<std::string, std::vector<std::pair<int, float>>> bones;
};

/// Parses a .mhw (JSON object with "weights": {bone: [[vertex, weight], ...]} and optional
/// metadata). Checks: no duplicate keys, types, finite non-negative weights, non-negative
/// vertices (< vertexCount when that is >= 0), no vertex twice for one bone.
MhWeights parseMhWeights(std::string_view text, const std::string& source, int vertexCount = -1);
MhWeights readMhWeights(const std::string& path, int vertexCount = -1);

/// Dense per-vertex skin influences.
struct MhInfluences {
  int perVertex = 0;          ///< k: slots per vertex
  std::vector<int> bone;      ///< #V * k bone indices (into the boneNames given), -1 when unused
  std::vector<float> weight;  ///< #V * k weights, each vertex's summing to 1 (0 if unweighted)
};

/// The `maxInfluences` largest weights of each vertex (ties: lower bone index first), sorted by
/// weight descending and normalised to sum 1; a vertex no bone weights gets no influence.
///   boneNames      the skeleton's bones; every bone of `weights` must be among them
///   vertexCount    #V; every weighted vertex must be < #V
///   maxInfluences  k >= 1
MhInfluences denseInfluences(const MhWeights& weights, const std::vector<std::string>& boneNames,
                             int vertexCount, int maxInfluences);

// ---------------------------------------------------------------------------------------------
// modeling_modifiers.json

struct MhModifier {
  std::string target;         ///< target base name ("head-age"), empty for a macro modifier
  std::string minWord;        ///< "decr", ... ; empty for a one-sided modifier
  std::string maxWord;        ///< "incr", ... ; empty with minWord
  std::string macroVariable;  ///< "Gender", "Age", ... for a macro modifier, else empty
  std::string modifierType;   ///< "modifierType" ("EthnicModifier"), usually empty
};

struct MhModifierGroup {
  std::string name;
  std::vector<MhModifier> modifiers;
};

struct MhModifiers {
  std::vector<MhModifierGroup> groups;
  /// Names of the macro variables in file order ("Gender", "Age", "African", ...).
  std::vector<std::string> macroVariables() const;
  /// Relative target paths the non-macro modifiers name, MakeHuman's way: "GROUP/TARGET-MIN"
  /// and "GROUP/TARGET-MAX" for a two-sided modifier, "GROUP/TARGET" for a one-sided one.
  std::vector<std::string> targetPaths() const;
};

/// Parses modeling_modifiers.json: an array of {"group": name, "modifiers": [{"target": t,
/// "min": w, "max": w} or {"target": t} or {"macrovar": v, "modifierType": m}]}. Checks: no
/// duplicate keys, no unknown keys, types, a modifier has a target or a macrovar but not both,
/// min and max come together.
MhModifiers parseMhModifiers(std::string_view text, const std::string& source);
MhModifiers readMhModifiers(const std::string& path);

// ---------------------------------------------------------------------------------------------
// BVH and units

/// MakeHuman's BVH (Z up, decimetres, as poses/*.bvh and poseunits/*.bvh) in the template's
/// axes and units: Y up, metres. The axis change is the rotation C = Rx(-90 deg),
/// (x, y, z) -> (x, z, -y); offsets, end sites and position channels become 0.1 x C p, and each
/// rotation channel is relabelled so that C R C^T is what the columns now say (Yrotation a
/// becomes Zrotation -a, Zrotation a becomes Yrotation a). Forward kinematics of the result is
/// C (0.1 x) applied to that of `motion` (no translation: the template offset is not added).
BvhMotion mhBvhToYUpMetres(const BvhMotion& motion);

/// 0.1 x V + (0, kMhTemplateOffsetY_m, 0): MakeHuman decimetres to the template's metres.
///   V  #V by 3 positions in decimetres (base.obj's frame)
Points mhToTemplateMetres(const Points& V);

// ---------------------------------------------------------------------------------------------
// Macro model

/// MakeHuman's macro parameters, each in [0, 1] (the default human is all 0.5 and 1/3 each).
struct MhMacroParameters {
  double gender = 0.5;  ///< 0 female, 1 male
  double age = 0.5;     ///< 0 = 1 year, 0.1875 = 10, 0.5 = 25, 1 = 90 (mhAgeYears)
  double muscle = 0.5;  ///< 0 min, 0.5 average, 1 max
  double weight = 0.5;  ///< 0 min, 0.5 average, 1 max
  double african = 1.0 / 3, asian = 1.0 / 3, caucasian = 1.0 / 3;  ///< shares, normalised
  /// MakeHuman's height modifier: 0 min, 0.5 the macro body's own height, 1 max.
  double height = 0.5;
};

/// Age in years of an age parameter in [0, 1] (piecewise linear through the breakpoints).
double mhAgeYears(double age);
/// The age parameter of `years` in [1, 90]; the inverse of mhAgeYears.
double mhAgeFromYears(double years);

/// The macro targets' blend weights, as MakeHuman computes them: hat functions over each
/// variable's breakpoints; "macrodetails/universal-G-A-Mmuscle-Wweight" weighted by the product
/// of the gender, age, muscle and weight weights; "macrodetails/ETH-G-A" by the normalised
/// ethnic share x gender x age weight; "macrodetails/height/G-A-Mmuscle-Wweight-{min,max}height"
/// by the product of the gender, age, muscle and weight weights and max(0, 1 - 2 height)
/// (min) or max(0, 2 height - 1) (max). Keys are target paths relative to targets/ without
/// ".target"; only non-zero weights are listed. Throws if a parameter is outside [0, 1] or not
/// finite, or the ethnic shares sum to 0.
std::map<std::string, double> mhMacroTargetWeights(const MhMacroParameters& parameters);

/// base + sum_t weight_t x target_t: `base` #V by 3 (decimetres), `targets` by name, `weights`
/// by name (e.g. from mhMacroTargetWeights). Throws if a weighted target is missing from
/// `targets` or holds an index >= #V.
Points applyMhTargets(const Points& base, const std::map<std::string, MhTarget>& targets,
                      const std::map<std::string, double>& weights);

}  // namespace panoman
