#pragma once
// As-rigid-as-possible deformation (Sorkine & Alexa 2007) of a guidance mesh onto point
// constraints: the fit's way of making large rotations, which a Gauss-Newton step on the shell
// energy (a linearisation in the positions) makes only in many small steps.
//
//   E(V) = sum_i sum_{j in N(i)} w_ij |(v_i - v_j) - R_i (g_i - g_j)|^2 + lambda E_C(V)
//
// G is the guidance mesh (the model's g(alpha, beta): its edge lengths and dihedral angles are
// the shell energy's targets, so a V close to a rotated G in every one-ring is close to the
// targets), E_C the point constraints of core/solve/shell_energy.h. Local step: the rotation R_i of
// each one-ring (polar part of its covariance); global step: one sparse solve with a matrix that
// depends only on the weights and the constraints' vertices, factorised once per constraint set
// and reused across iterations, guidance meshes and calls. The weights w_ij are the cotangent
// weights of a fixed reference shape (clamped positive), so the matrix does not change with G.
#include <Eigen/Core>
#include <memory>
#include <vector>
#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/solve/shell_energy.h"

namespace panoman {

class ArapDeformer {
 public:
  /// `topo` must outlive the deformer; `reference` (#V by 3) gives the cotangent weights.
  ArapDeformer(const Topology& topo, const Points& reference, int threads = 2);
  ~ArapDeformer();
  ArapDeformer(ArapDeformer&&) noexcept;
  ArapDeformer& operator=(ArapDeformer&&) noexcept;
  /// Constraints as in ShellEnergy (validated the same way); refactorises only when their
  /// vertices, coefficients, weights or lambda change.
  void setConstraints(const std::vector<PointConstraint>& constraints, double lambda);
  /// Moves constraint k's target (no refactorisation).
  void setConstraintTarget(int k, const Eigen::Vector3d& target);
  /// `iterations` local/global steps from V towards the ARAP deformation of `guidance` (#V by 3)
  /// meeting the constraints. V is updated in place; returns the energy after the last step.
  double solve(const Points& guidance, Points& V, int iterations);
  int factorizations() const;
  /// Forgets the rotations kept from the last solve (the local step's warm start), so that the
  /// next solve depends only on its arguments.
  void resetRotations();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoman
