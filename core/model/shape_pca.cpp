#include "core/model/shape_pca.h"

#include <Eigen/Eigenvalues>

#include "core/base/error.h"

namespace panoman {

namespace {

/// PCA about `centre` (the data mean when null).
ShapePca pcaAbout(const std::vector<Points>& shapes, const Points* centre, int k) {
  const int n = static_cast<int>(shapes.size());
  if (n < 2 || k < 1 || k >= n)
    throw Error("shape PCA: need more shapes (" + std::to_string(n) + ") than components (" +
                std::to_string(k) + ")");
  const Eigen::Index nv = shapes[0].rows(), d = 3 * nv;
  Eigen::MatrixXd X(d, n);
  for (int i = 0; i < n; ++i) {
    if (shapes[i].rows() != nv) throw Error("shape PCA: shapes differ in vertex count");
    X.col(i) = Eigen::Map<const Eigen::VectorXd>(shapes[i].data(), d);
  }
  if (centre && centre->rows() != nv) throw Error("shape PCA: the centre differs in vertex count");
  const Eigen::VectorXd mean =
      centre ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(centre->data(), d))
             : Eigen::VectorXd(X.rowwise().mean());
  X.colwise() -= mean;
  // Sample covariance about the data mean; second moment about a given centre.
  const Eigen::MatrixXd gram = X.transpose() * X / static_cast<double>(centre ? n : n - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  const Eigen::VectorXd values = eig.eigenvalues().reverse();  // decreasing
  const double total = values.sum();
  ShapePca pca;
  pca.mean = Eigen::Map<const Points>(mean.data(), nv, 3);
  pca.basis.resize(k, d);
  pca.stddev.resize(k);
  pca.explainedVariance.resize(k);
  for (int i = 0; i < k; ++i) {
    const double lambda = std::max(values[i], 0.0);
    const Eigen::VectorXd u = eig.eigenvectors().col(n - 1 - i);
    Eigen::VectorXd dir = X * u;  // unnormalised principal direction
    const double norm = dir.norm();
    if (norm > 0) dir /= norm;
    // Deterministic sign: the largest entry is positive.
    Eigen::Index big;
    dir.cwiseAbs().maxCoeff(&big);
    if (dir[big] < 0) dir = -dir;
    pca.stddev[i] = std::sqrt(lambda);
    pca.basis.row(i) = (pca.stddev[i] * dir).transpose();
    pca.explainedVariance[i] = total > 0 ? lambda / total : 0.0;
  }
  return pca;
}

}  // namespace

ShapePca computeShapePca(const std::vector<Points>& shapes, int k) {
  return pcaAbout(shapes, nullptr, k);
}

ShapePca computeShapePcaAbout(const std::vector<Points>& shapes, const Points& centre, int k) {
  return pcaAbout(shapes, &centre, k);
}

ShapePca sliderFirstShapePca(const std::vector<Points>& shapes,
                             const std::vector<std::int32_t>& first, const Points& centre, int k,
                             int kFirst) {
  const int k1 = std::min(k, kFirst);
  if (static_cast<int>(first.size()) <= k1) return computeShapePcaAbout(shapes, centre, k);
  std::vector<Points> chosen;
  for (const std::int32_t i : first) {
    if (i < 0 || i >= static_cast<std::int32_t>(shapes.size()))
      throw Error("shape PCA: slider identity " + std::to_string(i) + " outside the " +
                  std::to_string(shapes.size()) + " shapes");
    chosen.push_back(shapes[static_cast<std::size_t>(i)]);
  }
  ShapePca a = computeShapePcaAbout(chosen, centre, k1);
  if (k == k1) return a;
  // Unit directions of the first stage (rows of basis / stddev; a zero row stays zero).
  Eigen::MatrixXd U = a.basis;
  for (int i = 0; i < k1; ++i) U.row(i) /= a.stddev[i] > 0 ? a.stddev[i] : 1.0;
  const Eigen::Index d = centre.size();
  const Eigen::Map<const Eigen::VectorXd> c(centre.data(), d);
  std::vector<Points> rest;
  for (const Points& s : shapes) {
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(s.data(), d) - c;
    x -= U.transpose() * (U * x);
    x += c;
    rest.push_back(Eigen::Map<const Points>(x.data(), centre.rows(), 3));
  }
  const ShapePca b = computeShapePcaAbout(rest, centre, k - k1);
  ShapePca out;
  out.mean = centre;
  out.basis.resize(k, d);
  out.basis << a.basis, b.basis;
  out.stddev.resize(k);
  out.stddev << a.stddev, b.stddev;
  out.explainedVariance.resize(k);
  out.explainedVariance << a.explainedVariance, b.explainedVariance;
  return out;
}

Points shapeFromAlpha(const ShapePca& pca, const Eigen::VectorXd& alpha) {
  if (alpha.size() > pca.basis.rows())
    throw Error("shape: " + std::to_string(alpha.size()) + " coefficients, the model has " +
                std::to_string(pca.basis.rows()));
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(pca.mean.data(), pca.mean.size());
  for (Eigen::Index i = 0; i < alpha.size(); ++i) x += alpha[i] * pca.basis.row(i).transpose();
  return Eigen::Map<const Points>(x.data(), pca.mean.rows(), 3);
}

Eigen::VectorXd alphaFromShape(const ShapePca& pca, const Points& shape) {
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(shape.data(), shape.size()) -
                            Eigen::Map<const Eigen::VectorXd>(pca.mean.data(), pca.mean.size());
  return (pca.basis * pca.basis.transpose()).ldlt().solve(pca.basis * x);
}

}  // namespace panoman
