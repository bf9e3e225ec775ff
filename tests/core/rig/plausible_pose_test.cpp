// Toning drawn poses down until the template's skin can take them (core/rig/plausible_pose.h).
#include "core/rig/plausible_pose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <utility>

#include "core/io/template_mesh.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/template_rig.h"

using namespace panoman;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

double angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

/// Swing and twist angles of joint j's rotation (twist about the bone to its twist child).
std::pair<double, double> swingTwist(const SkinningRig& skin, const SkeletonPose& pose, int j) {
  const Eigen::Matrix3d& R = pose.local[static_cast<std::size_t>(j)];
  const int c = skin.twistChild[static_cast<std::size_t>(j)];
  if (c < 0) return {angle(R), 0.0};
  const Eigen::Vector3d axis =
      (skin.joints.rest.row(c) - skin.joints.rest.row(j)).normalized().transpose();
  const Eigen::Quaterniond q(R);
  const double t = 2.0 * std::atan2(q.vec().dot(axis), q.w());
  return {angle(R * Eigen::AngleAxisd(-t, axis).toRotationMatrix()), std::abs(t)};
}

}  // namespace

TEST(PlausiblePose, AcceptedPosesPassAndToningOnlyShrinksRotations) {
  const TemplateRig& rig = templateRig();
  const std::vector<JointFrame> frames = anatomicalFrames(rig.skin.joints);
  int toned = 0, untouchedJointsOfTonedPoses = 0;
  for (int k = 0; k < 6; ++k) {
    std::mt19937_64 rng(100 + k);
    const SkeletonPose drawn = sampleBodyPose(rig.skin.joints, frames, rng);
    const PlausiblePose p = makePlausible(rig.topo, rig.mesh.V, rig.mesh.V, rig.skin, drawn);
    ASSERT_TRUE(p.ok) << "pose " << k;
    EXPECT_TRUE(skinCanTake(rig.topo, rig.mesh.V, p.V));
    EXPECT_LT((p.V - skinMesh(rig.skin, rig.mesh.V, p.pose)).cwiseAbs().maxCoeff(), 1e-12);
    // Toning shrinks each joint's swing and twist (their product may turn further than the
    // draw did, where the two had partly cancelled).
    for (int j = 0; j < static_cast<int>(drawn.local.size()); ++j) {
      const auto [s0, t0] = swingTwist(rig.skin, drawn, j);
      const auto [s1, t1] = swingTwist(rig.skin, p.pose, j);
      EXPECT_LE(s1, s0 + 1e-9) << rig.skin.joints.names[static_cast<std::size_t>(j)];
      EXPECT_LE(t1, t0 + 1e-9) << rig.skin.joints.names[static_cast<std::size_t>(j)];
    }
    if (p.attempts > 0) {
      ++toned;
      // Only the failing joints are toned: some rotated joints keep their drawn rotation.
      for (std::size_t j = 0; j < drawn.local.size(); ++j)
        if (angle(drawn.local[j]) > 0.1 &&
            (p.pose.local[j] - drawn.local[j]).cwiseAbs().maxCoeff() < 1e-9)
          ++untouchedJointsOfTonedPoses;
    }
  }
  EXPECT_GT(toned, 0);  // full draws on MakeHuman's weights do fail (what the toning is for)
  EXPECT_GT(untouchedJointsOfTonedPoses, 0);
}

TEST(PlausiblePose, ThePoseAtRestIsKeptAsItIs) {
  const TemplateRig& rig = templateRig();
  SkeletonPose rest;
  rest.local.assign(rig.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  const PlausiblePose p = makePlausible(rig.topo, rig.mesh.V, rig.mesh.V, rig.skin, rest);
  EXPECT_TRUE(p.ok);
  EXPECT_EQ(p.attempts, 0);
  EXPECT_LT((p.V - rig.mesh.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PlausiblePose, AttenuationScalesSwingAndTwistApart) {
  // The left elbow bent and twisted: a swing tone of 0 leaves the twist about the forearm, a
  // twist tone of 0 the bend.
  const TemplateRig& rig = templateRig();
  const int el = rig.skeleton.index("elbow_l"), wr = rig.skeleton.index("wrist_l");
  const Eigen::Vector3d axis =
      (rig.skin.joints.rest.row(wr) - rig.skin.joints.rest.row(el)).normalized().transpose();
  const Eigen::Vector3d hinge = axis.unitOrthogonal();
  SkeletonPose pose;
  pose.local.assign(rig.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d bend = Eigen::AngleAxisd(0.9, hinge).toRotationMatrix();
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(1.2, axis).toRotationMatrix();
  pose.local[static_cast<std::size_t>(el)] = bend * twist;
  JointTone tone(static_cast<Eigen::Index>(pose.local.size()));
  tone.swing[el] = 0;
  EXPECT_LT((attenuatedJoints(pose, tone, rig.skin).local[static_cast<std::size_t>(el)] - twist)
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  tone.swing[el] = 1;
  tone.twist[el] = 0;
  EXPECT_LT((attenuatedJoints(pose, tone, rig.skin).local[static_cast<std::size_t>(el)] - bend)
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
}
