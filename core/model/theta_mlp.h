#pragma once
// The second MLP of the paper (Fig. 9): the posing parameters theta (joint rotations and facial
// expression weights) and the shape alpha -> the component weights beta of every group. A fit
// starts from it: theta of a skeleton pose gives a first beta, which the solver then refines.
//
//   x  = concat(alpha (10), theta without the root's 3 entries (3 (#J - 1)), expressions (#X))
//   x^ = (x - inputOffset) ./ inputScale                                   (D = 10 + 3 (#J-1) + #X)
//   h1 = max(0, w1 x^ + b1)                                                (H1; 400 in the paper)
//   h2 = max(0, w2 h1 + b2)                                                (H2; 600)
//   y  = w3 h2 + b3          (sum of K_g over both kinds and all groups, in the order rl_body,
//                             rl_face, rl_hand, ra_body, ra_face, ra_hand)
//
// The root joint (the pelvis, joint 0) is left out: RL and RA do not change under a global
// rotation. theta is laid out as a row of the dataset's theta.npy (core/data/synth.h): the
// axis-angle (rad, rest-relative, rest-world axes) of each of the #J joints, then the #X expression
// weights. The network is not clamped: inputs far outside the training range extrapolate linearly.

#include <Eigen/Core>

namespace panoman {

/// Weights of the theta -> beta MLP (in double, stored as float32). Empty (no hidden units):
/// the model has none.
struct ThetaMlp {
  int expressions = 0;          ///< #X, expression weights at the end of theta
  Eigen::VectorXd inputOffset;  ///< D
  Eigen::VectorXd inputScale;   ///< D, all > 0
  Eigen::MatrixXd w1;           ///< H1 by D
  Eigen::VectorXd b1;           ///< H1
  Eigen::MatrixXd w2;           ///< H2 by H1
  Eigen::VectorXd b2;           ///< H2
  Eigen::MatrixXd w3;           ///< sum K_g by H2
  Eigen::VectorXd b3;           ///< sum K_g
  bool empty() const { return w1.rows() == 0; }
  int numInputs() const { return static_cast<int>(w1.cols()); }
  int numOutputs() const { return static_cast<int>(w3.rows()); }

  /// y (numOutputs) for the network input x (numInputs, before normalisation), in double.
  /// Precondition: not empty, x.size() == numInputs().
  Eigen::VectorXd forward(const Eigen::VectorXd& x) const;
};

/// The network input x (10 + 3 (#J - 1) + #X) of alpha (at most 10 entries, padded with zeros)
/// and theta (3 #J + #X): alpha, then theta without its first three entries (the root).
/// Precondition: alpha.size() <= 10, theta.size() >= 3.
Eigen::VectorXd thetaMlpInput(const Eigen::VectorXd& alpha, const Eigen::VectorXd& theta);

struct PanoManModel;
struct ModelParams;

/// Whether the model has a theta -> beta MLP.
bool hasThetaMlp(const PanoManModel& m);

/// Number of theta entries the MLP expects: 3 #J + #X (the full dataset row, root included; the
/// root's 3 are ignored). 0 when the model has no theta MLP.
int thetaMlpThetaSize(const PanoManModel& m);

/// beta of every group from alpha (<= 10 entries, missing = 0) and theta (3 #J + #X, the layout
/// of the dataset's theta.npy rows); writes p.alpha = alpha padded to 10 and p.beta[kind][group]
/// (K_g each). Throws panoman::Error if the model has no theta MLP, on wrong sizes or non-finite
/// input.
void thetaToBeta(const PanoManModel& m, const Eigen::VectorXd& alpha, const Eigen::VectorXd& theta,
                 ModelParams& p);

}  // namespace panoman

#include "core/model/model.h"  // PanoManModel and ModelParams, which hold and take a ThetaMlp
