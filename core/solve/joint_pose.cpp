#include "core/solve/joint_pose.h"

#include <Eigen/Geometry>
#include <chrono>
#include <optional>

#include "core/base/error.h"
#include "core/geometry/rla.h"
#include "core/model/beta_fit.h"
#include "core/model/theta_mlp.h"
#include "core/rig/pose_sampler.h"
#include "core/solve/shell_energy.h"
#include "core/solve/shell_solver.h"

namespace panoman {

struct JointPoser::Impl {
  const PanoManModel& model;
  const TemplateRig& rig;
  Eigen::VectorXd alpha;
  Points rest;
  SkinningRig skin;
  std::vector<JointAxes> axes;
  ModelEvaluator evaluator;
  BetaFitter fitRl, fitRa;
  bool haveIdentity = false;
  // The joint stage (header): Eq. 6 on the identity's rest shape, one constraint per joint
  // (its regressor row), built on first use; restChanged: the energy's rest shape is stale.
  std::optional<ShellEnergy> shell;
  std::optional<ShellSolver> shellSolver;
  bool restChanged = true;
  double shellLambda = 0;

  /// Where the joint stage takes the regressed joints: the rig-posed body's own regressed
  /// joints (header: a correctly bent elbow's regressed joint is not the skeleton's).
  Points stageTargets(const JointPoseResult& out, const JointPoseOptions& o) const {
    if (out.rigV.rows() == 0) return out.joints;
    Points goal = model.jointRegressor * out.rigV;
    if (o.targetReach_m > 0)
      for (Eigen::Index j = 0; j < goal.rows(); ++j) {
        const Eigen::RowVector3d d = goal.row(j) - out.joints.row(j);
        const double n = d.norm();
        if (n > o.targetReach_m) goal.row(j) = out.joints.row(j) + d * (o.targetReach_m / n);
      }
    return goal;
  }

  // The Bones stage (header). The correction is a chain of small rotations, one per joint
  // about its regressed position, composed from the root down (forward kinematics), plus the
  // root's translation: bone j moves by G_j = G_parent(j) o Rot(omega_j about J_j). The mesh
  // moves by the artist weights' blend of the G_j, and the regressed joints with it: linearised
  // in (u_root, omega), the regressed joints move by A x, with A (3 #J by 3 + 3 #J) the
  // regressor times the weights times the chains' derivatives. Each pass solves
  //     min_x |J + A x - T|^2 + eps |omega|^2
  // (eps keeps the joints no regressed joint sees, e.g. a toe's, at rest) and applies the exact
  // motions, so the next pass removes the linearisation's error.
  std::vector<std::vector<int>> chain;  ///< per joint: its ancestors and itself, root first
  // eps is JointPoseOptions::bonesRidge (m^2 / rad^2), 0.1 by default: a correcting rotation
  // of 0.1 rad costs what 3 cm of joint error does. Chosen when the targets were still the
  // skeleton's joints (docs/measurements.md): smaller values met those joints slightly better
  // and moved the vertices away from the rig's pose, as joints no bent mesh reaches pulled the
  // limbs about; with the rig's regressed joints as targets it keeps the corrections to g's
  // drift, and 0.01 leaves two more presets folded.

  void bonesStage(const JointPoseOptions& o, JointPoseResult& out) {
    using Eigen::Index;
    const int nj = model.numJoints();
    const auto idx = [](int j) { return static_cast<std::size_t>(j); };
    if (chain.empty()) {
      chain.resize(idx(nj));
      for (int j = 0; j < nj; ++j) {
        const int p = model.jointParents[idx(j)];
        if (p >= 0) chain[idx(j)] = chain[idx(p)];  // parents come first
        chain[idx(j)].push_back(j);
      }
    }
    const Eigen::SparseMatrix<double>& Rg = model.jointRegressor;  // #J by #V, column-major
    const auto& W = skin.weights;                                  // #V by #J, row-major
    const Index nx = 3 + 3 * nj;
    const Points goal = stageTargets(out, o);
    const Eigen::Map<const Eigen::VectorXd> target(goal.data(), 3 * nj);  // row-major
    const auto cross = [](const Eigen::Vector3d& r) {
      Eigen::Matrix3d m;
      m << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
      return m;
    };
    for (int pass = 0; pass < o.jointIterations; ++pass) {
      const Points J = Rg * out.V;
      // A: d(regressed joint a)/dx = sum_i c_ai sum_j w_ij dG_j(v_i)/dx, where
      // dG_j(v)/du = I and dG_j(v)/domega_k = -[v - J_k]_x for k on j's chain.
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * nj, nx);
      for (Index i = 0; i < Rg.outerSize(); ++i) {
        Eigen::SparseMatrix<double>::InnerIterator first(Rg, i);
        if (!first) continue;
        const Eigen::Vector3d v = out.V.row(i).transpose();
        // dv_i/dx, 3 by nx, accumulated over the vertex's weights.
        Eigen::MatrixXd D = Eigen::MatrixXd::Zero(3, nx);
        for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator w(W, i); w; ++w) {
          D.leftCols<3>() += w.value() * Eigen::Matrix3d::Identity();
          for (const int k : chain[idx(static_cast<int>(w.col()))])
            D.middleCols<3>(3 + 3 * k) -= w.value() * cross(v - J.row(k).transpose());
        }
        for (Eigen::SparseMatrix<double>::InnerIterator it(Rg, i); it; ++it)
          A.middleRows<3>(3 * it.row()) += it.value() * D;
      }
      const Eigen::Map<const Eigen::VectorXd> now(J.data(), 3 * nj);
      Eigen::MatrixXd N = A.transpose() * A;
      N.diagonal().tail(3 * nj).array() += o.bonesRidge;
      N.diagonal().head<3>().array() += 1e-12;
      const Eigen::VectorXd x = N.ldlt().solve(A.transpose() * (target - now));
      if (!x.allFinite()) break;
      // The exact motions, root first.
      std::vector<Eigen::Matrix3d> R(idx(nj));
      std::vector<Eigen::Vector3d> t(idx(nj));
      for (int j = 0; j < nj; ++j) {
        const Eigen::Vector3d w = x.segment<3>(3 + 3 * j);
        const Eigen::Matrix3d Rj =
            w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                         : Eigen::Matrix3d::Identity();
        const Eigen::Vector3d c = J.row(j).transpose();
        // Rot(omega_j about c): y = Rj (v - c) + c.
        const int p = model.jointParents[idx(j)];
        const Eigen::Matrix3d Rp = p >= 0 ? R[idx(p)] : Eigen::Matrix3d::Identity();
        const Eigen::Vector3d tp = p >= 0 ? t[idx(p)] : Eigen::Vector3d(x.head<3>());
        R[idx(j)] = Rp * Rj;
        t[idx(j)] = Rp * (c - Rj * c) + tp;
      }
      Points moved(out.V.rows(), 3);
      for (Index v = 0; v < W.outerSize(); ++v) {
        const Eigen::Vector3d p = out.V.row(v).transpose();
        Eigen::Vector3d y = Eigen::Vector3d::Zero();
        double sum = 0;
        for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it) {
          y += it.value() *
               (R[idx(static_cast<int>(it.col()))] * p + t[idx(static_cast<int>(it.col()))]);
          sum += it.value();
        }
        moved.row(v) = (sum > 0 ? Eigen::Vector3d(y / sum) : p).transpose();
      }
      out.V = std::move(moved);
      ++out.jointIterations;
    }
  }

  void shellStage(const JointPoseOptions& o, JointPoseResult& out) {
    if (!shell) {
      shell.emplace(evaluator.topology(), rest);
      restChanged = false;
      std::vector<PointConstraint> c(static_cast<std::size_t>(model.numJoints()));
      const Eigen::SparseMatrix<double>& R = model.jointRegressor;
      for (Eigen::Index v = 0; v < R.outerSize(); ++v)
        for (Eigen::SparseMatrix<double>::InnerIterator it(R, v); it; ++it)
          if (it.value() != 0)
            c[static_cast<std::size_t>(it.row())].coefficients.emplace_back(static_cast<int>(v),
                                                                            it.value());
      for (int j = 0; j < model.numJoints(); ++j)
        c[static_cast<std::size_t>(j)].name = model.jointNames[static_cast<std::size_t>(j)];
      shell->setConstraints(std::move(c), o.jointWeight);
      shellLambda = o.jointWeight;
      shellSolver.emplace(*shell);
    }
    if (shellLambda != o.jointWeight) {
      shell->setConstraints(shell->constraints(), o.jointWeight);
      shellLambda = o.jointWeight;
    }
    // The targets are the RL / RA g was given for out.params (the blend with the MLP's
    // correction), on this identity's rest shape.
    if (restChanged) {
      shell->setTargets(rest, evaluator.lastRl(), evaluator.lastRa());
      restChanged = false;
    } else {
      shell->setTargets(evaluator.lastRl(), evaluator.lastRa());
    }
    const Points goal = stageTargets(out, o);
    for (int j = 0; j < model.numJoints(); ++j)
      shell->setConstraintTarget(j, goal.row(j).transpose());
    ShellSolveOptions so;
    so.maxIterations = o.jointIterations;
    out.jointIterations = shellSolver->solve(out.V, so).iterations;
  }

  Impl(const PanoManModel& m, const TemplateRig& r)
      : model(m), rig(r), evaluator(m), fitRl(m, kKindRl), fitRa(m, kKindRa) {}

  void identity(const Eigen::VectorXd& a) {
    if (a.size() > kModelShapeComponents)
      throw Error("joint pose: alpha has " + std::to_string(a.size()) + " entries, at most " +
                  std::to_string(kModelShapeComponents));
    if (!a.allFinite()) throw Error("joint pose: alpha is not finite");
    Eigen::VectorXd padded = Eigen::VectorXd::Zero(kModelShapeComponents);
    padded.head(a.size()) = a;
    if (haveIdentity && padded == alpha) return;
    alpha = padded;
    rest = modelRestShape(model, alpha);
    const Points J = model.jointRegressor * rest;
    skin = rigForIdentity(rig, rest, J);
    axes = jointAxes(skin.joints);
    haveIdentity = true;
    restChanged = true;
  }
};

JointPoser::JointPoser(const PanoManModel& model, const TemplateRig& rig,
                       const Eigen::VectorXd& alpha) {
  if (model.numVertices() != rig.mesh.V.rows())
    throw Error("joint pose: the model has " + std::to_string(model.numVertices()) +
                " vertices, the template " + std::to_string(rig.mesh.V.rows()));
  if (model.jointNames != rig.skin.joints.names || model.jointParents != rig.skin.joints.parents)
    throw Error("joint pose: the model's skeleton is not the template rig's (" +
                std::to_string(model.numJoints()) + " joints against " +
                std::to_string(rig.skin.joints.names.size()) + ")");
  impl_ = std::make_unique<Impl>(model, rig);
  impl_->identity(alpha);
}

JointPoser::~JointPoser() = default;

void JointPoser::setAlpha(const Eigen::VectorXd& alpha) { impl_->identity(alpha); }
const Eigen::VectorXd& JointPoser::alpha() const { return impl_->alpha; }
const Points& JointPoser::rest() const { return impl_->rest; }
const Joints& JointPoser::joints() const { return impl_->skin.joints; }
const std::vector<JointAxes>& JointPoser::axes() const { return impl_->axes; }
const SkinningRig& JointPoser::skin() const { return impl_->skin; }

Eigen::VectorXd thetaOfPose(const PanoManModel& model, const SkeletonPose& pose) {
  const int nj = model.numJoints();
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(3 * nj + model.thetaMlp.expressions);
  const Eigen::MatrixXd aa = poseToAxisAngle(pose);
  for (int j = 0; j < nj && j < aa.rows(); ++j) theta.segment<3>(3 * j) = aa.row(j).transpose();
  return theta;
}

Points placeOnJoints(const PanoManModel& model, const Points& V, const Points& joints) {
  const Points J = model.jointRegressor * V;
  const Eigen::Matrix4d T = Eigen::umeyama(J.transpose(), joints.transpose(), false);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::RowVector3d t = T.topRightCorner<3, 1>().transpose();
  return (V * R.transpose()).rowwise() + t;
}

JointPoseResult JointPoser::pose(const SkeletonPose& pose, const JointPoseOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  const std::size_t nj = m.skin.joints.names.size();
  if (pose.local.size() != nj)
    throw Error("joint pose: the pose has " + std::to_string(pose.local.size()) +
                " joint rotations, the skeleton " + std::to_string(nj) + " joints");
  for (const Eigen::Matrix3d& R : pose.local)
    if (!R.allFinite()) throw Error("joint pose: a joint rotation is not finite");
  if (!pose.rootTranslation.allFinite())
    throw Error("joint pose: the root translation is not finite");

  JointPoseResult out;
  out.joints = posedJoints(m.skin.joints, pose);
  out.refined = options.refine || !hasThetaMlp(m.model);
  if (!out.refined) {
    thetaToBeta(m.model, m.alpha, thetaOfPose(m.model, pose), out.params);
  } else {
    // Eq. 1 of the rig-posed body against its rest, fitted robustly (header).
    out.rigV = skinMesh(m.skin, m.rest, pose);
    const Rla x = computeRla(m.evaluator.topology(), m.rest, out.rigV);
    out.params = neutralParams(m.model);
    m.fitRl.fit(x.rl, out.params, true, options.betaSolver);
    m.fitRa.fit(x.ra, out.params, true, options.betaSolver);
    out.params.alpha = m.alpha;
  }
  out.V = placeOnJoints(m.model, m.evaluator.evaluate(out.params), out.joints);
  if (out.refined && options.jointIterations > 0) {
    if (options.jointStage == JointStage::Bones) m.bonesStage(options, out);
    if (options.jointStage == JointStage::Shell) m.shellStage(options, out);
  }
  if (out.refined && options.relaxFolds)
    out.folds = relaxFolds(m.evaluator.topology(), m.rest, out.V);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

JointPoseResult poseFromJoints(const PanoManModel& model, const TemplateRig& rig,
                               const Eigen::VectorXd& alpha, const SkeletonPose& pose,
                               const JointPoseOptions& options) {
  JointPoser poser(model, rig, alpha);
  return poser.pose(pose, options);
}

}  // namespace panoman
