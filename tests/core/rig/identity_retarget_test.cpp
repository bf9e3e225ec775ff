// Identities and motion-capture retargeting on the real template rig.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <filesystem>
#include <random>

#include "core/base/error.h"
#include "core/io/bvh.h"
#include "core/io/template_mesh.h"
#include "core/rig/identity.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/retarget.h"
#include "core/rig/template_rig.h"

using namespace panoman;

namespace {

struct Fixture : ::testing::Test {
  static void SetUpTestSuite() {
    rig = new TemplateRig(buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR));
  }
  static void TearDownTestSuite() { delete rig; }
  static TemplateRig* rig;
};
TemplateRig* Fixture::rig = nullptr;

}  // namespace

TEST_F(Fixture, TheZeroIdentityIsTheTemplate) {
  const IdentityGenerator gen(rig->mesh.V, rig->mesh.F, rig->skin.joints, rig->skin.weights);
  const auto id = gen.make(IdentityParams{});
  EXPECT_LT((id.V - rig->mesh.V).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((id.joints - rig->skin.joints.rest).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(Fixture, SampledIdentitiesAreSymmetricFiniteAndHumanSized) {
  const IdentityGenerator gen(rig->mesh.V, rig->mesh.F, rig->skin.joints, rig->skin.weights);
  const std::vector<int> mirror = mirrorMap(rig->mesh.V);
  std::mt19937_64 rng(17);
  for (int k = 0; k < 6; ++k) {
    const auto id = gen.make(sampleIdentity(rng));
    ASSERT_TRUE(id.V.allFinite());
    double asym = 0;
    for (Eigen::Index v = 0; v < id.V.rows(); ++v) {
      Eigen::RowVector3d m = id.V.row(mirror[v]);
      m.x() = -m.x();
      asym = std::max(asym, (id.V.row(v) - m).norm());
    }
    EXPECT_LT(asym, 1e-9);
    const double height = id.V.col(1).maxCoeff() - id.V.col(1).minCoeff();
    EXPECT_GT(height, 1.35);
    EXPECT_LT(height, 2.05);
    EXPECT_DOUBLE_EQ(id.V.col(1).minCoeff(), rig->mesh.V.col(1).minCoeff());  // on the floor
  }
}

TEST_F(Fixture, RetargetedMotionReproducesTheCaptureBoneDirections) {
  const std::string path = "/usr/share/assimp/models/BVH/01_01.bvh";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "assimp-testmodels is not installed";
  const BvhMotion motion = readBvh(path);
  const Retargeter retarget(motion, rig->skin.joints, retargetMapFor(motion, path), path);
  const Joints& J = rig->skin.joints;
  // Ours: elbow -> wrist; the capture's: LeftForeArm -> LeftHand, seen from its pelvis.
  const int elbow = rig->skeleton.index("elbow_l"), wrist = rig->skeleton.index("wrist_l");
  const int bElbow = motion.jointIndex("LeftForeArm"), bWrist = motion.jointIndex("LeftHand");
  const int bHips = motion.jointIndex("Hips");
  for (int f : {0, 500, 1200, 2000}) {
    const Points P = posedJoints(J, retarget.pose(f));
    const BvhPose b = forwardKinematics(motion, f);
    const Eigen::Vector3d ours = (P.row(wrist) - P.row(elbow)).transpose().normalized();
    const Eigen::Vector3d theirs = (b.rotations[bHips].transpose() *
                                    (b.positions.row(bWrist) - b.positions.row(bElbow)).transpose())
                                       .normalized();
    EXPECT_GT(ours.dot(theirs), 0.999) << "frame " << f;
  }
}

TEST(Retarget, AnUnknownJointIsNamed) {
  const BvhMotion m = parseBvh(
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
      " JOINT Tail\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
      "0 0 0 0 0 0\n",
      "tail.bvh");
  try {
    retargetMapFor(m, "tail.bvh");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'Tail'"), std::string::npos) << e.what();
  }
}

TEST_F(Fixture, SampledPosesAreRotations) {
  const auto frames = anatomicalFrames(rig->skin.joints);
  std::mt19937_64 rng(2);
  for (int k = 0; k < 5; ++k)
    for (const SkeletonPose& p : {sampleBodyPose(rig->skin.joints, frames, rng),
                                  sampleHandPose(rig->skin.joints, frames, rng)}) {
      ASSERT_EQ(p.local.size(), rig->skin.joints.names.size());
      for (const auto& R : p.local) {
        EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      }
      const SkeletonPose back = axisAngleToPose(poseToAxisAngle(p));
      for (size_t j = 0; j < p.local.size(); ++j)
        EXPECT_LT((back.local[j] - p.local[j]).cwiseAbs().maxCoeff(), 1e-9);
    }
}
