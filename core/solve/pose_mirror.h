#pragma once
// Mirroring a pose left <-> right.
//
// A pose made with joints is mirrored in theta: each joint takes its partner's rotation
// reflected through x = 0 (mirrorSkeletonPose, core/rig/joint_angles.h), and the mirrored
// rotations are posed again (core/solve/joint_pose.h); twice gives the same rotations back.
//
// A pose that is only beta (sliders, handles, fits) is mirrored in the components: the template
// is mirror-symmetric (mirrorMap, core/rig/skeleton.h), so reflecting a mesh permutes its edges,
// and its RL / RA (Eq. 1) are the original's permuted: x' = P x (RA keeps its sign: a ridge stays
// a ridge). The components are not paired left / right, so P maps their blend x = m + C beta
// (Eq. 3, per kind) out of their span; the least-squares beta of P x is A beta + a with
// A = C^+ P C, a = C^+ (P m - m). A is an involution only when the span is mirror-symmetric, so
// mirroring by A twice would drift (the lost attempt of issue 19 measured 1.59 mm after a mesh
// mirror and a robust fit twice). Instead the mirror uses H = sign(A) = A (A^2)^(-1/2), the
// involution nearest to A (Higham's matrix sign function, by scaled Newton iteration), and
// b = (I - H) a / 2, so beta' = H beta + b satisfies H b = -b and mirroring twice is the identity
// up to rounding, for every beta.

#include <Eigen/Core>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/model/model.h"

namespace panoman {

/// Per edge: the edge joining the mirror partners of its vertices.
///   vertexMirror  #V partners (mirrorMap), an involution
/// Throws Error if a mirrored vertex pair is not an edge (the mesh is not mirror-symmetric).
std::vector<int> mirrorEdgeMap(const Topology& topo, const std::vector<int>& vertexMirror);

/// The mesh reflected through x = 0 with the template's vertex order: V'(i) = M V(m(i)),
/// M = diag(-1, 1, 1).
Points mirrorMesh(const Points& V, const std::vector<int>& vertexMirror);

/// The beta mirror of a model (header). Construct once per model (a few dense K by K solves).
class BetaMirror {
 public:
  /// `vertexMirror`: mirrorMap of the template (the model's vertex order).
  BetaMirror(const PanoManModel& model, const std::vector<int>& vertexMirror);

  /// beta mirrored (alpha kept: the shape space is nearly symmetric and the identity stays).
  ModelParams mirror(const ModelParams& p) const;
  /// max |H^2 - I| over both kinds: how exactly mirroring twice returns (rounding only).
  double involutionError() const { return involutionError_; }
  /// Relative residual |P C - C A| / |C| of the least-squares map: how far the components' span
  /// is from mirror-symmetric (0 for a symmetric span).
  double spanAsymmetry() const { return spanAsymmetry_; }

 private:
  const PanoManModel& model_;
  Eigen::MatrixXd H_[kModelKinds];
  Eigen::VectorXd b_[kModelKinds];
  double involutionError_ = 0, spanAsymmetry_ = 0;
};

}  // namespace panoman
