// IK handles (core/solve/ik_handle.h) on the template skeleton: a reachable target is met,
// the limits hold, what the handle does not drive stays, pinned feet stay, bad input is refused.
#include "core/solve/ik_handle.h"

#include <gtest/gtest.h>

#include <random>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/template_rig.h"
#include "tests/support/files.h"

using namespace panoman;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

int index(const Joints& j, const std::string& name) {
  return static_cast<int>(std::find(j.names.begin(), j.names.end(), name) - j.names.begin());
}

bool within(const JointAxes& a, const Eigen::Vector3d& d) {
  return (d.array() >= a.lower_deg.array() - 1e-9).all() &&
         (d.array() <= a.upper_deg.array() + 1e-9).all();
}

Points posed(const Joints& joints, const std::vector<JointAxes>& axes, const IkHandlePose& p) {
  SkeletonPose pose = poseFromAngles(joints, axes, p.degrees);
  pose.rootTranslation = p.rootTranslation;
  return posedJoints(joints, pose);
}

// A random pose of `chain`'s joints within their limits (and a random start elsewhere).
IkHandlePose randomPose(const Joints& joints, const std::vector<JointAxes>& axes,
                        const std::vector<int>& chain, std::mt19937_64& rng) {
  IkHandlePose p;
  for (int j : chain) {
    const JointAxes& a = axes[static_cast<std::size_t>(j)];
    Eigen::Vector3d d;
    for (int c = 0; c < 3; ++c) {
      // The inner 60 % of the range: a target a pose within the limits reaches.
      std::uniform_real_distribution<double> u(0.2, 0.8);
      d[c] = a.lower_deg[c] + u(rng) * (a.upper_deg[c] - a.lower_deg[c]);
    }
    p.degrees[joints.names[static_cast<std::size_t>(j)]] = d;
  }
  return p;
}

}  // namespace

TEST(IkHandle, TheTemplateHasSixHandles) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<IkHandle> handles = ikHandles(joints);
  for (const char* n : {"hand_l", "hand_r", "foot_l", "foot_r", "head", "pelvis"}) {
    const IkHandle* h = findIkHandle(handles, n);
    ASSERT_NE(h, nullptr) << n;
    for (int j : h->chain) {
      // Every chain joint is an ancestor of the handle's joint.
      bool above = false;
      for (int k = h->joint; k >= 0; k = joints.parents[static_cast<std::size_t>(k)])
        above = above || k == j;
      EXPECT_TRUE(above) << n << " " << joints.names[static_cast<std::size_t>(j)];
    }
  }
  EXPECT_TRUE(findIkHandle(handles, "pelvis")->moveRoot);
  EXPECT_EQ(findIkHandle(handles, "elbow_l"), nullptr);
  // A skeleton without arms has no hand handles.
  Joints trunk;
  trunk.names = {"pelvis", "spine1"};
  trunk.parents = {-1, 0};
  trunk.rest = Points::Zero(2, 3);
  EXPECT_EQ(findIkHandle(ikHandles(trunk), "hand_l"), nullptr);
  EXPECT_NE(findIkHandle(ikHandles(trunk), "pelvis"), nullptr);
}

TEST(IkHandle, ReachableTargetsAreMetWithinTheLimits) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<IkHandle> handles = ikHandles(joints);
  std::mt19937_64 rng(11);
  for (const char* n : {"hand_l", "hand_r", "foot_l", "foot_r", "head"}) {
    const IkHandle& h = *findIkHandle(handles, n);
    for (int trial = 0; trial < 10; ++trial) {
      // The target: where some pose within the limits puts the joint, so it can be reached.
      const IkHandlePose goal = randomPose(joints, axes, h.chain, rng);
      const Eigen::Vector3d target = posed(joints, axes, goal).row(h.joint).transpose();
      IkHandleOptions o;
      o.prior = 1e-4;  // a weak prior: the target decides
      o.iterations = 100;
      const IkHandleResult r = solveIkHandle(joints, axes, {}, h, target, o);
      EXPECT_LT(r.error_m, 2e-3) << n << " trial " << trial << " iterations " << r.iterations;
      EXPECT_NEAR((r.joints.row(h.joint).transpose() - target).norm(), r.error_m, 1e-12);
      for (const auto& [name, d] : r.pose.degrees)
        EXPECT_TRUE(within(axes[static_cast<std::size_t>(index(joints, name))], d)) << name;
    }
  }
}

TEST(IkHandle, OnlyTheChainMovesAndTheStartIsKept) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<IkHandle> handles = ikHandles(joints);
  const IkHandle& h = *findIkHandle(handles, "hand_l");
  IkHandlePose start;
  start.degrees["elbow_r"] = {60, 10, 0};
  start.degrees["knee_l"] = {30, 0, 0};
  start.degrees["wrist_l"] = {20, 0, 10};
  start.rootTranslation = {0.1, -0.05, 0.2};
  const Points before = posed(joints, axes, start);
  const Eigen::Vector3d target = before.row(h.joint).transpose() + Eigen::Vector3d(0.05, 0.15, 0.1);
  const IkHandleResult r = solveIkHandle(joints, axes, start, h, target);
  EXPECT_LT(r.error_m, (before.row(h.joint).transpose() - target).norm() / 4);
  // The joints outside the chain keep their angles, and every joint not below the chain its
  // place.
  for (const auto& [name, d] : start.degrees)
    if (name != "shoulder_l" && name != "elbow_l") {
      EXPECT_EQ(r.pose.degrees.at(name), d) << name;
    }
  EXPECT_EQ(r.pose.rootTranslation, start.rootTranslation);
  const int shoulder = index(joints, "shoulder_l");
  for (int j = 0; j < static_cast<int>(joints.names.size()); ++j) {
    bool below = false;
    for (int k = j; k >= 0; k = joints.parents[static_cast<std::size_t>(k)])
      below = below || (k == shoulder && j != shoulder);
    if (!below) {
      EXPECT_LT((r.joints.row(j) - before.row(j)).norm(), 1e-12) << joints.names[j];
    }
  }
  // No move asked, none made: the target where the joint is.
  const IkHandleResult same =
      solveIkHandle(joints, axes, start, h, before.row(h.joint).transpose());
  EXPECT_LT(same.error_m, 1e-9);
  for (const auto& [name, d] : start.degrees)
    EXPECT_LT((same.pose.degrees.at(name) - d).norm(), 1e-6);
}

TEST(IkHandle, PinnedFeetStayWhenThePelvisMoves) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<IkHandle> handles = ikHandles(joints);
  const IkHandle& h = *findIkHandle(handles, "pelvis");
  const int ankleL = index(joints, "ankle_l"), ankleR = index(joints, "ankle_r");
  const Points before = posed(joints, axes, {});
  // Crouch: the pelvis 12 cm down and 4 cm back.
  const Eigen::Vector3d target = before.row(0).transpose() + Eigen::Vector3d(0, -0.12, -0.04);
  IkHandleOptions pinned;
  pinned.pinnedAnkles = {ankleL, ankleR};
  const IkHandleResult r = solveIkHandle(joints, axes, {}, h, target, pinned);
  EXPECT_LT(r.error_m, 5e-3);
  EXPECT_LT(r.pinError_m, 5e-3);
  EXPECT_LT((r.joints.row(ankleL) - before.row(ankleL)).norm(), 5e-3);
  EXPECT_GT(r.pose.degrees.at("knee_l").x(), 10.0);  // the knees bend to keep the feet
  EXPECT_GT(r.pose.degrees.at("knee_r").x(), 10.0);
  // Unpinned, the whole body moves with the pelvis and no joint turns.
  const IkHandleResult free = solveIkHandle(joints, axes, {}, h, target);
  EXPECT_LT(free.error_m, 1e-6);
  EXPECT_TRUE(free.pose.degrees.empty());
  EXPECT_LT((free.joints.row(ankleL) - before.row(ankleL) -
             (target - before.row(0).transpose()).transpose())
                .norm(),
            1e-9);
  // A hand drag with the feet pinned does not touch the legs.
  const IkHandle& hand = *findIkHandle(handles, "hand_r");
  const IkHandleResult rh =
      solveIkHandle(joints, axes, {}, hand,
                    before.row(hand.joint).transpose() + Eigen::Vector3d(0, 0.2, 0.1), pinned);
  EXPECT_FALSE(rh.pose.degrees.count("knee_l"));
  EXPECT_EQ(rh.pinError_m, 0.0);
}

TEST(IkHandle, BadInputIsRefused) {
  const Joints& joints = templateRig().skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<IkHandle> handles = ikHandles(joints);
  const IkHandle& h = *findIkHandle(handles, "hand_l");
  const Eigen::Vector3d nan(std::nan(""), 0, 0);
  EXPECT_THROW(solveIkHandle(joints, axes, {}, h, nan), Error);
  std::vector<JointAxes> fewer(axes.begin(), axes.end() - 1);
  EXPECT_THROW(solveIkHandle(joints, fewer, {}, h, Eigen::Vector3d::Zero()), Error);
  IkHandle bad = h;
  bad.joint = 1000;
  EXPECT_THROW(solveIkHandle(joints, axes, {}, bad, Eigen::Vector3d::Zero()), Error);
  IkHandle none;
  none.name = "none";
  none.joint = 3;
  EXPECT_THROW(solveIkHandle(joints, axes, {}, none, Eigen::Vector3d::Zero()), Error);
  IkHandlePose start;
  start.degrees["no_such_joint"] = {0, 0, 0};
  EXPECT_THROW(solveIkHandle(joints, axes, start, h, Eigen::Vector3d::Zero()), Error);
  IkHandleOptions o;
  o.pinnedAnkles = {-2};
  EXPECT_THROW(solveIkHandle(joints, axes, {}, h, Eigen::Vector3d::Zero(), o), Error);
}
