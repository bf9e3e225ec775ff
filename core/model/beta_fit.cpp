#include "core/model/beta_fit.h"

#include <ceres/ceres.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/base/error.h"

namespace panoman {

using Eigen::Index;
using Eigen::VectorXd;

namespace {

/// One edge's residual y_e - sum_k a_ek w_k over the components k touching it (each its own
/// parameter block of size 1), with its constant Jacobian -a_ek.
class EdgeResidual final : public ceres::CostFunction {
 public:
  EdgeResidual(double y, std::vector<double> a) : y_(y), a_(std::move(a)) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->assign(a_.size(), 1);
  }
  bool Evaluate(double const* const* w, double* r, double** J) const override {
    double s = y_;
    for (std::size_t i = 0; i < a_.size(); ++i) s -= a_[i] * w[i][0];
    r[0] = s;
    if (J != nullptr)
      for (std::size_t i = 0; i < a_.size(); ++i)
        if (J[i] != nullptr) J[i][0] = -a_[i];
    return true;
  }

 private:
  double y_;
  std::vector<double> a_;
};

}  // namespace

BetaFitter::BetaFitter(const PanoManModel& m, int kind) : model_(m), kind_(kind) {
  const Index E = m.numEdges();
  Index K = 0;
  for (int g = 0; g < kModelGroups; ++g) K += m.numComponents(kind, g);
  std::vector<Eigen::Triplet<double>> trip;
  Index col = 0;
  mean_ = VectorXd::Zero(E);
  for (int g = 0; g < kModelGroups; ++g) {
    const ModelComponents& c = m.components[kind][g];
    mean_ += c.mean;
    for (int k = 0; k < c.comp.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(c.comp, k); it; ++it)
        trip.emplace_back(static_cast<int>(it.row()), static_cast<int>(col + k), it.value());
    col += c.numComponents();
  }
  all_.resize(E, K);
  all_.setFromTriplets(trip.begin(), trip.end());
  cc_ = Eigen::MatrixXd(all_.transpose() * all_);
  rows_ = all_;
  solver_.compute(cc_);
}

// The outliers are few, so each reweighted normal matrix is cc minus a low-rank update from their
// rows.
VectorXd BetaFitter::ceresRobust(const VectorXd& y, VectorXd w) const {
  const double c = kind_ == kKindRl ? kHuberRl : kHuberRa;
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one loss for every edge
  ceres::Problem problem(po);
  ceres::HuberLoss loss(c);
  std::vector<double*> blocks;
  for (Index e = 0; e < rows_.outerSize(); ++e) {
    std::vector<double> a;
    blocks.clear();
    for (RowMajor::InnerIterator i(rows_, e); i; ++i) {
      a.push_back(i.value());
      blocks.push_back(w.data() + i.col());
    }
    if (!a.empty()) problem.AddResidualBlock(new EdgeResidual(y[e], std::move(a)), &loss, blocks);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = 20;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;  // fit() runs on several threads at once
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return w;
}

double BetaFitter::huberObjective(const VectorXd& x, const ModelParams& p) const {
  const double c = kind_ == kKindRl ? kHuberRl : kHuberRa;
  const VectorXd r = x - blend(p);
  double sum = 0;
  for (Index e = 0; e < r.size(); ++e) {
    const double a = std::abs(r[e]);
    sum += a <= c ? a * a : 2 * c * a - c * c;
  }
  return sum;
}

void BetaFitter::fit(const VectorXd& x, ModelParams& p, bool robust, Solver solver) const {
  if (x.size() != all_.rows())
    throw Error("beta fit: " + std::to_string(x.size()) + " entries, the model has " +
                std::to_string(all_.rows()) + " edges");
  const VectorXd y = x - mean_;
  const VectorXd aty = all_.transpose() * y;
  VectorXd w = solver_.solve(aty);
  if (robust && solver == Solver::Ceres) {
    w = ceresRobust(y, std::move(w));
    robust = false;
  }
  const double c = kind_ == kKindRl ? kHuberRl : kHuberRa;
  for (int it = 0; robust && it < 6; ++it) {
    const VectorXd r = y - all_ * w;
    Eigen::MatrixXd M = cc_;
    VectorXd b = aty;
    int outliers = 0;
    for (Index e = 0; e < r.size(); ++e) {
      const double a = std::abs(r[e]);
      if (a <= c) continue;
      ++outliers;
      const double drop = 1.0 - c / a;  // 1 - Huber weight
      for (RowMajor::InnerIterator i(rows_, e); i; ++i) {
        b[i.col()] -= drop * y[e] * i.value();
        for (RowMajor::InnerIterator j(rows_, e); j; ++j)
          M(i.col(), j.col()) -= drop * i.value() * j.value();
      }
    }
    if (outliers == 0) break;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(M);
    if (ldlt.info() != Eigen::Success) break;
    w = ldlt.solve(b);
  }
  Index col = 0;
  for (int g = 0; g < kModelGroups; ++g) {
    const int k = model_.numComponents(kind_, g);
    p.beta[kind_][g] = w.segment(col, k);
    col += k;
  }
}

VectorXd BetaFitter::blend(const ModelParams& p) const {
  VectorXd w(all_.cols());
  Index col = 0;
  for (int g = 0; g < kModelGroups; ++g) {
    const int k = model_.numComponents(kind_, g);
    w.segment(col, k) = p.beta[kind_][g];
    col += k;
  }
  return mean_ + all_ * w;
}

ModelParams fitBeta(const PanoManModel& model, const Eigen::VectorXd& rl,
                    const Eigen::VectorXd& ra, bool robust, Solver solver) {
  if (rl.size() != model.numEdges() || ra.size() != model.numEdges())
    throw Error("fitBeta: RL / RA have " + std::to_string(rl.size()) + " / " +
                std::to_string(ra.size()) + " entries, the model has " +
                std::to_string(model.numEdges()) + " edges");
  ModelParams p = neutralParams(model);
  BetaFitter(model, kKindRl).fit(rl, p, robust, solver);
  BetaFitter(model, kKindRa).fit(ra, p, robust, solver);
  return p;
}

}  // namespace panoman
