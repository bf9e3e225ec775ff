#include "core/model/theta_mlp.h"

#include <string>

#include "core/base/error.h"

namespace panoman {

Eigen::VectorXd ThetaMlp::forward(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd in = (x - inputOffset).cwiseQuotient(inputScale);
  const Eigen::VectorXd h1 = (w1 * in + b1).cwiseMax(0.0);
  const Eigen::VectorXd h2 = (w2 * h1 + b2).cwiseMax(0.0);
  return w3 * h2 + b3;
}

Eigen::VectorXd thetaMlpInput(const Eigen::VectorXd& alpha, const Eigen::VectorXd& theta) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(kModelShapeComponents + theta.size() - 3);
  x.head(alpha.size()) = alpha;
  x.tail(theta.size() - 3) = theta.tail(theta.size() - 3);
  return x;
}

bool hasThetaMlp(const PanoManModel& m) { return !m.thetaMlp.empty(); }

int thetaMlpThetaSize(const PanoManModel& m) {
  return hasThetaMlp(m) ? 3 * m.numJoints() + m.thetaMlp.expressions : 0;
}

void thetaToBeta(const PanoManModel& m, const Eigen::VectorXd& alpha, const Eigen::VectorXd& theta,
                 ModelParams& p) {
  if (!hasThetaMlp(m)) throw Error("theta -> beta: the model has no theta MLP");
  if (alpha.size() > kModelShapeComponents)
    throw Error("theta -> beta: alpha has " + std::to_string(alpha.size()) + " entries, at most " +
                std::to_string(kModelShapeComponents));
  const int n = thetaMlpThetaSize(m);
  if (theta.size() != n) {
    std::string msg = "theta -> beta: theta has ";
    msg += std::to_string(theta.size());
    msg += " entries, the model takes ";
    msg += std::to_string(n);
    msg += " (3 x ";
    msg += std::to_string(m.numJoints());
    msg += " joints + ";
    msg += std::to_string(m.thetaMlp.expressions);
    msg += " expressions)";
    throw Error(msg);
  }
  if (!alpha.allFinite()) throw Error("theta -> beta: alpha is not finite");
  if (!theta.allFinite()) throw Error("theta -> beta: theta is not finite");
  const Eigen::VectorXd y = m.thetaMlp.forward(thetaMlpInput(alpha, theta));
  p.alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  p.alpha.head(alpha.size()) = alpha;
  Eigen::Index at = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const int K = m.numComponents(k, g);
      p.beta[k][g] = y.segment(at, K);
      at += K;
    }
}

}  // namespace panoman
