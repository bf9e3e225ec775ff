#include "core/solve/joint_pose.h"

#include <Eigen/Geometry>
#include <chrono>
#include <optional>

#include "core/base/error.h"
#include "core/geometry/rla.h"
#include "core/model/beta_fit.h"
#include "core/model/theta_mlp.h"
#include "core/rig/pose_sampler.h"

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
