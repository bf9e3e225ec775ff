#include "core/rig/mh_body.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/template_rig.h"

using namespace panoman;

namespace {

const std::string kAssets = PANOMAN_ASSETS_DIR;

const MakeHumanAssets& mh() {
  static const MakeHumanAssets a = loadMakeHumanAssets(kAssets + "/makehuman");
  return a;
}
const TemplateRig& rig() {
  static const TemplateRig r = buildTemplateRig(kTemplatePath, kAssets);
  return r;
}
const MhBodyMaker& maker() {
  static const MhBodyMaker m(mh(), rig().mesh.V.col(1).minCoeff());
  return m;
}

std::string partner(const std::string& n) {
  if (n.ends_with("_l")) return n.substr(0, n.size() - 2) + "_r";
  if (n.ends_with("_r")) return n.substr(0, n.size() - 2) + "_l";
  return n;
}

}  // namespace

TEST(MhJointPairs, NameTemplateJointsAndCubesOnce) {
  std::set<std::string> joints, cubes;
  for (const MhJointPair& p : mhJointPairs()) {
    EXPECT_NO_THROW(rig().skeleton.index(p.joint)) << p.joint;
    EXPECT_GE(mh().base.groupIndex(p.cube), 0) << p.cube;
    EXPECT_TRUE(joints.insert(p.joint).second) << p.joint;
    EXPECT_TRUE(cubes.insert(p.cube).second) << p.cube;
  }
  // Every side's joint has its partner, and the 30 finger joints are there.
  int fingers = 0;
  for (const std::string& j : joints) {
    EXPECT_TRUE(joints.count(partner(j))) << j;
    fingers += isFingerJoint(j);
  }
  EXPECT_EQ(fingers, 30);
}

TEST(MhBodyMaker, DefaultHumanIsTheTemplateOnItsFloor) {
  const Points all = maker().macroVertices(MhMacroParameters{});
  const Points V = MhBodyMaker::body(all);
  ASSERT_EQ(V.rows(), rig().mesh.V.rows());
  // human.zae is the default human to half a millimetre (assets/makehuman/README.md).
  EXPECT_LT((V - rig().mesh.V).rowwise().norm().maxCoeff(), 1e-3);
  EXPECT_DOUBLE_EQ(V.col(1).minCoeff(), rig().mesh.V.col(1).minCoeff());
  // The cubes of the default human are mirror images of each other.
  const Points J = maker().pairJoints(all);
  const auto& pairs = mhJointPairs();
  for (std::size_t p = 0; p < pairs.size(); ++p)
    for (std::size_t q = 0; q < pairs.size(); ++q)
      if (pairs[q].joint == partner(pairs[p].joint)) {
        Eigen::RowVector3d m = J.row(static_cast<Eigen::Index>(q));
        m.x() = -m.x();
        EXPECT_LT((J.row(static_cast<Eigen::Index>(p)) - m).norm(), 2e-3) << pairs[p].joint;
      }
}

TEST(MhBodyMaker, EveryPersonStandsOnTheFloorAndDiffers) {
  std::mt19937_64 rng(3);
  const double floor = rig().mesh.V.col(1).minCoeff();
  for (int i = 0; i < 4; ++i) {
    MhPerson p;
    p.macro = sampleMhMacro(rng);
    const Points macro = MhBodyMaker::body(maker().macroVertices(p.macro));
    EXPECT_EQ(maker().personRest(p, rig().mesh.F, rig().skeleton, rig().skin.weights), macro);
    p.local = sampleMhLocalVariation(rng, 0.7);
    EXPECT_EQ(p.local.height, 0.0);
    const Points V = maker().personRest(p, rig().mesh.F, rig().skeleton, rig().skin.weights);
    ASSERT_TRUE(V.allFinite());
    EXPECT_NEAR(V.col(1).minCoeff(), floor, 1e-12);
    EXPECT_NEAR(macro.col(1).minCoeff(), floor, 1e-12);
    EXPECT_GT((V - macro).rowwise().norm().mean(), 1e-3);  // local variation shows
  }
}

TEST(MhMacroSampling, StaysInRangeAndTonesDownToTheDefault) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200; ++i) {
    const MhMacroParameters p = sampleMhMacro(rng);
    for (double v : {p.gender, p.age, p.muscle, p.weight, p.height, p.african, p.asian, p.caucasian}) {
      EXPECT_GE(v, 0.0);
      EXPECT_LE(v, 1.0);
    }
    EXPECT_NEAR(p.african + p.asian + p.caucasian, 1.0, 1e-12);
    const MhMacroParameters d = tonedMhMacro(p, 0), same = tonedMhMacro(p, 1);
    EXPECT_EQ(mhMacroTargetWeights(d), mhMacroTargetWeights(MhMacroParameters{}));
    EXPECT_NEAR(same.gender, p.gender, 1e-15);
    EXPECT_NEAR(same.height, p.height, 1e-15);
  }
  EXPECT_EQ(mhPersonVector(MhPerson{}).size(),
            static_cast<Eigen::Index>(mhPersonParameterNames().size()));
}

TEST(MhBoneJoints, FollowAnatomyAndMergeExtraBones) {
  const std::vector<int> j = mhBoneJoints(mh().skeleton, rig().skeleton);
  auto of = [&](const char* bone) {
    const int b = mh().skeleton.boneIndex(bone);
    EXPECT_GE(b, 0) << bone;
    return rig().skeleton.names[static_cast<std::size_t>(j[static_cast<std::size_t>(b)])];
  };
  EXPECT_EQ(of("upperarm01.L"), "shoulder_l");
  EXPECT_EQ(of("upperarm02.L"), "shoulder_l");  // the twist bone rides with its parent
  EXPECT_EQ(of("lowerarm02.R"), "elbow_r");
  EXPECT_EQ(of("finger1-1.R"), "thumb1_r");
  EXPECT_EQ(of("finger5-3.L"), "pinky3_l");
  EXPECT_EQ(of("metacarpal2.L"), "wrist_l");
  EXPECT_EQ(of("upperleg02.R"), "hip_r");
  EXPECT_EQ(of("toe3-2.L"), "toes_l");
  EXPECT_EQ(of("jaw"), "head");  // the face rig moves jaw and eyes
  EXPECT_EQ(of("eye.R"), "head");
  EXPECT_EQ(of("levator02.L"), "head");
  EXPECT_EQ(of("spine03"), "spine1");
  EXPECT_EQ(of("pelvis.L"), "pelvis");
}

TEST(MhSkinWeights, ArePartitionsOfUnityOnTheRightSide) {
  const auto& W = rig().skin.weights;  // mhSkinWeights, symmetrised
  ASSERT_EQ(W.rows(), rig().mesh.V.rows());
  const int jaw = rig().skeleton.index("jaw"), eye = rig().skeleton.index("eye_l");
  const int elbowL = rig().skeleton.index("elbow_l");
  for (int v = 0; v < W.outerSize(); ++v) {
    double sum = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it) {
      EXPECT_GT(it.value(), 0.0);
      EXPECT_NE(it.col(), jaw);
      EXPECT_NE(it.col(), eye);
      if (it.col() == elbowL && it.value() > 0.5) {
        EXPECT_GT(rig().mesh.V(v, 0), 0.1) << v;
      }
      sum += it.value();
    }
    ASSERT_NEAR(sum, 1.0, 1e-9) << v;
  }
  // A body vertex without a weight is refused.
  MhWeights empty;
  EXPECT_THROW(mhSkinWeights(empty, mh().skeleton, rig().skeleton, 10), Error);
}

TEST(MhJointRegressor, PosedBodiesKeepBentJointsOnTheSkeleton) {
  const Skeleton geometric = computeTemplateSkeleton(rig().mesh.V, rig().mesh.F);
  MhJointFitOptions o;
  o.people = 30;
  o.validationPeople = 12;
  o.posedPeople = 8;
  o.posesPerPerson = 4;
  MhJointFitReport report;
  const Skeleton fitted =
      fitMhJointRegressor(geometric, mh(), rig().mesh.V, rig().mesh.F, o, &report);
  EXPECT_NO_THROW(validateSkeleton(fitted, static_cast<int>(rig().mesh.V.rows()), "fitted"));
  const std::size_t n = report.joints.size();
  ASSERT_EQ(report.posedMm.size(), n);
  ASSERT_EQ(report.posedRestOnlyMm.size(), n);
  ASSERT_EQ(report.restOnlyMm.size(), n);
  double posed = 0, restOnly = 0;
  for (std::size_t j = 0; j < n; ++j) {
    // The rows fitted on rest bodies alone are among the choices (mu = 0), so the chosen row is
    // no worse on the sum of the two validation errors.
    EXPECT_LE(report.validationMm[j] + report.posedMm[j],
              report.restOnlyMm[j] + report.posedRestOnlyMm[j] + 1e-6)
        << report.joints[j];
    posed += report.posedMm[j];
    restOnly += report.posedRestOnlyMm[j];
  }
  // On posed bodies the fit never saw, bent joints stay much nearer the posed skeleton's.
  EXPECT_LT(posed, 0.5 * restOnly);
  const auto knee = std::find(report.joints.begin(), report.joints.end(), "knee_l");
  ASSERT_NE(knee, report.joints.end());
  const std::size_t k = static_cast<std::size_t>(knee - report.joints.begin());
  EXPECT_LT(report.posedMm[k], 0.5 * report.posedRestOnlyMm[k]);

  o.posedPeople = o.people + 1;  // more posed people than people
  EXPECT_THROW(fitMhJointRegressor(geometric, mh(), rig().mesh.V, rig().mesh.F, o), Error);
}

TEST(MhJointRegressor, FitsMakeHumansJointsBetterAndStaysAffineAndSymmetric) {
  const Skeleton geometric = computeTemplateSkeleton(rig().mesh.V, rig().mesh.F);
  MhJointFitOptions o;
  o.people = 40;
  o.validationPeople = 15;
  o.posedPeople = 0;  // rest bodies alone: the posed term has a test of its own
  MhJointFitReport report;
  const Skeleton fitted =
      fitMhJointRegressor(geometric, mh(), rig().mesh.V, rig().mesh.F, o, &report);
  EXPECT_NO_THROW(validateSkeleton(fitted, static_cast<int>(rig().mesh.V.rows()), "fitted"));
  ASSERT_EQ(report.joints.size(), report.validationMm.size());
  double before = 0, after = 0;
  for (std::size_t j = 0; j < report.joints.size(); ++j) {
    before += report.geometricMm[j];
    after += report.validationMm[j];
  }
  EXPECT_LT(after, 0.5 * before);  // on people the fit never saw
  // Left and right joints stay mirror images; joints without a MakeHuman partner keep their row.
  const Points J = regressJoints(fitted, rig().mesh.V), G = regressJoints(geometric, rig().mesh.V);
  for (int j = 0; j < fitted.numJoints(); ++j) {
    const int p = fitted.index(partner(fitted.names[static_cast<std::size_t>(j)]));
    EXPECT_NEAR(J(j, 0), -J(p, 0), 1e-6) << fitted.names[static_cast<std::size_t>(j)];
    EXPECT_NEAR(J(j, 1), J(p, 1), 1e-6);
  }
  for (const char* kept : {"pelvis", "spine2", "jaw", "toes_l"})
    EXPECT_LT((J.row(fitted.index(kept)) - G.row(fitted.index(kept))).norm(), 1e-12) << kept;
}
