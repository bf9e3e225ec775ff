#pragma once
// An expression rig of local deformers on the face: the stand-in for FaceWarehouse, from which
// the paper takes its facial-expression training subset H_F. Each expression is a smooth field
// defined relative to the face landmarks, so the rig follows any identity that shares the
// template's topology: build it once per rest shape, then pose that rest shape with weights.
//
// Applying weights w (one per expression) to a rest shape runs three stages, in this order:
//   1. displacements: rest + sum_k w_k D_k, where D_k is a displacement field (m at weight 1);
//   2. eyelids: each vertex near an eye turns about the horizontal axis through that eye
//      socket's centre by sum_k w_k A_k (rad), so the lids slide over the socket sphere; then no
//      vertex that was on or outside the socket sphere at rest may end up inside it (it is pushed
//      back onto the sphere along the radius);
//   3. jaw: each vertex turns about the jaw hinge axis (through both jaw joints) by
//      J(v) * sum_k w_k a_k, where J in [0, 1] is the jaw weight (1 on the chin and lower lip,
//      0 on the upper lip and upper face, smooth between) and a_k the expression's jaw angle.
// So expressions add as displacements on the closed-mouth face, and the jaw opens last, carrying
// the lower lip and chin with whatever stage 1 did to them. All-zero weights return the rest
// shape bit for bit. Magnitudes are fractions of the distance between the two eye socket centres
// (FaceRig::scale_m), so a uniformly scaled head gets uniformly scaled displacements.

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/rig/face_landmarks.h"

namespace panoman {

/// Names of the expressions, in the order of the weight vector (43 of them). _L / _R is the
/// character's left / right; jaw_left, mouth_left move towards the character's left (+x).
const std::vector<std::string>& expressionNames();

/// Index of the expression called `name` in expressionNames(); throws Error if there is none.
int expressionIndex(std::string_view name);

/// Index of the mirror image of expression k (smile_L <-> smile_R, jaw_left <-> jaw_right);
/// k itself for symmetric expressions (jaw_open, pucker, ...).
int mirrorExpression(int k);

/// The socket of one eye: the sphere fitted to the cavity behind the eyelid rim.
struct EyeSocket {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< m
  double radius_m = 0;
  std::vector<int> vertices;  ///< vertices that stage 2 may turn about this eye
  std::vector<int> guarded;   ///< vertices kept on or outside the sphere (within 1.6 radii)
  Eigen::VectorXd minRadius;  ///< per guarded vertex: min(rest distance to centre, radius) (m)
};

/// One expression's fields at weight 1.
struct ExpressionFields {
  std::vector<int> vertices;  ///< vertices with a nonzero displacement
  Points displacement;        ///< one row per entry of `vertices` (m)
  /// Per eye (0 = left, 1 = right): turning angle (rad) of each of EyeSocket::vertices, positive
  /// turning the front of the eye downwards; empty if the expression does not move that lid.
  std::array<Eigen::VectorXd, 2> lidAngle;
  double jawAngle_rad = 0;  ///< stage 3 angle; positive opens the mouth
};

/// The rig of one rest shape. Built by buildFaceRig; read by applyExpressions.
struct FaceRig {
  int numVertices = 0;
  double scale_m = 0;  ///< distance between the two eye socket centres (m); unit of magnitudes
  /// The face frame: x from the right to the left socket centre, y up (towards the nasion from
  /// the chin, made orthogonal to x), z = x cross y (forwards).
  Eigen::Vector3d axisX, axisY, axisZ;
  std::vector<char> head;         ///< #V flags: 1 where the rig may move a vertex, 0 elsewhere
  std::vector<int> mouthBag;      ///< vertices behind the lip loop (the mouth bag)
  std::array<EyeSocket, 2> eyes;  ///< 0 = left, 1 = right
  Eigen::Vector3d jawHinge;       ///< a point on the hinge axis, between the two jaw joints (m)
  Eigen::Vector3d jawAxis;        ///< unit hinge direction, from the right to the left jaw joint
  std::vector<int> jawVertices;   ///< vertices with J > 0
  Eigen::VectorXd jawWeight;      ///< J per entry of jawVertices, in (0, 1]
  std::vector<ExpressionFields> expressions;  ///< one per expressionNames()
};

/// Builds the rig on one rest shape.
///   rest       #V by 3 rest positions (m) on the template's topology: the template itself or
///              any identity of it (scaled, reshaped), character facing +z, Y up
///   F          #F by 3 template triangles
///   landmarks  vertex indices from computeFaceLandmarks on the template (or readFaceLandmarks
///              of assets/face_landmarks.json); their positions are read from `rest`
/// Throws Error if the sizes do not match or a landmark or loop index is outside the mesh.
FaceRig buildFaceRig(const Points& rest, const Triangles& F, const FaceLandmarks& landmarks);

/// Poses `rest` (the shape the rig was built on) with one weight per expression (typically in
/// [0, 1]; negative or larger weights extrapolate) by the three stages described above.
///   returns #V by 3 positions. Throws Error if rest has another vertex count than the rig or the
///   weights are not one per expression.
Points applyExpressions(const FaceRig& rig, const Points& rest, const std::vector<double>& weights);

}  // namespace panoman
