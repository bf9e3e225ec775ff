#pragma once
// The eyeballs and the rest of what every export of the template body adds (issue 17, item 5):
// MakeHuman's UV layout, the skin material (GlbOptions' default) and the eyeballs of
// assets/makehuman/eyes/, placed rigidly at the eye joints.
//
// The eyes' .mhclo binds them to base.obj's eye helpers, which g does not produce. So each
// eyeball is fitted once, at rest: the .mhclo fit on base.obj, moved so that its centre is the
// rest eye joint. A posed (or fitted, or reshaped) body then carries it rigidly: rotated by the
// head's rotation, the best rigid fit (Kabsch) of the body vertices within kEyeHeadRadius_m of
// the eyes from rest to pose, and translated with its eye joint (and scaled with the flesh
// around them). A static export writes the placed vertices (eyePart); an animation writes each
// eyeball once in its own node's frame (eyeNodes) and keys that similarity per frame (issue 20).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/uv_seams.h"
#include "core/io/gltf_io.h"
#include "core/io/makehuman_body.h"

namespace panoman {

/// Radius (m) around each rest eye joint of the body vertices whose rigid motion turns the eyes.
inline constexpr double kEyeHeadRadius_m = 0.05;

/// Both eyeballs, fitted at rest.
struct EyeRig {
  MhFittedMesh rest;                         ///< both eyes at rest (template metres)
  std::vector<int> side;                     ///< #E: 0 the left eye (+x), 1 the right
  std::array<Eigen::Vector3d, 2> restJoint;  ///< eye_l, eye_r of the rest body
  std::vector<int> headVertices;             ///< body vertices for the head's rotation
  Points headRest;                           ///< their rest positions
};

/// Fits `eyes` (both eyeballs, e.g. loadMhFittedMesh of eyes/high-poly/high-poly.mhclo) to a
/// rest body: each eyeball (its vertices on one side of x = 0) is moved so that the centre of its
/// bounding box is that side's rest eye joint.
///   restBody  #V by 3 rest positions;  eyeL, eyeR  its eye joints (m)
/// Throws Error if an eye has no vertices.
EyeRig makeEyeRig(const MhFittedMesh& eyes, const Points& restBody, const Eigen::Vector3d& eyeL,
                  const Eigen::Vector3d& eyeR);

/// Where a body puts its eyes: vertex x of eyeball s (rig.side) goes to
/// scale * rotation * (x - rig.restJoint[s]) + centre[s], one similarity per eye sharing its
/// rotation and scale.
struct EyePlacement {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< the head's, rest to pose
  double scale = 1;  ///< of the flesh around the eyes (1 for a pose of the rest body)
  std::array<Eigen::Vector3d, 2> centre{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

/// The placement of the eyes of a body with the rest body's vertex order: the head's rotation
/// (the best rigid fit of rig.headVertices, rest to `body`), the scale of that flesh (the ratio of
/// its rms distances from its centroid: a smaller head, smaller eyes) and the eye joints.
///   body  #V by 3;  eyeL, eyeR  its eye joints (m)
EyePlacement eyePlacement(const EyeRig& rig, const Points& body, const Eigen::Vector3d& eyeL,
                          const Eigen::Vector3d& eyeR);

/// The eyes at `at`: #E by 3 positions, rig.rest moved as EyePlacement says.
Points placeEyes(const EyeRig& rig, const EyePlacement& at);

/// placeEyes(rig, eyePlacement(rig, body, eyeL, eyeR)).
Points placeEyes(const EyeRig& rig, const Points& body, const Eigen::Vector3d& eyeL,
                 const Eigen::Vector3d& eyeR);

/// What every export of the template body adds.
struct BodyDressing {
  UvCorners uv;  ///< MakeHuman's layout on the body's triangles
  EyeRig eyes;
  std::string eyeTexturePng;                 ///< eyes/materials/brown_eye.png, as bytes
  Eigen::SparseMatrix<double> eyeRegressor;  ///< 2 by #V: the rows of eye_l and eye_r
};

/// The dressing for bodies with triangles F, from `assetsDir` (assets/: makehuman/3dobjs/base.obj
/// makehuman/eyes/high-poly/high-poly.mhclo and makehuman/eyes/materials/brown_eye.png), or nothing
/// when F is not the template's (another vertex count, e.g. a small test model): those are exported
/// plain.
///   restBody   #V by 3 rest positions (the model's mean shape or the template)
///   regressor  #J by #V joint regressor;  jointNames  #J names, with eye_l and eye_r
/// Throws Error naming the file when the template's assets are missing or damaged.
std::optional<BodyDressing> loadBodyDressing(const std::string& assetsDir, const Triangles& F,
                                             const Points& restBody,
                                             const Eigen::SparseMatrix<double>& regressor,
                                             const std::vector<std::string>& jointNames);

/// The eyes of `body` (#V by 3, the dressing's vertex order): #E by 3, triangles
/// dressing.eyes.rest.F.
Points eyesOf(const BodyDressing& dressing, const Points& body);

/// The placement of the eyes of `body` (#V by 3, the dressing's vertex order), at the eye joints
/// of dressing.eyeRegressor.
EyePlacement eyePlacementOf(const BodyDressing& dressing, const Points& body);

/// The eyes as two parts "eye_l" and "eye_r" (eyePart's material and UVs), each eyeball in the
/// frame of its own node: its vertices are rig.rest's minus its rest eye joint, its node's
/// transform is `at`'s similarity for that eye (translation centre[s], rotation, scale), and it is
/// a child of the body node. A client that applies the node transforms sees placeEyes(at); an
/// animation moves the eyes by keying the two nodes (core/solve/animation.h).
/// Throws Error if a triangle of the eye mesh joins the two eyeballs.
std::array<GlbPart, 2> eyeNodes(const BodyDressing& dressing, const EyePlacement& at);

/// The eyes of `body` as a glTF part named "eyes".
GlbPart eyePart(const BodyDressing& dressing, const Points& body);

/// Writes a body by the extension of `path`: .glb through writeGlb with the UVs and the eyes
/// (`options` may hold morph targets), .obj with `vt` (writeObjWithUvs), .ply as writeMesh.
/// Without a dressing, as writeMesh (or writeGlb with `options`).
void writeBody(const std::string& path, const TriMesh& body, const BodyDressing* dressing,
               GlbOptions options = {});

}  // namespace panoman
