#pragma once
// The discrete-shell energy of paper §5.1 (Eq. 6-8, after Fröhlich & Botsch 2011) with the point
// constraints of §5.2 (Eq. 11; joint positions through the joint regressor), as a function of the
// vertices V for fixed targets:
//
//   E(V) = E_S + E_B + lambda E_C
//   E_S  = sum_e ((l_e(V) - l*_e) / l_rest_e)^2,           l*_e = l_rest_e (1 + RL_e)     (Eq. 7)
//   E_B  = sum_e w_e wrap(a_e(V) - a*_e)^2,                 a*_e = a_rest_e + RA_e         (Eq. 8)
//          w_e = l_rest_e^2 / A_e, A_e the rest area of the two triangles at e
//   E_C  = sum_k w_k |sum_i c_ki v_i - t_k|^2              (Eq. 11; a vertex handle has one c)
//
// l_rest, a_rest and A_e are measured on the rest shape B_S(alpha); RL, RA are the model's blend
// for (alpha, beta) (core/model/model.h). E is a sum of squares |r(V)|^2 with the residual vector
//   r = [ (l_e - l*_e) / l_rest_e                (#E, stretch)
//         sqrt(w_e) wrap(a_e - a*_e)             (#E, bend)
//         sqrt(lambda w_k) (sum_i c_ki v_i - t_k) (3 per constraint) ]
// whose Jacobian is analytic (core/geometry/rla.h's length and dihedral gradients). The
// Gauss-Newton matrix J^T J has a pattern fixed by the topology and the constraints' vertices, so
// it is assembled in place into that pattern and a sparse Cholesky factorisation can reuse its
// symbolic analysis across iterations and calls (core/solve/shell_solver.h).
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>
#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"

namespace panoman {

/// A point constraint: sum_i c_i v_i should be at `target`. A vertex handle is {{v, 1}}; a joint
/// is its regressor row.
struct PointConstraint {
  std::vector<std::pair<int, double>> coefficients;  ///< (vertex, c_i); vertices distinct
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  ///< m
  double weight = 1.0;                               ///< w_k >= 0
  std::string name;                                  ///< for reports ("vertex 12", "wrist_l")
};

/// The energy's three parts and their sum (unitless; E_C carries lambda).
struct ShellEnergyParts {
  double stretch = 0, bend = 0, constraint = 0;
  double total() const { return stretch + bend + constraint; }
};

class ShellEnergy {
 public:
  /// `topo` must outlive the energy; it must be closed (every edge has two faces) — throws Error
  /// otherwise. Targets start as the rest shape `rest` itself (RL = RA = 0).
  ShellEnergy(const Topology& topo, const Points& rest);

  /// Rest shape (measures l_rest, a_rest, A_e, w_e) and the targets' RL, RA (#E each, finite).
  /// Throws Error on wrong sizes, non-finite values or a degenerate rest triangle.
  void setTargets(const Points& rest, const Eigen::VectorXd& rl, const Eigen::VectorXd& ra);
  /// Only RL, RA (the rest shape stays); cheaper.
  void setTargets(const Eigen::VectorXd& rl, const Eigen::VectorXd& ra);

  /// Replaces the constraints and lambda (> 0). Rebuilds the pattern of J^T J only when the set
  /// of vertices coupled by constraints changes (patternVersion() then increases). Throws Error
  /// on a vertex out of range, a repeated vertex within one constraint, or a non-finite value.
  void setConstraints(std::vector<PointConstraint> constraints, double lambda);
  /// Moves constraint k's target (the pattern stays).
  void setConstraintTarget(int k, const Eigen::Vector3d& target);
  const std::vector<PointConstraint>& constraints() const { return constraints_; }
  double lambda() const { return lambda_; }

  /// Energy parts at V (#V by 3).
  ShellEnergyParts energy(const Points& V) const;
  /// Residual vector r (2 #E + 3 #constraints) at V; energy = r.squaredNorm().
  Eigen::VectorXd residuals(const Points& V) const;
  /// Jacobian dr/dx, x = V flattened (x0, y0, z0, x1, ...): (2 #E + 3 #C) by 3 #V.
  Eigen::SparseMatrix<double, Eigen::RowMajor> jacobian(const Points& V) const;
  /// Gauss-Newton normal equations at V: H = J^T J (full symmetric, 3 #V square, in the fixed
  /// pattern of pattern()) and g = J^T r (3 #V). Also returns the energy parts at V.
  ShellEnergyParts normalEquations(const Points& V, Eigen::SparseMatrix<double>& H,
                                   Eigen::VectorXd& g) const;
  /// Energy parts at V and g = J^T r (3 #V, half the gradient of E, as normalEquations gives it)
  /// without forming J or J^T J: for first-order and quasi-Newton solvers
  /// (core/solve/drag_session.h). `angleErrors`, when given, receives wrap(a_e(V) - a*_e) per edge
  /// (#E, rad).
  ShellEnergyParts gradient(const Points& V, Eigen::VectorXd& g,
                            Eigen::VectorXd* angleErrors = nullptr) const;
  /// The pattern of H (values zero).
  const Eigen::SparseMatrix<double>& pattern() const { return pattern_; }
  int patternVersion() const { return patternVersion_; }

  /// Per-edge constants of the current rest shape and targets.
  const Eigen::VectorXd& restLengths() const { return restLength_; }
  const Eigen::VectorXd& restAngles() const { return restAngle_; }
  const Eigen::VectorXd& bendWeights() const { return bendWeight_; }  ///< w_e
  const Eigen::VectorXd& targetLengths() const { return targetLength_; }
  const Eigen::VectorXd& targetAngles() const { return targetAngle_; }
  const Topology& topology() const { return topo_; }

 private:
  void buildPattern();
  void buildConstraintBlocks();
  const Topology& topo_;
  Eigen::VectorXd restLength_, restAngle_, bendWeight_, sqrtBend_, targetLength_, targetAngle_;
  std::vector<PointConstraint> constraints_;
  double lambda_ = 1.0;
  std::vector<std::vector<int>> constraintVertices_;  ///< sorted, per constraint (pattern key)
  Eigen::SparseMatrix<double> pattern_;
  int patternVersion_ = 0;
  /// Block CSC of the vertex-level pattern: for block column b, its block rows are
  /// blockRows_[blockStart_[b] .. blockStart_[b+1]).
  std::vector<int> blockStart_, blockRows_;
  /// Offset in H's value array of entry (3a, 3b) for the k-th block pair of edge e's stencil
  /// (4 x 4 pairs, row-major, vertices edges(e,0), edges(e,1), opposite(e,0), opposite(e,1)).
  std::vector<std::int64_t> edgeBlocks_;
  std::vector<std::vector<std::int64_t>> constraintBlocks_;  ///< same, per constraint
  std::int64_t blockOffset(int a, int b) const;
};

}  // namespace panoman
