// Joint frames, angles, limits and mirroring (core/rig/joint_angles.h) on the template skeleton.
#include "core/rig/joint_angles.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "core/io/template_mesh.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/template_rig.h"
#include "tests/support/files.h"

using namespace panoman;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

Eigen::Vector3d randomAngles(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> a(-170.0, 170.0), z(-85.0, 85.0);
  return {a(rng), a(rng), z(rng)};
}

int index(const Joints& j, const std::string& name) {
  return static_cast<int>(std::find(j.names.begin(), j.names.end(), name) - j.names.begin());
}

}  // namespace

TEST(JointAngles, FramesAreRotationsAndAnglesRoundTrip) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  ASSERT_EQ(axes.size(), joints.names.size());
  std::mt19937_64 rng(3);
  for (std::size_t j = 0; j < axes.size(); ++j) {
    const Eigen::Matrix3d& A = axes[j].axes;
    EXPECT_LT((A.transpose() * A - Eigen::Matrix3d::Identity()).norm(), 1e-12) << joints.names[j];
    EXPECT_NEAR(A.determinant(), 1.0, 1e-12) << joints.names[j];
    EXPECT_TRUE((axes[j].lower_deg.array() <= axes[j].upper_deg.array()).all());
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d d = randomAngles(rng);
      const Eigen::Matrix3d R = rotationFromAngles(axes[j], d);
      EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
      EXPECT_LT((anglesFromRotation(axes[j], R) - d).norm(), 1e-8) << joints.names[j];
    }
    EXPECT_LT(anglesFromRotation(axes[j], Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(JointAngles, EachAngleTurnsAboutItsOwnAxis) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  for (std::size_t j = 0; j < axes.size(); ++j)
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[k] = 30.0;
      const Eigen::AngleAxisd aa(rotationFromAngles(axes[j], d));
      EXPECT_NEAR(aa.angle(), std::numbers::pi / 6, 1e-9);
      EXPECT_LT((aa.axis() - axes[j].axes.col(k)).norm(), 1e-9) << joints.names[j] << " " << k;
    }
  // The twist axis runs along the left forearm, towards the wrist.
  const int el = index(joints, "elbow_l"), wr = index(joints, "wrist_l");
  const Eigen::Vector3d bone = (joints.rest.row(wr) - joints.rest.row(el)).transpose().normalized();
  EXPECT_GT(axes[static_cast<std::size_t>(el)].axes.col(1).dot(bone), 0.999);
}

TEST(JointAngles, TheSameAnglesOnBothSidesAreMirrorImages) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<int> partner = jointMirrorMap(joints.names);
  std::mt19937_64 rng(5);
  int pairs = 0;
  for (std::size_t j = 0; j < axes.size(); ++j) {
    const auto p = static_cast<std::size_t>(partner[j]);
    EXPECT_EQ(partner[p], static_cast<int>(j));
    if (p == j) continue;
    ++pairs;
    EXPECT_EQ(axes[j].lower_deg, axes[p].lower_deg);
    EXPECT_EQ(axes[j].upper_deg, axes[p].upper_deg);
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d d = randomAngles(rng);
      // The template skeleton is mirror-symmetric to the precision of assets/skeleton.json.
      EXPECT_LT(
          (mirrorRotation(rotationFromAngles(axes[j], d)) - rotationFromAngles(axes[p], d)).norm(),
          1e-4)
          << joints.names[j];
    }
  }
  EXPECT_EQ(pairs, 2 * 24);  // per side: eye, clavicle to wrist, 15 finger joints, hip to toes
}

TEST(JointAngles, MirroringAPoseTwiceGivesItBackAndMirrorsTheJoints) {
  const Joints& joints = templateRig().skin.joints;
  std::mt19937_64 rng(8);
  SkeletonPose pose = sampleBodyPose(joints, anatomicalFrames(joints), rng);
  pose.rootTranslation = Eigen::Vector3d(0.1, -0.2, 0.3);
  const SkeletonPose once = mirrorSkeletonPose(pose, joints.names);
  const SkeletonPose twice = mirrorSkeletonPose(once, joints.names);
  for (std::size_t j = 0; j < pose.local.size(); ++j)
    EXPECT_LT((twice.local[j] - pose.local[j]).norm(), 1e-14);
  EXPECT_EQ(twice.rootTranslation, pose.rootTranslation);
  // On the symmetric skeleton the mirrored pose puts every joint at the mirror image of its
  // partner's place.
  const Points a = posedJoints(joints, pose), b = posedJoints(joints, once);
  const std::vector<int> partner = jointMirrorMap(joints.names);
  for (Eigen::Index j = 0; j < a.rows(); ++j) {
    Eigen::RowVector3d m = a.row(partner[static_cast<std::size_t>(j)]);
    m.x() = -m.x();
    EXPECT_LT((b.row(j) - m).norm(), 1e-4) << joints.names[static_cast<std::size_t>(j)];
  }
  testfiles::expectError([&] { mirrorSkeletonPose(SkeletonPose{}, joints.names); },
                         {"mirror", "0 joint rotations"});
}

TEST(JointAngles, PoseFromAnglesClampsToTheLimitsAndRejectsUnknownJoints) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const int el = index(joints, "elbow_l");
  const JointAxes& a = axes[static_cast<std::size_t>(el)];
  const SkeletonPose pose = poseFromAngles(joints, axes, {{"elbow_l", {400.0, 0.0, 0.0}}});
  const Eigen::Vector3d got = anglesFromRotation(a, pose.local[static_cast<std::size_t>(el)]);
  EXPECT_NEAR(got.x(), a.upper_deg.x(), 1e-9);
  for (std::size_t j = 0; j < pose.local.size(); ++j)
    if (static_cast<int>(j) != el) {
      EXPECT_EQ(pose.local[j], Eigen::Matrix3d::Identity());
    }
  testfiles::expectError(
      [&] {
        poseFromAngles(joints, axes, {{"elbow_x", {1, 2, 3}}});
      },
      {"unknown joint", "elbow_x"});
  testfiles::expectError(
      [&] {
        poseFromAngles(joints, axes, {{"knee_l", {NAN, 0, 0}}});
      },
      {"knee_l", "finite"});
}

TEST(JointAngles, ParsesJointArgumentsAndRejectsMalformedOnes) {
  const auto [name, d] = parseJointAngles("elbow_l=90,-10.5,2e1", "--joint");
  EXPECT_EQ(name, "elbow_l");
  EXPECT_EQ(d, Eigen::Vector3d(90, -10.5, 20));
  for (const std::string bad : {"elbow_l", "=1,2,3", "elbow_l=1,2", "elbow_l=1,2,3,4",
                                "elbow_l=a,b,c", "elbow_l=1,,3", "elbow_l=1,2,3 ", "knee=inf,0,0"})
    testfiles::expectError([&] { parseJointAngles(bad, "--joint"); }, {"--joint", "NAME=x,y,z"});
}
