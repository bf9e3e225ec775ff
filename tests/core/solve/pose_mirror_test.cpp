// Mirroring poses (core/solve/pose_mirror.h): the edge map, RL / RA under reflection, and the
// beta mirror on models of the real template.
#include "core/solve/pose_mirror.h"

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

const std::vector<int>& vertexMirror() {
  static const std::vector<int> m = mirrorMap(templateRig().mesh.V);
  return m;
}

SkeletonPose anglePose(const std::map<std::string, Eigen::Vector3d>& degrees) {
  const Joints& joints = templateRig().skin.joints;
  return poseFromAngles(joints, jointAxes(joints), degrees);
}

Points skinned(const SkeletonPose& pose) {
  return skinMesh(templateRig().skin, templateRig().mesh.V, pose);
}

/// Body components of the rig's poses `poses` (RL / RA against the template), and
/// `others` random ones in each of the face and hand groups.
PanoManModel modelOf(const std::vector<SkeletonPose>& poses, int others = 2) {
  const TemplateRig& rig = templateRig();
  testmodel::SynthSizes sizes;
  sizes.k[kGroupBody] = static_cast<int>(poses.size());
  sizes.k[kGroupFace] = sizes.k[kGroupHand] = others;
  sizes.hidden = 0;
  sizes.coeffs = 0;
  sizes.betaNeutral = false;
  sizes.thetaHidden[0] = sizes.thetaHidden[1] = 0;
  PanoManModel m = testmodel::syntheticModel(rig.mesh, sizes, 2);
  for (int k = 0; k < kModelKinds; ++k) {
    ModelComponents& c = m.components[k][kGroupBody];
    Eigen::MatrixXd cols(rig.topo.numEdges(), static_cast<Eigen::Index>(poses.size()));
    for (std::size_t j = 0; j < poses.size(); ++j) {
      const Rla x = computeRla(rig.topo, rig.mesh.V, skinned(poses[j]));
      cols.col(static_cast<Eigen::Index>(j)) = k == kKindRl ? x.rl : x.ra;
    }
    c.comp = cols.sparseView(1e-9, 1.0);
    c.mean.setZero();
  }
  return m;
}

}  // namespace

TEST(PoseMirror, ReflectingAMeshPermutesItsRlAndRa) {
  const TemplateRig& rig = templateRig();
  const std::vector<int> perm = mirrorEdgeMap(rig.topo, vertexMirror());
  for (std::size_t e = 0; e < perm.size(); ++e)
    ASSERT_EQ(perm[static_cast<std::size_t>(perm[e])], static_cast<int>(e));
  const Points V = skinned(anglePose({{"elbow_l", {80, 30, 0}}, {"knee_r", {60, 0, 0}}}));
  const Rla x = computeRla(rig.topo, rig.mesh.V, V);
  const Rla y =
      computeRla(rig.topo, mirrorMesh(rig.mesh.V, vertexMirror()), mirrorMesh(V, vertexMirror()));
  for (std::size_t e = 0; e < perm.size(); ++e) {
    const auto ei = static_cast<Eigen::Index>(e), pe = static_cast<Eigen::Index>(perm[e]);
    ASSERT_NEAR(y.rl[ei], x.rl[pe], 1e-9) << e;
    ASSERT_NEAR(y.ra[ei], x.ra[pe], 1e-9) << e;
  }
  testfiles::expectError([&] { mirrorEdgeMap(rig.topo, std::vector<int>(3, 0)); },
                         {"mirror", "3 entries"});
}

TEST(PoseMirror, MirroringBetaTwiceGivesItBack) {
  const PanoManModel m =
      modelOf({anglePose({{"elbow_l", {60, 0, 0}}}), anglePose({{"knee_l", {70, 0, 0}}}),
               anglePose({{"shoulder_r", {0, 40, 20}}})});
  const BetaMirror mirror(m, vertexMirror());
  EXPECT_LT(mirror.involutionError(), 1e-8);
  EXPECT_GT(mirror.spanAsymmetry(), 0.1);  // no component has its mirror image in the span
  ModelParams p = neutralParams(m);
  std::mt19937 rng(3);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      p.beta[k][g] = testmodel::randomDense(p.beta[k][g].size(), 1, 0.7, rng);
  const ModelParams twice = mirror.mirror(mirror.mirror(p));
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      EXPECT_LT((twice.beta[k][g] - p.beta[k][g]).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(PoseMirror, ASymmetricSpanMirrorsTheMeshExactly) {
  // Components of the left elbow and of its mirror image: the beta of a left elbow bend
  // mirrors onto the right elbow's.
  const SkeletonPose left = anglePose({{"elbow_l", {70, 0, 0}}});
  const SkeletonPose right = mirrorSkeletonPose(left, templateRig().skin.joints.names);
  const PanoManModel m = modelOf({left, right}, 0);
  const BetaMirror mirror(m, vertexMirror());
  // The rig is mirror-symmetric to within its weights' rounding.
  EXPECT_LT(mirror.spanAsymmetry(), 0.05);
  ModelParams p = neutralParams(m);
  p.beta[kKindRl][kGroupBody] << 0.8, 0.1;
  p.beta[kKindRa][kGroupBody] << 0.8, 0.1;
  const ModelParams q = mirror.mirror(p);
  EXPECT_NEAR(q.beta[kKindRl][kGroupBody][0], 0.1, 0.05);
  EXPECT_NEAR(q.beta[kKindRl][kGroupBody][1], 0.8, 0.05);
  EXPECT_NEAR(q.beta[kKindRa][kGroupBody][1], 0.8, 0.05);
}
