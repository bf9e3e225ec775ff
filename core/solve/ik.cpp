#include "core/solve/ik.h"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "core/base/error.h"
#include "core/rig/pose_sampler.h"

namespace panoman {
namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;
using Mat3x10 = Eigen::Matrix<double, 3, kModelShapeComponents>;

Matrix3d skew(const Vec3& d) {
  Matrix3d s;
  s << 0, -d.z(), d.y(), d.z(), 0, -d.x(), -d.y(), d.x(), 0;
  return s;
}

Matrix3d expRotation(const Vec3& w) {
  const double a = w.norm();
  return a > 0 ? Matrix3d(Eigen::AngleAxisd(a, w / a)) : Matrix3d::Identity();
}

Vec3 logRotation(const Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

/// Joints the training data never rotates through the skeleton (the face rig moves jaw and
/// eyes); no vertex target rides on them and IK keeps them at rest.
bool faceRigJoint(const std::string& name) {
  return name == "jaw" || name == "eye_l" || name == "eye_r";
}

struct Problem {
  const PanoManModel& model;
  const std::vector<IkTarget>& targets;
  int nj = 0;
  std::vector<int> attach;               ///< per target: the joint it rides on
  std::vector<Mat3x10> G;                ///< per joint: d c_j / d alpha
  std::vector<Mat3x10> S;                ///< per target: d v / d alpha (vertex targets)
  std::vector<std::vector<int>> chain;   ///< per joint: ancestors from the root, itself last
  std::vector<char> fixed;               ///< joints kept at rest

  Problem(const PanoManModel& m, const std::vector<IkTarget>& t) : model(m), targets(t) {
    nj = m.numJoints();
    chain.resize(static_cast<std::size_t>(nj));
    fixed.assign(static_cast<std::size_t>(nj), 0);
    for (int j = 0; j < nj; ++j) {
      const int p = m.jointParents[static_cast<std::size_t>(j)];
      if (p >= 0) chain[static_cast<std::size_t>(j)] = chain[static_cast<std::size_t>(p)];
      chain[static_cast<std::size_t>(j)].push_back(j);
      fixed[static_cast<std::size_t>(j)] = faceRigJoint(m.jointNames[static_cast<std::size_t>(j)]);
    }
    // d c_j / d alpha = sum_v R_jv S(v).
    G.assign(static_cast<std::size_t>(nj), Mat3x10::Zero());
    const Index K = m.shapeBasis.rows();
    for (Index v = 0; v < m.jointRegressor.outerSize(); ++v)
      for (Eigen::SparseMatrix<double>::InnerIterator it(m.jointRegressor, v); it; ++it)
        for (Index k = 0; k < K; ++k)
          G[static_cast<std::size_t>(it.row())].col(k) += it.value() * m.shapeBasis.block<1, 3>(k, 3 * v).transpose();
    S.assign(t.size(), Mat3x10::Zero());
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i].vertex >= 0)
        for (Index k = 0; k < K; ++k)
          S[i].col(k) = m.shapeBasis.block<1, 3>(k, 3 * static_cast<Index>(t[i].vertex)).transpose();
  }

  /// Each vertex target rides on the bone nearest to it on `rest` (joints `C`).
  void attachTargets(const Points& rest, const Points& C) {
    std::vector<std::vector<int>> children(static_cast<std::size_t>(nj));
    for (int j = 1; j < nj; ++j)
      children[static_cast<std::size_t>(model.jointParents[static_cast<std::size_t>(j)])].push_back(j);
    attach.assign(targets.size(), -1);
    for (std::size_t i = 0; i < targets.size(); ++i) {
      if (targets[i].joint >= 0) {
        attach[i] = targets[i].joint;
        continue;
      }
      const Vec3 v = rest.row(targets[i].vertex).transpose();
      double best = std::numeric_limits<double>::infinity();
      for (int j = 0; j < nj; ++j) {
        if (fixed[static_cast<std::size_t>(j)]) continue;
        const Vec3 a = C.row(j).transpose();
        double d = (v - a).norm();
        for (int c : children[static_cast<std::size_t>(j)]) {
          if (fixed[static_cast<std::size_t>(c)]) continue;
          const Vec3 b = C.row(c).transpose();
          const double s = std::clamp((v - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-300), 0.0, 1.0);
          d = std::min(d, (v - (a + s * (b - a))).norm());
        }
        if (d < best) {
          best = d;
          attach[i] = j;
        }
      }
    }
  }
};

struct State {
  VectorXd alpha;
  Points rest;     ///< rest shape of alpha
  Joints joints;   ///< its skeleton
  SkeletonPose pose;
};

void setShape(const PanoManModel& m, State& s) {
  s.rest = modelRestShape(m, s.alpha);
  s.joints.rest = Points(m.jointRegressor * s.rest);
}

/// Posed points of the targets and the global transforms.
Points posed(const Problem& P, const State& s, std::vector<Matrix3d>& R, std::vector<Vec3>& t) {
  skeletonTransforms(s.joints, s.pose, R, t);
  Points out(static_cast<Index>(P.targets.size()), 3);
  for (std::size_t i = 0; i < P.targets.size(); ++i) {
    const int k = P.attach[i];
    const IkTarget& q = P.targets[i];
    const Vec3 x = q.joint >= 0 ? Vec3(s.joints.rest.row(k).transpose()) : Vec3(s.rest.row(q.vertex).transpose());
    out.row(static_cast<Index>(i)) = (R[static_cast<std::size_t>(k)] * x + t[static_cast<std::size_t>(k)]).transpose();
  }
  return out;
}

double cost(const Problem& P, const State& s, const IkOptions& o) {
  std::vector<Matrix3d> R;
  std::vector<Vec3> t;
  const Points p = posed(P, s, R, t);
  double c = 0;
  for (std::size_t i = 0; i < P.targets.size(); ++i)
    c += P.targets[i].weight * (p.row(static_cast<Index>(i)).transpose() - P.targets[i].position).squaredNorm();
  for (const Matrix3d& L : s.pose.local) c += o.rotationPrior * logRotation(L).squaredNorm();
  return c + o.shapePrior * s.alpha.squaredNorm();
}

/// Levenberg-Marquardt on the root translation and the joint rotations.
int rotationSteps(const Problem& P, State& s, const IkOptions& o) {
  const int nj = P.nj;
  const Index n = 3 + 3 * static_cast<Index>(nj);
  double mu = 1e-3;
  double c = cost(P, s, o);
  int accepted = 0;
  for (int it = 0; it < o.iterations; ++it) {
    std::vector<Matrix3d> R;
    std::vector<Vec3> t;
    const Points p = posed(P, s, R, t);
    MatrixXd A = MatrixXd::Zero(n, n);
    VectorXd b = VectorXd::Zero(n);
    for (std::size_t i = 0; i < P.targets.size(); ++i) {
      const double w = P.targets[i].weight;
      const Vec3 pi = p.row(static_cast<Index>(i)).transpose();
      const Vec3 r = pi - P.targets[i].position;
      // Columns: translation, then each ancestor's rotation increment (dp = w x (p - P_a)).
      std::vector<std::pair<Index, Matrix3d>> blocks;
      blocks.emplace_back(0, Matrix3d::Identity());
      for (int a : P.chain[static_cast<std::size_t>(P.attach[i])]) {
        if (P.fixed[static_cast<std::size_t>(a)]) continue;
        const Vec3 Pa = R[static_cast<std::size_t>(a)] * s.joints.rest.row(a).transpose() + t[static_cast<std::size_t>(a)];
        blocks.emplace_back(3 + 3 * static_cast<Index>(a), -skew(pi - Pa));
      }
      for (const auto& [ci, Ji] : blocks) {
        b.segment<3>(ci) += w * Ji.transpose() * r;
        for (const auto& [cj, Jj] : blocks) A.block<3, 3>(ci, cj) += w * Ji.transpose() * Jj;
      }
    }
    for (int j = 0; j < nj; ++j) {
      const Index c0 = 3 + 3 * static_cast<Index>(j);
      if (P.fixed[static_cast<std::size_t>(j)]) {
        A.block<3, 3>(c0, c0) += Matrix3d::Identity();  // no step
        continue;
      }
      const int par = P.model.jointParents[static_cast<std::size_t>(j)];
      const Matrix3d Rp = par < 0 ? Matrix3d::Identity() : R[static_cast<std::size_t>(par)];
      const Matrix3d Jp = Rp.transpose();  // d log(local) / d w near the rest
      A.block<3, 3>(c0, c0) += o.rotationPrior * Jp.transpose() * Jp;
      b.segment<3>(c0) += o.rotationPrior * Jp.transpose() * logRotation(s.pose.local[static_cast<std::size_t>(j)]);
    }
    bool ok = false;
    for (int attempt = 0; attempt < 10 && !ok; ++attempt) {
      MatrixXd D = A;
      for (Index k = 0; k < n; ++k) D(k, k) += mu * (A(k, k) + 1e-9);
      const VectorXd dx = -D.ldlt().solve(b);
      State trial = s;
      trial.pose.rootTranslation += dx.head<3>();
      for (int j = 0; j < nj; ++j) {
        if (P.fixed[static_cast<std::size_t>(j)]) continue;
        const int par = P.model.jointParents[static_cast<std::size_t>(j)];
        const Matrix3d Rp = par < 0 ? Matrix3d::Identity() : R[static_cast<std::size_t>(par)];
        const Vec3 w = dx.segment<3>(3 + 3 * static_cast<Index>(j));
        Matrix3d L = Rp.transpose() * expRotation(w) * Rp * s.pose.local[static_cast<std::size_t>(j)];
        trial.pose.local[static_cast<std::size_t>(j)] = Eigen::Quaterniond(L).normalized().toRotationMatrix();
      }
      const double ct = cost(P, trial, o);
      if (std::isfinite(ct) && ct < c) {
        const double gain = (c - ct) / std::max(c, 1e-300);
        s = std::move(trial);
        c = ct;
        mu = std::max(1e-9, mu / 3);
        ok = true;
        ++accepted;
        if (gain < 1e-10) return accepted;
      } else {
        mu *= 10;
      }
    }
    if (!ok) break;
  }
  return accepted;
}

/// With the rotations fixed, the posed targets are linear in alpha and the root translation.
void shapeStep(const Problem& P, State& s, const IkOptions& o) {
  std::vector<Matrix3d> R;
  std::vector<Vec3> t;
  const Points p = posed(P, s, R, t);
  std::vector<Mat3x10> DP(static_cast<std::size_t>(P.nj));
  for (int j = 0; j < P.nj; ++j) {
    const int par = P.model.jointParents[static_cast<std::size_t>(j)];
    DP[static_cast<std::size_t>(j)] =
        par < 0 ? P.G[0]
                : Mat3x10(DP[static_cast<std::size_t>(par)] +
                          R[static_cast<std::size_t>(par)] * (P.G[static_cast<std::size_t>(j)] - P.G[static_cast<std::size_t>(par)]));
  }
  constexpr int K = kModelShapeComponents;
  Eigen::Matrix<double, K + 3, K + 3> A = Eigen::Matrix<double, K + 3, K + 3>::Zero();
  Eigen::Matrix<double, K + 3, 1> b = Eigen::Matrix<double, K + 3, 1>::Zero();
  for (std::size_t i = 0; i < P.targets.size(); ++i) {
    const int k = P.attach[i];
    Eigen::Matrix<double, 3, K + 3> J;
    J.leftCols<K>() = P.targets[i].joint >= 0
                          ? DP[static_cast<std::size_t>(k)]
                          : Mat3x10(DP[static_cast<std::size_t>(k)] +
                                    R[static_cast<std::size_t>(k)] * (P.S[i] - P.G[static_cast<std::size_t>(k)]));
    J.rightCols<3>().setIdentity();
    const Vec3 r = p.row(static_cast<Index>(i)).transpose() - P.targets[i].position;
    A += P.targets[i].weight * J.transpose() * J;
    b += P.targets[i].weight * J.transpose() * r;
  }
  A.topLeftCorner<K, K>().diagonal().array() += o.shapePrior;
  b.head<K>() += o.shapePrior * s.alpha;
  A.diagonal().array() += 1e-12;
  const Eigen::Matrix<double, K + 3, 1> dx = -A.ldlt().solve(b);
  s.alpha = (s.alpha + dx.head<K>()).cwiseMax(-kIkAlphaLimit).cwiseMin(kIkAlphaLimit);
  s.pose.rootTranslation += dx.tail<3>();
  setShape(P.model, s);
}

/// Derivatives per pass of the automatic differentiation: a target's chain has at most 11 joints
/// (pelvis to a fingertip), 13 + 3 * 11 = 46 parameters, so one pass serves every target.
constexpr int kIkJetStride = 48;

/// One target's residual sqrt(w) (x(T, alpha, theta) - target) for Ceres' automatic
/// derivatives. Parameter blocks: root translation (3), alpha (10), then the axis-angle local
/// rotation (3) of every joint of the target's chain that is not fixed, root first. Forward
/// kinematics as skeletonTransforms: a joint goes to posed_p + R_p (c_j - c_p) and turns to
/// R_j = R_p L_j; the rest joints c_j = c0_j + G_j alpha and the rest vertex v0 + S alpha are
/// linear in alpha (the shape space B_S).
struct IkTargetResidual {
  const Problem& P;
  std::size_t target;
  const Points& rest0;    ///< rest shape at alpha = 0
  const Points& joints0;  ///< its joints
  double sqrtWeight;

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    using M3 = Eigen::Matrix<T, 3, 3>;
    const Eigen::Map<const Eigen::Matrix<T, kModelShapeComponents, 1>> alpha(p[1]);
    const IkTarget& q = P.targets[target];
    const int k = P.attach[target];
    auto restJoint = [&](int j) {
      return V3(joints0.row(j).transpose().cast<T>() + P.G[static_cast<std::size_t>(j)].cast<T>() * alpha);
    };
    M3 R = M3::Identity();
    V3 posed = V3::Zero(), c = V3::Zero();
    int block = 2;
    bool first = true;
    for (int a : P.chain[static_cast<std::size_t>(k)]) {
      const V3 ca = restJoint(a);
      posed = first ? V3(ca + Eigen::Map<const V3>(p[0])) : V3(posed + R * (ca - c));
      c = ca;
      first = false;
      if (P.fixed[static_cast<std::size_t>(a)]) continue;
      M3 L;
      ceres::AngleAxisToRotationMatrix(p[block++], L.data());  // column-major, as Eigen's
      R = (R * L).eval();
    }
    V3 x = posed;
    if (q.joint < 0)
      x += R * (rest0.row(q.vertex).transpose().cast<T>() + P.S[target].cast<T>() * alpha - c);
    for (int d = 0; d < 3; ++d) r[d] = sqrtWeight * (x[d] - q.position[d]);
    return true;
  }
};

/// Ceres on the energy of rotationSteps and shapeStep at once (the rotation prior on the
/// axis-angle itself, |log L_j|^2). Returns the successful steps.
int ceresSteps(const Problem& P, State& s, const IkOptions& o) {
  const int nj = P.nj;
  const Points rest0 = modelRestShape(P.model, VectorXd::Zero(kModelShapeComponents));
  const Points joints0 = P.model.jointRegressor * rest0;
  std::vector<double> translation(s.pose.rootTranslation.data(), s.pose.rootTranslation.data() + 3);
  std::vector<double> alpha(s.alpha.data(), s.alpha.data() + kModelShapeComponents);
  std::vector<double> theta(3 * static_cast<std::size_t>(nj), 0.0);
  for (int j = 0; j < nj; ++j) {
    const Vec3 w = logRotation(s.pose.local[static_cast<std::size_t>(j)]);
    for (int d = 0; d < 3; ++d) theta[3 * static_cast<std::size_t>(j) + static_cast<std::size_t>(d)] = w[d];
  }
  ceres::Problem problem;
  std::vector<char> used(static_cast<std::size_t>(nj), 0);
  for (std::size_t i = 0; i < P.targets.size(); ++i) {
    if (P.targets[i].weight <= 0) continue;
    auto* f = new ceres::DynamicAutoDiffCostFunction<IkTargetResidual, kIkJetStride>(
        new IkTargetResidual{P, i, rest0, joints0, std::sqrt(P.targets[i].weight)});
    std::vector<double*> blocks = {translation.data(), alpha.data()};
    f->AddParameterBlock(3);
    f->AddParameterBlock(kModelShapeComponents);
    for (int a : P.chain[static_cast<std::size_t>(P.attach[i])]) {
      if (P.fixed[static_cast<std::size_t>(a)]) continue;
      f->AddParameterBlock(3);
      blocks.push_back(theta.data() + 3 * a);
      used[static_cast<std::size_t>(a)] = 1;
    }
    f->SetNumResiduals(3);
    problem.AddResidualBlock(f, nullptr, blocks);
  }
  if (problem.NumResidualBlocks() == 0) return 0;
  const double sr = std::sqrt(o.rotationPrior), sa = std::sqrt(o.shapePrior);
  for (int j = 0; j < nj; ++j) {
    if (!used[static_cast<std::size_t>(j)]) continue;
    double* w = theta.data() + 3 * j;
    problem.AddResidualBlock(new ceres::NormalPrior(sr * MatrixXd::Identity(3, 3), VectorXd::Zero(3)), nullptr, w);
    if (P.model.jointParents[static_cast<std::size_t>(j)] < 0) continue;  // the root turns freely
    const Vec3 limit = static_cast<std::size_t>(j) < o.jointLimits_rad.size()
                           ? o.jointLimits_rad[static_cast<std::size_t>(j)]
                           : Vec3::Constant(kIkJointLimit_rad);
    for (int d = 0; d < 3; ++d) {
      w[d] = std::clamp(w[d], -limit[d], limit[d]);
      problem.SetParameterLowerBound(w, d, -limit[d]);
      problem.SetParameterUpperBound(w, d, limit[d]);
    }
  }
  problem.AddResidualBlock(new ceres::NormalPrior(sa * MatrixXd::Identity(kModelShapeComponents, kModelShapeComponents),
                                                  VectorXd::Zero(kModelShapeComponents)),
                           nullptr, alpha.data());
  for (int d = 0; d < kModelShapeComponents; ++d) {
    alpha[static_cast<std::size_t>(d)] = std::clamp(alpha[static_cast<std::size_t>(d)], -kIkAlphaLimit, kIkAlphaLimit);
    problem.SetParameterLowerBound(alpha.data(), d, -kIkAlphaLimit);
    problem.SetParameterUpperBound(alpha.data(), d, kIkAlphaLimit);
  }
  if (!o.fitShape) problem.SetParameterBlockConstant(alpha.data());

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = std::max(1, o.iterations * (std::max(1, o.rounds) + 1));
  // Stops when a step gains less than this fraction of the cost: 1e-10 (the own solver's gain)
  // reaches the same cost to seven digits in about 40 % more steps.
  so.function_tolerance = 1e-7;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  s.pose.rootTranslation = Vec3(translation[0], translation[1], translation[2]);
  s.alpha = Eigen::Map<const VectorXd>(alpha.data(), kModelShapeComponents);
  for (int j = 0; j < nj; ++j)
    s.pose.local[static_cast<std::size_t>(j)] = expRotation(Eigen::Map<const Vec3>(theta.data() + 3 * j));
  setShape(P.model, s);
  return summary.num_successful_steps;
}

/// Bones are chosen on the mean shape, so the attachment does not depend on the start.
void attachOnMeanShape(Problem& P) {
  const Points rest = modelRestShape(P.model, VectorXd::Zero(kModelShapeComponents));
  P.attachTargets(rest, Points(P.model.jointRegressor * rest));
}

void checkTargets(const PanoManModel& m, const std::vector<IkTarget>& targets) {
  if (targets.empty()) throw Error("ik: no targets");
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const IkTarget& t = targets[i];
    const std::string what = "ik: target " + std::to_string(i);
    if ((t.joint >= 0) == (t.vertex >= 0)) throw Error(what + " must name one joint or one vertex");
    if (t.joint >= m.numJoints()) throw Error(what + ": joint index out of range");
    if (t.vertex >= m.numVertices()) throw Error(what + ": vertex index out of range");
    if (!t.position.allFinite() || !std::isfinite(t.weight) || t.weight < 0)
      throw Error(what + ": position or weight not finite");
  }
}

}  // namespace

IkResult solveIk(const PanoManModel& model, const std::vector<IkTarget>& targets, const IkOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  checkTargets(model, targets);
  Problem P(model, targets);
  State s;
  s.alpha = VectorXd::Zero(kModelShapeComponents);
  if (o.alpha.size() > 0) {
    if (o.alpha.size() > kModelShapeComponents || !o.alpha.allFinite())
      throw Error("ik: the start alpha must have at most 10 finite entries");
    s.alpha.head(o.alpha.size()) = o.alpha;
  }
  if (!o.jointLimits_rad.empty()) {
    if (static_cast<int>(o.jointLimits_rad.size()) != P.nj)
      throw Error("ik: " + std::to_string(o.jointLimits_rad.size()) + " joint limits, the model has " +
                  std::to_string(P.nj) + " joints");
    for (const Vec3& l : o.jointLimits_rad)
      if (!l.allFinite() || l.minCoeff() < 0) throw Error("ik: a joint limit is negative or not finite");
  }
  s.joints.names = model.jointNames;
  s.joints.parents = model.jointParents;
  setShape(model, s);
  s.pose.local.assign(static_cast<std::size_t>(P.nj), Matrix3d::Identity());
  attachOnMeanShape(P);
  // Start with the translation that matches the targets' centroids.
  {
    std::vector<Matrix3d> R;
    std::vector<Vec3> t;
    const Points p = posed(P, s, R, t);
    Vec3 d = Vec3::Zero();
    double wsum = 0;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      d += targets[i].weight * (targets[i].position - p.row(static_cast<Index>(i)).transpose());
      wsum += targets[i].weight;
    }
    if (wsum > 0) s.pose.rootTranslation = d / wsum;
  }
  IkResult res;
  if (o.solver == Solver::Ceres) {
    res.iterations = ceresSteps(P, s, o);
  } else {
    for (int round = 0; round < std::max(1, o.rounds); ++round) {
      res.iterations += rotationSteps(P, s, o);
      if (o.fitShape) shapeStep(P, s, o);
    }
    res.iterations += rotationSteps(P, s, o);
  }
  std::vector<Matrix3d> R;
  std::vector<Vec3> t;
  const Points p = posed(P, s, R, t);
  double e2 = 0;
  for (std::size_t i = 0; i < targets.size(); ++i)
    e2 += (p.row(static_cast<Index>(i)).transpose() - targets[i].position).squaredNorm();
  res.rmsError_m = std::sqrt(e2 / static_cast<double>(targets.size()));
  res.alpha = s.alpha;
  res.pose = s.pose;
  res.joints = s.joints;
  const MatrixXd aa = poseToAxisAngle(s.pose);
  res.theta.resize(aa.size());
  for (Index j = 0; j < aa.rows(); ++j) res.theta.segment<3>(3 * j) = aa.row(j).transpose();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

Points ikPositions(const PanoManModel& model, const IkResult& r, const std::vector<IkTarget>& targets) {
  checkTargets(model, targets);
  Problem P(model, targets);
  State s;
  s.alpha = r.alpha;
  s.joints = r.joints;
  setShape(model, s);
  s.pose = r.pose;
  attachOnMeanShape(P);
  std::vector<Matrix3d> R;
  std::vector<Vec3> t;
  return posed(P, s, R, t);
}

std::vector<int> unobservedJoints(const PanoManModel& model, const std::vector<IkTarget>& targets) {
  checkTargets(model, targets);
  Problem P(model, targets);
  attachOnMeanShape(P);
  const int nj = P.nj;
  std::vector<char> observed(static_cast<std::size_t>(nj), 0);
  auto markFrom = [&](int j) {
    for (; j >= 0; j = model.jointParents[static_cast<std::size_t>(j)]) observed[static_cast<std::size_t>(j)] = 1;
  };
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const int k = P.attach[i];
    if (k < 0) continue;
    if (targets[i].vertex >= 0)
      markFrom(k);  // rides bone k: moves with k's rotation and its ancestors'
    else
      markFrom(model.jointParents[static_cast<std::size_t>(k)]);  // a joint moves with its ancestors
  }
  std::vector<int> joints;
  for (int j = 0; j < nj; ++j)
    if (!observed[static_cast<std::size_t>(j)] && !P.fixed[static_cast<std::size_t>(j)]) joints.push_back(j);
  return joints;
}

std::vector<IkTarget> unobservedPartTargets(const PanoManModel& model, const IkResult& result,
                                            const std::vector<IkTarget>& targets, int perJoint) {
  if (perJoint <= 0) {
    checkTargets(model, targets);
    return {};
  }
  const std::vector<int> joints = unobservedJoints(model, targets);
  if (joints.empty()) return {};

  // Every vertex on its bone, as IK would attach it.
  const int nv = model.numVertices();
  std::vector<IkTarget> all(static_cast<std::size_t>(nv));
  for (int v = 0; v < nv; ++v) all[static_cast<std::size_t>(v)].vertex = v;
  Problem A(model, all);
  attachOnMeanShape(A);
  const Points rest = modelRestShape(model, VectorXd::Zero(kModelShapeComponents));
  std::vector<IkTarget> out;
  for (int j : joints) {
    std::vector<int> verts;
    for (int v = 0; v < nv; ++v)
      if (A.attach[static_cast<std::size_t>(v)] == j) verts.push_back(v);
    if (verts.empty()) continue;
    // Farthest-point sampling from the vertex nearest the joint.
    std::vector<double> dist(verts.size(), std::numeric_limits<double>::infinity());
    const Vec3 c = (model.jointRegressor * rest).row(j).transpose();
    std::size_t pick = 0;
    for (std::size_t i = 0; i < verts.size(); ++i)
      if ((rest.row(verts[i]).transpose() - c).norm() < (rest.row(verts[pick]).transpose() - c).norm()) pick = i;
    for (int k = 0; k < perJoint && k < static_cast<int>(verts.size()); ++k) {
      out.push_back({-1, verts[pick], Vec3::Zero(), 1.0});
      const Vec3 x = rest.row(verts[pick]).transpose();
      for (std::size_t i = 0; i < verts.size(); ++i)
        dist[i] = std::min(dist[i], (rest.row(verts[i]).transpose() - x).norm());
      pick = static_cast<std::size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    }
  }
  if (out.empty()) return out;
  const Points at = ikPositions(model, result, out);
  for (std::size_t i = 0; i < out.size(); ++i) out[i].position = at.row(static_cast<Index>(i)).transpose();
  return out;
}

}  // namespace panoman
