// Posing the model by its joints (core/solve/joint_pose.h) and its evaluation
// (core/solve/joint_pose_eval.h), on a model of the real template whose body components are the
// rig's own poses of the left arm and leg.
#include "core/solve/joint_pose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/geometry/rla.h"
#include "core/io/template_mesh.h"
#include "core/model/model_eval.h"
#include "core/rig/joint_angles.h"
#include "core/solve/joint_pose_eval.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"

using namespace panoman;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

SkeletonPose anglePose(const std::map<std::string, Eigen::Vector3d>& degrees) {
  const Joints& joints = templateRig().skin.joints;
  return poseFromAngles(joints, jointAxes(joints), degrees);
}

/// The template with no shape modes and body components made of the rig's poses of the left
/// elbow, shoulder and knee (RL and RA against the rest, Eq. 1), so those poses are nearly
/// realisable; a small random theta MLP (the draft).
PanoManModel rigPoseModel() {
  const TemplateRig& rig = templateRig();
  testmodel::SynthSizes sizes;
  sizes.k[kGroupBody] = 6;
  sizes.hidden = 0;
  sizes.coeffs = 0;
  sizes.betaNeutral = false;
  PanoManModel m = testmodel::syntheticModel(rig.mesh, sizes, 9);
  m.shapeBasis.setZero();
  const std::vector<SkeletonPose> poses = {
      anglePose({{"elbow_l", {40, 0, 0}}}), anglePose({{"elbow_l", {100, 0, 0}}}),
      anglePose({{"elbow_l", {0, 60, 0}}}), anglePose({{"shoulder_l", {0, 0, 40}}}),
      anglePose({{"knee_l", {50, 0, 0}}}),  anglePose({{"knee_l", {110, 0, 0}}})};
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      ModelComponents& c = m.components[k][g];
      c.mean.setZero();
      if (g != kGroupBody) continue;
      Eigen::MatrixXd cols(rig.topo.numEdges(), static_cast<Eigen::Index>(poses.size()));
      for (std::size_t j = 0; j < poses.size(); ++j) {
        const Rla x = computeRla(rig.topo, rig.mesh.V, skinMesh(rig.skin, rig.mesh.V, poses[j]));
        cols.col(static_cast<Eigen::Index>(j)) = k == kKindRl ? x.rl : x.ra;
      }
      c.comp = cols.sparseView(1e-9, 1.0);
    }
  m.jointNames = rig.skeleton.names;
  m.jointParents = rig.skeleton.parents;
  m.jointRegressor = Eigen::SparseMatrix<double>(rig.skeleton.regressor);
  m.thetaMlp.expressions = 0;
  const int d = 10 + 3 * (m.numJoints() - 1);
  std::mt19937 rng(4);
  m.thetaMlp.inputOffset = Eigen::VectorXd::Zero(d);
  m.thetaMlp.inputScale = Eigen::VectorXd::Ones(d);
  m.thetaMlp.w1 = testmodel::randomDense(4, d, 0.1, rng);
  m.thetaMlp.b1 = Eigen::VectorXd::Zero(4);
  m.thetaMlp.w2 = testmodel::randomDense(4, 4, 0.1, rng);
  m.thetaMlp.b2 = Eigen::VectorXd::Zero(4);
  int outputs = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) outputs += m.numComponents(k, g);
  m.thetaMlp.w3 = testmodel::randomDense(outputs, 4, 0.05, rng);
  m.thetaMlp.b3 = Eigen::VectorXd::Zero(outputs);
  return m;
}

const PanoManModel& model() {
  static const PanoManModel m = rigPoseModel();
  return m;
}

double meanJointError(const JointPoseResult& r) {
  return (model().jointRegressor * r.V - r.joints).rowwise().norm().mean();
}

Eigen::Matrix3d rotation(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

}  // namespace

TEST(JointPose, TheRestPoseGivesTheRestMeshOnItsSkeleton) {
  const JointPoseResult r =
      poseFromJoints(model(), templateRig(), Eigen::VectorXd(), anglePose({}));
  ASSERT_TRUE(r.refined);
  EXPECT_LT((r.V - templateRig().mesh.V).rowwise().norm().maxCoeff(), 1e-6);
  EXPECT_LT(meanJointError(r), 1e-6);
}

TEST(JointPose, TheRefinedMeshMeetsTheAskedSkeletonBetterThanTheRest) {
  JointPoser poser(model(), templateRig());
  for (const auto& degrees : std::vector<std::map<std::string, Eigen::Vector3d>>{
           {{"elbow_l", {75, 0, 0}}}, {{"elbow_l", {60, 30, 0}}, {"knee_l", {80, 0, 0}}}}) {
    const SkeletonPose pose = poseFromAngles(poser.joints(), poser.axes(), degrees);
    const JointPoseResult r = poser.pose(pose);
    ASSERT_TRUE(r.V.allFinite());
    ASSERT_EQ(r.rigV.rows(), r.V.rows());
    const double posed = meanJointError(r);
    const Points rest = placeOnJoints(model(), poser.rest(), r.joints);
    const double still = (model().jointRegressor * rest - r.joints).rowwise().norm().mean();
    EXPECT_LT(posed, 0.5 * still) << degrees.begin()->first;
    // The mesh is nearer the rig's own pose than the rest is.
    EXPECT_LT(rigidAlignedError(r.V, r.rigV).mean, 0.5 * rigidAlignedError(rest, r.rigV).mean);
  }
}

TEST(JointPose, TheRootsRotationAndTranslationMoveTheMeshRigidly) {
  JointPoser poser(model(), templateRig());
  SkeletonPose pose = poseFromAngles(poser.joints(), poser.axes(), {{"elbow_l", {70, 10, 0}}});
  for (const bool refine : {true, false}) {
    JointPoseOptions o;
    o.refine = refine;
    const JointPoseResult a = poser.pose(pose, o);
    SkeletonPose moved = pose;
    const Eigen::Matrix3d R = rotation(0.7, {0.2, 1.0, -0.3});
    moved.local[0] = R;
    moved.rootTranslation = Eigen::Vector3d(0.3, -0.1, 0.5);
    const JointPoseResult b = poser.pose(moved, o);
    // x' = R (x - c) + c + t about the root joint c.
    const Eigen::RowVector3d c = poser.joints().rest.row(0);
    const Points expected =
        ((a.V.rowwise() - c) * R.transpose()).rowwise() + (c + moved.rootTranslation.transpose());
    EXPECT_LT((b.V - expected).rowwise().norm().maxCoeff(), 1e-6) << refine;
  }
}

TEST(JointPose, TheDraftIsTheThetaMlpsBeta) {
  JointPoser poser(model(), templateRig());
  const SkeletonPose pose = poseFromAngles(poser.joints(), poser.axes(), {{"knee_l", {90, 0, 0}}});
  JointPoseOptions o;
  o.refine = false;
  const JointPoseResult r = poser.pose(pose, o);
  EXPECT_FALSE(r.refined);
  EXPECT_TRUE(r.rigV.size() == 0);
  ModelParams expected;
  thetaToBeta(model(), Eigen::VectorXd(), thetaOfPose(model(), pose), expected);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) EXPECT_EQ(r.params.beta[k][g], expected.beta[k][g]);
  // Placed on the skeleton: the evaluated mesh moved rigidly, edge lengths kept.
  const Points raw = evaluateModel(model(), r.params);
  const Eigen::Index a = model().edges(0, 0), b = model().edges(0, 1);
  EXPECT_NEAR((r.V.row(a) - r.V.row(b)).norm(), (raw.row(a) - raw.row(b)).norm(), 1e-9);
}

TEST(JointPose, RejectsPosesOfAnotherSkeletonAndModelsOfAnotherRig) {
  JointPoser poser(model(), templateRig());
  SkeletonPose wrong;
  wrong.local.assign(3, Eigen::Matrix3d::Identity());
  testfiles::expectError([&] { poser.pose(wrong); }, {"joint pose", "3 joint rotations"});
  SkeletonPose nan = anglePose({});
  nan.local[5](0, 0) = NAN;
  testfiles::expectError([&] { poser.pose(nan); }, {"joint pose", "not finite"});
  PanoManModel other = model();
  other.jointNames[3] = "spine9";
  testfiles::expectError([&] { JointPoser p(other, templateRig()); }, {"skeleton"});
}

TEST(JointPose, TheEvaluationReportsEveryKey) {
  JointPosingOptions o;
  o.quick = true;
  const JointPosingReport r = evaluateJointPosing(model(), templateRig(), o);
  EXPECT_EQ(r.poses, 3);
  EXPECT_TRUE(r.hasDraft);
  EXPECT_GT(r.restJointMeanMm, 0);
  // Refining can only help on a model whose components are the rig's poses.
  EXPECT_LE(r.refined.jointMeanMm, r.restJointMeanMm);
  EXPECT_LE(r.refined.jointMeanMm, r.refined.jointMaxMm);
  EXPECT_LE(r.rigJointMeanMm, r.rigJointMaxMm);
  // Mirroring twice gives the pose back (the beta mirror is an involution).
  EXPECT_LT(r.mirrorTwiceMaxMm, 0.5);
  EXPECT_GT(r.mirrorThetaMeanMm, 0);
  const nlohmann::json j = toJson(r);
  for (const char* key :
       {"joint_pose_joint_mm", "joint_pose_joint_max_mm", "joint_pose_vertex_mm",
        "joint_pose_draft_joint_mm", "joint_pose_draft_vertex_mm", "joint_pose_rig_joint_mm",
        "joint_pose_rig_joint_max_mm", "mirror_theta_mm", "mirror_beta_mm", "mirror_twice_max_mm"})
    EXPECT_TRUE(j.at(key).is_number()) << key;
  for (const char* key : {"joint_pose_joint_max_name", "joint_pose_rig_joint_max_name"}) {
    const std::string name = j.at(key).get<std::string>();
    EXPECT_NE(std::find(model().jointNames.begin(), model().jointNames.end(), name),
              model().jointNames.end())
        << key << " " << name;
  }
}

// Bent far, the rig's own body puts the elbow's and the knee's regressed joints off the
// skeleton's; a reach moves the joint stage's targets towards the skeleton, so the worst joint
// comes nearer to where the rotations put it, and a reach larger than every offset changes
// nothing.
TEST(JointPose, AReachPullsTheWorstJointTowardsTheSkeleton) {
  JointPoser poser(model(), templateRig());
  const SkeletonPose pose = poseFromAngles(poser.joints(), poser.axes(),
                                           {{"elbow_l", {125, 0, 0}}, {"knee_l", {120, 0, 0}}});
  const auto worst = [&](const JointPoseResult& r) {
    return (model().jointRegressor * r.V - r.joints).rowwise().norm().maxCoeff();
  };
  const JointPoseResult plain = poser.pose(pose);
  const double rigWorst =
      (model().jointRegressor * plain.rigV - plain.joints).rowwise().norm().maxCoeff();
  ASSERT_GT(rigWorst, 0.005) << "the test needs a regressed joint off the skeleton's";
  JointPoseOptions reach;
  reach.targetReach_m = 0.002;
  const JointPoseResult pulled = poser.pose(pose, reach);
  ASSERT_TRUE(pulled.V.allFinite());
  EXPECT_LT(worst(pulled), worst(plain));
  reach.targetReach_m = 10.0;
  EXPECT_EQ((poser.pose(pose, reach).V - plain.V).norm(), 0.0);
}

TEST(JointPose, EachJointStageBringsTheRegressedJointsNearer) {
  JointPoser poser(model(), templateRig());
  const SkeletonPose pose = poseFromAngles(poser.joints(), poser.axes(),
                                           {{"elbow_l", {65, 20, 0}}, {"knee_l", {70, 0, 0}}});
  JointPoseOptions none;
  none.jointStage = JointStage::None;
  const JointPoseResult plain = poser.pose(pose, none);
  EXPECT_EQ(plain.jointIterations, 0);
  for (const JointStage stage : {JointStage::Bones, JointStage::Shell}) {
    JointPoseOptions o;
    o.jointStage = stage;
    if (stage == JointStage::Shell) o.jointIterations = 1;  // seconds per step on the template
    const JointPoseResult r = poser.pose(pose, o);
    ASSERT_TRUE(r.V.allFinite());
    EXPECT_GT(r.jointIterations, 0);
    EXPECT_LT(meanJointError(r), meanJointError(plain)) << static_cast<int>(stage);
    // The beta is the refined one either way: the stage moves the mesh, not the parameters.
    for (int g = 0; g < kModelGroups; ++g)
      EXPECT_EQ(r.params.beta[kKindRa][g], plain.params.beta[kKindRa][g]);
  }
  // No iterations: no stage.
  JointPoseOptions zero;
  zero.jointIterations = 0;
  EXPECT_EQ((poser.pose(pose, zero).V - plain.V).norm(), 0.0);
}

TEST(JointPose, AForearmMovedRigidlyKeepsItsWholeCrossSection) {
  // The section measure of a bent arm crosses the rest forearm between its rest joints and the
  // posed one between its posed joints: a rigid motion of the body keeps every section.
  const TemplateRig& rig = templateRig();
  const Joints& J = rig.skin.joints;
  const auto joint = [&](const char* name) {
    return static_cast<Eigen::Index>(std::find(J.names.begin(), J.names.end(), name) -
                                     J.names.begin());
  };
  const Eigen::Index elbow = joint("elbow_l"), wrist = joint("wrist_l");
  const Eigen::Matrix3d R = rotation(1.2, {0.3, -1.0, 0.4});
  const Eigen::RowVector3d t(0.4, 0.1, -0.7);
  const Points moved = (rig.mesh.V * R.transpose()).rowwise() + t;
  const Points movedJ = (J.rest * R.transpose()).rowwise() + t;
  EXPECT_NEAR(forearmAreaRatio(rig.mesh.V, moved, rig.mesh.F, J.rest.row(elbow).transpose(),
                               J.rest.row(wrist).transpose(), movedJ.row(elbow).transpose(),
                               movedJ.row(wrist).transpose()),
              1.0, 1e-9);
  // The one-plane form (for a twist in place) sees the moved forearm elsewhere.
  EXPECT_GT(std::abs(forearmAreaRatio(rig.mesh.V, moved, rig.mesh.F, movedJ.row(elbow).transpose(),
                                      movedJ.row(wrist).transpose()) -
                     1.0),
            0.01);
}
