#pragma once
// Skinning of the template, used to synthesise training poses (not the PanoMan model itself):
// bone-heat weights (Baran & Popovic 2007) computed from the mesh, and dual-quaternion skinning
// with twist distributed along the upper arm, forearm and thigh, so a twisted limb keeps its
// cross-sections instead of collapsing (no candy wrapper).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// A skeleton as posing needs it: joint positions of one rest shape and the tree.
struct Joints {
  std::vector<std::string> names;  ///< #J names
  std::vector<int> parents;        ///< #J parents, parents[j] < j, -1 for the root
  Points rest;                     ///< #J by 3 rest positions (m)
};

struct BoneHeatOptions {
  /// Per joint: whether it gets skin weights (false for joints moved by other means, e.g. jaw and
  /// eyes, whose region the face rig deforms). Empty: every joint.
  std::vector<bool> skinned;
  /// Per joint: end point of the bone of a joint without skinned children (fingertip, top of the
  /// head, toe tip); NaN rows where there is none. Empty: leaves get no bone of their own.
  Points tips;
  /// Extra bones (joint, end point), e.g. from the head into the face so the face follows the
  /// head rather than the neck.
  std::vector<std::pair<int, Eigen::Vector3d>> extraBones;
  int maxInfluences = 12;   ///< weights kept per vertex (largest first)
  double minWeight = 1e-2;  ///< soft threshold subtracted from every weight before renormalising
  double heat = 1.0;        ///< Baran & Popovic's c in H = c / d^2
  /// Diffusion length (m) of a final implicit smoothing (M + s^2 K) W' = M W of the weights, which
  /// removes jumps across small features (nipples, ears, knuckles) where the nearest visible bone
  /// changes from one vertex to the next. 0 disables it.
  double smoothing_m = 0.015;
};

/// Bone-heat skinning weights: for each bone b, solve (K + M H) w_b = M H p_b on the mesh, K the
/// cotangent stiffness matrix, M the lumped mass matrix, H = c / d^2 with d the distance from a
/// vertex to its nearest bone visible from it (the segment between them stays inside the mesh),
/// p_b = 1 where b is that bone. A joint's bones are the segments to its children (and to its
/// tip). Weights are non-negative, at most maxInfluences per vertex, and sum to 1.
///   V  #V by 3 rest positions of a closed mesh;  F  #F by 3 triangles
///   returns #V by #J weights (row-major sparse)
Eigen::SparseMatrix<double, Eigen::RowMajor> computeBoneHeatWeights(const Points& V,
                                                                    const Triangles& F,
                                                                    const Joints& joints,
                                                                    const BoneHeatOptions& options);

/// Everything posing needs, for one rest shape.
struct SkinningRig {
  Joints joints;
  Eigen::SparseMatrix<double, Eigen::RowMajor> weights;  ///< #V by #J, rows sum to 1
  /// Per joint: the child whose direction is the twist axis, or -1. A joint's local rotation is
  /// split into swing and twist about that axis; the twist reaches a vertex in proportion to
  /// twistFraction, from 0 at the joint to 1 at the child, so it spreads along the bone.
  std::vector<int> twistChild;
  Eigen::SparseMatrix<double, Eigen::RowMajor>
      twistFraction;  ///< #V by #J, same pattern as weights
};

/// Sets twistChild for the named joints (each twisted along its first child) and computes the
/// fractions from the rest positions. Unknown names are ignored.
void setTwistJoints(SkinningRig& rig, const Points& restV, const std::vector<std::string>& names);

/// Rest-relative local rotation of every joint (identity = rest) and the root's translation.
struct SkeletonPose {
  std::vector<Eigen::Matrix3d> local;  ///< #J rotations, in the rest-pose world axes
  Eigen::Vector3d rootTranslation = Eigen::Vector3d::Zero();  ///< m
};

/// Global rotation and translation of every joint: x' = R x + t maps the rest pose.
void skeletonTransforms(const Joints& joints, const SkeletonPose& pose,
                        std::vector<Eigen::Matrix3d>& R, std::vector<Eigen::Vector3d>& t);

/// Posed joint positions, #J by 3.
Points posedJoints(const Joints& joints, const SkeletonPose& pose);

/// Plain linear blend skinning, v' = sum_j w_j (R_j v + t_j), with the rig's weights and no twist
/// distribution: the baseline whose twisted joints collapse (the candy wrapper).
///   restV  #V by 3 rest positions of the rig's rest shape;  returns #V by 3 posed positions.
Points linearBlendSkin(const SkinningRig& rig, const Points& restV, const SkeletonPose& pose);

/// Dual-quaternion skinning with twist distribution.
///   restV  #V by 3 rest positions of the rig's rest shape;  returns #V by 3 posed positions.
Points skinMesh(const SkinningRig& rig, const Points& restV, const SkeletonPose& pose);

}  // namespace panoman
