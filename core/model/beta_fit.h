#pragma once
// Fitting the model's motion weights beta to RL / RA vectors (paper Eq. 3 read backwards): what
// evaluation, the MLP training and the solver's initialisation use to express a pose in the
// components.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/QR>
#include <Eigen/SparseCore>

#include "core/base/solver_choice.h"
#include "core/model/model.h"

namespace panoman {

/// Huber thresholds of the robust fit: residuals beyond them count linearly, not squared. About
/// ten times the typical residual of a well-represented pose (relative length, radians).
inline constexpr double kHuberRl = 0.05;
inline constexpr double kHuberRa = 0.25;

/// Least-squares weights of RL or RA on all groups' components of one kind, factorised once.
/// fit() is const and may be called from several threads.
class BetaFitter {
 public:
  /// Stacks the components of every group of `kind`; `m` must outlive the fitter.
  BetaFitter(const PanoManModel& m, int kind);

  /// Writes the weights of x (#E) into p.beta[kind][*]. With `robust`, iteratively reweighted
  /// least squares with Huber weights (kHuberRl / kHuberRa): entries the components cannot
  /// represent (a crease folded by nearly pi in an extreme pose) do not pull the weights of the
  /// rest of the body. With Solver::Ceres the robust fit is Ceres' Levenberg-Marquardt from the
  /// least-squares weights, one residual x_e - (mean + M w)_e per edge under ceres::HuberLoss of
  /// the same threshold (the same objective; SPARSE_NORMAL_CHOLESKY); the plain fit does not
  /// depend on the solver.
  void fit(const Eigen::VectorXd& x, ModelParams& p, bool robust = false,
           Solver solver = Solver::Own) const;
  /// The robust objective sum_e huber(x_e - blend(p)_e) of the fit for p (Ceres' HuberLoss:
  /// r^2 within the threshold c, 2 c |r| - c^2 beyond): what both solvers minimise.
  double huberObjective(const Eigen::VectorXd& x, const ModelParams& p) const;

  /// sum_g mean_g + M_g p.beta[kind][g] (#E): what the components give for p.
  Eigen::VectorXd blend(const ModelParams& p) const;

 private:
  Eigen::VectorXd ceresRobust(const Eigen::VectorXd& y, Eigen::VectorXd w) const;
  using RowMajor = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  const PanoManModel& model_;
  int kind_;
  Eigen::VectorXd mean_;
  Eigen::SparseMatrix<double> all_;  ///< #E by sum_g K_g
  RowMajor rows_;                    ///< the same, by rows
  Eigen::MatrixXd cc_;               ///< all_^T all_
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> solver_;
};

/// Least-squares beta of RL / RA vectors on all groups' components of each kind at once; with
/// `robust`, iteratively reweighted with Huber weights (BetaFitter::fit). alpha is zero.
/// Throws Error if rl or ra do not have #E entries.
ModelParams fitBeta(const PanoManModel& model, const Eigen::VectorXd& rl, const Eigen::VectorXd& ra,
                    bool robust = false, Solver solver = Solver::Own);

}  // namespace panoman
