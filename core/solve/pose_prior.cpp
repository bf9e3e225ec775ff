#include "core/solve/pose_prior.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "core/base/error.h"

namespace panoman {

namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

Matrix3d fromAxisAngle(const Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Matrix3d(Eigen::AngleAxisd(a, w / a)) : Matrix3d::Identity();
}

SkeletonPose poseOfRow(const Eigen::MatrixXd& theta, Index row, int nj) {
  SkeletonPose p;
  p.local.resize(static_cast<std::size_t>(nj));
  for (int j = 0; j < nj; ++j)
    p.local[static_cast<std::size_t>(j)] = fromAxisAngle(theta.row(row).segment<3>(3 * j).transpose());
  return p;
}

}  // namespace

VectorXd poseDescription(const Joints& joints, const SkeletonPose& pose,
                         const std::vector<int>& observed) {
  const int nj = static_cast<int>(joints.names.size());
  if (observed.empty()) return VectorXd();
  for (const int j : observed)
    if (j < 0 || j >= nj) throw Error("pose prior: joint index " + std::to_string(j) + " out of range");
  std::vector<Matrix3d> R;
  std::vector<Vector3d> t;
  skeletonTransforms(joints, pose, R, t);
  std::vector<char> isObserved(static_cast<std::size_t>(nj), 0);
  for (const int j : observed) isObserved[static_cast<std::size_t>(j)] = 1;
  auto posed = [&](int j) {
    const auto u = static_cast<std::size_t>(j);
    return Vector3d(R[u] * joints.rest.row(j).transpose() + t[u]);
  };
  const Matrix3d frame = R[static_cast<std::size_t>(observed.front())].transpose();
  VectorXd d = VectorXd::Zero(3 * static_cast<Index>(observed.size() - 1));
  for (std::size_t i = 1; i < observed.size(); ++i) {
    const int j = observed[i];
    int a = joints.parents[static_cast<std::size_t>(j)];
    while (a >= 0 && !isObserved[static_cast<std::size_t>(a)]) a = joints.parents[static_cast<std::size_t>(a)];
    if (a < 0) throw Error("pose prior: the first observed joint is not an ancestor of joint " + joints.names[static_cast<std::size_t>(j)]);
    const Vector3d bone = frame * (posed(j) - posed(a));
    const double n = bone.norm();
    if (n > 1e-9) d.segment<3>(3 * static_cast<Index>(i - 1)) = bone / n;
  }
  return d;
}

int applyPosePrior(const PanoManModel& model, const std::vector<int>& observed,
                   const std::vector<int>& unobserved, IkResult& result,
                   const PosePriorOptions& o) {
  const Eigen::MatrixXd& prior = model.posePriorTheta;
  const int nj = model.numJoints();
  const Index N = prior.rows();
  if (N == 0 || o.neighbours <= 0 || observed.size() < 2 || unobserved.empty()) return 0;
  if (observed.front() != 0) throw Error("pose prior: the description must start at the root joint");
  if (static_cast<int>(result.pose.local.size()) != nj)
    throw Error("pose prior: the pose has " + std::to_string(result.pose.local.size()) +
                " joints, the model " + std::to_string(nj));
  for (const int j : unobserved)
    if (j < 0 || j >= nj) throw Error("pose prior: joint index " + std::to_string(j) + " out of range");
  // The fitted pose and the training poses alike on the model's mean skeleton: the directions
  // then differ by the rotations only, not by the fitted body's proportions (hip width, neck
  // to shoulder), which would otherwise shift every description of one person the same way.
  Joints mean;
  mean.names = model.jointNames;
  mean.parents = model.jointParents;
  mean.rest = model.jointRegressor * model.shapeMean;
  const VectorXd query = poseDescription(mean, result.pose, observed);
  std::vector<std::pair<double, Index>> dist(static_cast<std::size_t>(N));
  for (Index i = 0; i < N; ++i)
    dist[static_cast<std::size_t>(i)] = {(poseDescription(mean, poseOfRow(prior, i, nj), observed) - query).squaredNorm(), i};
  const Index k = std::min<Index>(o.neighbours, N);
  std::partial_sort(dist.begin(), dist.begin() + k, dist.end());
  const double h = std::max(dist[static_cast<std::size_t>(k - 1)].first, 1e-12);
  std::vector<double> w(static_cast<std::size_t>(k));
  double sum = 0, sumSq = 0;
  for (Index n = 0; n < k; ++n) {
    w[static_cast<std::size_t>(n)] = std::exp(-dist[static_cast<std::size_t>(n)].first / h);
    sum += w[static_cast<std::size_t>(n)];
    sumSq += w[static_cast<std::size_t>(n)] * w[static_cast<std::size_t>(n)];
  }
  const double effective = sum * sum / sumSq;  // Kish's effective number of neighbours
  int set = 0;
  for (const int j : unobserved) {
    Vector3d m = Vector3d::Zero();
    for (Index n = 0; n < k; ++n)
      m += w[static_cast<std::size_t>(n)] * prior.row(dist[static_cast<std::size_t>(n)].second).segment<3>(3 * j).transpose();
    m /= sum;
    double var = 0;
    for (Index n = 0; n < k; ++n)
      var += w[static_cast<std::size_t>(n)] *
             (prior.row(dist[static_cast<std::size_t>(n)].second).segment<3>(3 * j).transpose() - m).squaredNorm();
    var /= sum;
    const double size = m.squaredNorm();
    m *= size > 0 ? std::max(0.0, 1.0 - o.shrink * var / (effective * size)) : 0.0;
    result.pose.local[static_cast<std::size_t>(j)] = fromAxisAngle(m);
    if (result.theta.size() >= 3 * static_cast<Index>(nj)) result.theta.segment<3>(3 * j) = m;
    ++set;
  }
  return set;
}

}  // namespace panoman
