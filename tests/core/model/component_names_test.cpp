// Names of the body and hand components (core/model/component_names.h), on the real template:
// components made of the rig's own poses of single joints are named after those joints.
#include "core/model/component_names.h"

#include <gtest/gtest.h>

#include "core/geometry/rla.h"
#include "core/io/template_mesh.h"
#include "core/rig/joint_angles.h"
#include "core/rig/template_rig.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"

using namespace panoman;

namespace {

const TemplateRig& templateRig() {
  static const TemplateRig rig = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return rig;
}

/// Body components: the rig's poses of the left elbow and the right knee; hand components: the
/// right index finger's middle joint. Each column is the pose's RL (rl) or RA (ra), Eq. 1.
PanoManModel jointPoseModel() {
  const TemplateRig& rig = templateRig();
  const Joints& joints = rig.skin.joints;
  const auto pose = [&](const char* joint, const Eigen::Vector3d& deg) {
    return poseFromAngles(joints, jointAxes(joints), {{joint, deg}});
  };
  testmodel::SynthSizes sizes;
  sizes.k[kGroupBody] = 2;
  sizes.k[kGroupHand] = 1;
  sizes.hidden = 0;
  sizes.coeffs = 0;
  PanoManModel m = testmodel::syntheticModel(rig.mesh, sizes, 3);
  const std::vector<SkeletonPose> body = {pose("elbow_l", {100, 0, 0}),
                                          pose("knee_r", {90, 0, 0})};
  const std::vector<SkeletonPose> hand = {pose("index2_r", {80, 0, 0})};
  for (int k = 0; k < kModelKinds; ++k)
    for (const auto& [g, poses] : {std::pair{kGroupBody, body}, std::pair{kGroupHand, hand}}) {
      Eigen::MatrixXd cols(rig.topo.numEdges(), static_cast<Eigen::Index>(poses.size()));
      for (std::size_t j = 0; j < poses.size(); ++j) {
        const Rla x = computeRla(rig.topo, rig.mesh.V, skinMesh(rig.skin, rig.mesh.V, poses[j]));
        cols.col(static_cast<Eigen::Index>(j)) = k == kKindRl ? x.rl : x.ra;
      }
      m.components[k][g].comp = cols.sparseView(1e-9, 1.0);
    }
  m.jointNames = rig.skeleton.names;
  m.jointParents = rig.skeleton.parents;
  return m;
}

}  // namespace

TEST(ComponentNames, JointsAndSegmentsReadAsArtistsSayThem) {
  EXPECT_EQ(jointDisplayName("elbow_l"), "left elbow");
  EXPECT_EQ(jointDisplayName("index2_r"), "right index 2");
  EXPECT_EQ(jointDisplayName("spine1"), "spine 1");
  EXPECT_EQ(jointDisplayName("neck"), "neck");
  EXPECT_EQ(segmentDisplayName("elbow_l"), "left forearm");
  EXPECT_EQ(segmentDisplayName("knee_r"), "right shin");
  EXPECT_EQ(segmentDisplayName("thumb3_l"), "left thumb 3");
}

TEST(ComponentNames, AJointsOwnPoseIsNamedAfterThatJoint) {
  const PanoManModel m = jointPoseModel();
  const std::vector<ComponentName> names = nameComponents(m, templateRig().skin);
  // rl then ra, body then hand: body.rl.0, body.rl.1, body.ra.0, body.ra.1, hand.rl.0, hand.ra.0.
  ASSERT_EQ(names.size(), 6u);
  std::map<std::string, ComponentName> byId;
  for (const ComponentName& n : names) byId[n.id] = n;
  EXPECT_EQ(byId.at("body.ra.0").region, "left elbow");
  EXPECT_EQ(byId.at("body.ra.1").region, "right knee");
  EXPECT_EQ(byId.at("body.ra.0").action, "bend");
  EXPECT_EQ(byId.at("body.rl.0").action, "stretch");
  EXPECT_NE(byId.at("hand.ra.0").region.find("right index"), std::string::npos)
      << byId.at("hand.ra.0").region;
  EXPECT_EQ(byId.at("body.ra.0").label(), "body.ra.0 · left elbow · bend");
}

TEST(ComponentNames, RejectsWeightsOfAnotherMesh) {
  const PanoManModel m = jointPoseModel();
  SkinningRig wrong = templateRig().skin;
  wrong.weights.resize(10, wrong.weights.cols());
  testfiles::expectError([&] { nameComponents(m, wrong); }, {"component names", "10 by"});
}
