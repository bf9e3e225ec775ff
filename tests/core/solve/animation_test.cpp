// The motion export's parts: retargeting and resampling a clip (CMU and MakeHuman's Z-up BVHs),
// the cumulative morph-target animation and its error bound, the fold measure, the rig export's
// skinning and influence limit.
#include "core/solve/animation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/io/bvh.h"
#include "core/io/template_mesh.h"
#include "core/rig/eyes.h"
#include "core/rig/fold_free.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/retarget.h"
#include "core/rig/template_rig.h"
#include "core/solve/rig_export.h"
#include "tests/support/files.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

namespace {

const TemplateRig& rig() {
  static const TemplateRig r = buildTemplateRig(kTemplatePath, PANOMAN_ASSETS_DIR);
  return r;
}

const std::string kCmuClip = "/usr/share/assimp/models/BVH/01_01.bvh";

}  // namespace

TEST(Animation, ResamplingKeepsTheClipsFramesAtItsOwnRateAndThinsThemOut) {
  const BvhMotion motion = readBvh(kCmuClip);
  ClipOptions o;
  o.first = 10;
  o.end = 130;
  const Clip own = retargetClip(motion, rig().skin.joints, kCmuClip, o);
  ASSERT_EQ(own.poses.size(), 120u);
  const Retargeter r(motion, rig().skin.joints, retargetMapFor(motion, kCmuClip), kCmuClip);
  for (int k : {0, 57, 119}) {
    const SkeletonPose p = r.pose(10 + k);
    for (std::size_t j = 0; j < p.local.size(); ++j)
      EXPECT_LT((own.poses[static_cast<std::size_t>(k)].local[j] - p.local[j]).norm(), 1e-9)
          << k << " " << j;
  }
  o.fps = 1 / motion.frameTime_s / 4;  // a quarter of the rate: every fourth frame
  const Clip quarter = retargetClip(motion, rig().skin.joints, kCmuClip, o);
  ASSERT_EQ(quarter.poses.size(), 30u);  // frames 10, 14, ..., 126
  EXPECT_NEAR(quarter.sourceFrame.back(), 126, 1e-9);
  EXPECT_NEAR(quarter.fps, o.fps, 1e-12);
  for (std::size_t j = 0; j < quarter.poses[5].local.size(); ++j)
    EXPECT_LT((quarter.poses[5].local[j] - own.poses[20].local[j]).norm(), 1e-9);
  // Half-way between two frames: each rotation between theirs.
  o.fps = 1 / motion.frameTime_s * 2;
  const Clip twice = retargetClip(motion, rig().skin.joints, kCmuClip, o);
  EXPECT_EQ(twice.poses.size(), 239u);
  for (std::size_t j = 0; j < twice.poses[1].local.size(); ++j) {
    const Eigen::AngleAxisd ab(own.poses[0].local[j].transpose() * own.poses[1].local[j]);
    const Eigen::AngleAxisd am(own.poses[0].local[j].transpose() * twice.poses[1].local[j]);
    EXPECT_NEAR(am.angle(), ab.angle() / 2, 1e-6) << j;
  }
  // The root travels from where it starts, in metres of our body's stride.
  EXPECT_EQ(own.rootTravel.row(0).norm(), 0);
  EXPECT_GT(own.rootTravel.rowwise().norm().maxCoeff(), 0.05);
  EXPECT_LT(own.rootTravel.rowwise().norm().maxCoeff(), 5);
}

TEST(Animation, RejectsFrameRangesOutsideTheClipAndBadText) {
  const BvhMotion motion = readBvh(kCmuClip);
  ClipOptions o;
  o.first = 5;
  o.end = motion.frameCount() + 1;
  EXPECT_THROW(retargetClip(motion, rig().skin.joints, kCmuClip, o), Error);
  o.end = 5;
  EXPECT_THROW(retargetClip(motion, rig().skin.joints, kCmuClip, o), Error);
  o.end = 10;
  o.fps = -1;
  EXPECT_THROW(retargetClip(motion, rig().skin.joints, kCmuClip, o), Error);
  for (const char* bad : {"", "5", "a:b", "10:5", "3:3", "-1:4", "1:2:3"}) {
    ClipOptions p;
    EXPECT_THROW(parseFrameRange(bad, "--frames", p), Error) << bad;
  }
  ClipOptions p;
  parseFrameRange("0:600", "--frames", p);
  EXPECT_EQ(p.first, 0);
  EXPECT_EQ(p.end, 600);
  parseFrameRange("7:", "--frames", p);
  EXPECT_EQ(p.first, 7);
  EXPECT_EQ(p.end, -1);
}

TEST(Animation, MakeHumansZUpTPoseRetargetsToLevelArmsOnTheRightSides) {
  const std::string clip = std::string(PANOMAN_ASSETS_DIR) + "/makehuman/poses/tpose.bvh";
  const BvhMotion motion = readBvh(clip);
  const Joints& joints = rig().skin.joints;
  const Clip c = retargetClip(motion, joints, clip, {});
  ASSERT_EQ(c.poses.size(), 1u);
  const Points P = posedJoints(joints, c.poses[0]);
  const auto at = [&](const char* name) {
    return Eigen::Vector3d(P.row(rig().skeleton.index(name)).transpose());
  };
  // A T-pose: the forearms level (the template's A-pose arms hang), the left one at +x.
  for (const auto& [shoulder, wrist, sign] :
       {std::tuple{"shoulder_l", "wrist_l", 1.0}, std::tuple{"shoulder_r", "wrist_r", -1.0}}) {
    const Eigen::Vector3d arm = (at(wrist) - at(shoulder)).normalized();
    EXPECT_GT(sign * arm.x(), 0.95) << shoulder << " " << arm.transpose();
  }
  // The legs still point down, the head up: the Z-up axes were turned to Y-up.
  EXPECT_LT((at("ankle_l") - at("hip_l")).normalized().y(), -0.95);
  EXPECT_GT((at("head") - at("neck")).normalized().y(), 0.9);
}

TEST(Animation, CumulativeTargetsRebuildEveryFrameWithinTheTolerance) {
  const TriMesh mesh = testmesh::icosphere(3);
  Clip clip;
  clip.fps = 30;
  std::vector<Points> frames;
  for (int k = 0; k < 12; ++k) {
    // A bulge that grows, moving a cap of the sphere only, and a slow drift of everything.
    Points V = mesh.V;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if (V(v, 1) > 0.7) V.row(v) *= 1 + 0.01 * k;
    V.col(0).array() += 2e-5 * k;
    frames.push_back(V);
    clip.poses.emplace_back();
    clip.sourceFrame.push_back(k);
    clip.rootRotation.push_back(Eigen::Matrix3d::Identity());
  }
  clip.rootTravel = Points::Zero(12, 3);
  for (double tolerance : {0.0, 1e-4}) {
    AnimationStats stats;
    const GlbOptions o =
        animationGlb(mesh.V, frames, clip, Eigen::Vector3d::Zero(), tolerance, nullptr, &stats);
    ASSERT_EQ(o.morphTargets.size(), 12u);
    ASSERT_TRUE(o.animation.has_value());
    const GlbAnimation& a = *o.animation;
    ASSERT_EQ(a.times_s.size(), 12u);
    EXPECT_NEAR(a.times_s[11], 11.0 / 30, 1e-12);
    EXPECT_TRUE(a.bodyRotation.empty()) << "no root motion, no node channels";
    for (int k = 0; k < 12; ++k) {
      // Frame k = rest + the targets weighted by key k.
      Points V = mesh.V;
      for (int t = 0; t < 12; ++t)
        V += a.morphWeights(k, t) * (o.morphTargets[static_cast<std::size_t>(t)].second - mesh.V);
      const double err = (V - frames[static_cast<std::size_t>(k)]).rowwise().norm().maxCoeff();
      EXPECT_LE(err, tolerance * std::sqrt(3.0) + 1e-12) << k;
      EXPECT_LE(err, stats.maxError_m + 1e-12);
    }
    if (tolerance > 0)
      EXPECT_LT(stats.movedFraction, 0.5) << "the drift alone is left out";
    else
      EXPECT_GT(stats.movedFraction, 0.99);
    const auto extras = nlohmann::json::parse(o.bodyExtrasJson);
    EXPECT_EQ(extras.at("fps"), 30);
    EXPECT_EQ(extras.at("sourceFrames").size(), 12u);
  }
}

TEST(Animation, TheEyesAreKeyedWithTheBodyAtItsTimesAndSitInTheFramesSockets) {
  // The template's head turning while the body drifts, with root motion: with the dressing the
  // file has the UVs and two eye nodes under the body, keyed at the body's times; at every key
  // each eye node's transform puts its eyeball where placeEyes puts it on the body the file
  // holds for that frame (its weighted targets), centred at that body's eye joint.
  const TemplateRig& r = rig();
  const auto dressing =
      loadBodyDressing(PANOMAN_ASSETS_DIR, r.mesh.F, r.mesh.V,
                       Eigen::SparseMatrix<double>(r.skeleton.regressor), r.skeleton.names);
  ASSERT_TRUE(dressing.has_value());
  const Points& rest = r.mesh.V;
  const Eigen::Vector3d neck =
      (r.skeleton.regressor * rest).row(r.skeleton.index("neck")).transpose();
  const int nk = 6;
  Clip clip;
  clip.fps = 24;
  std::vector<Points> frames;
  for (int k = 0; k < nk; ++k) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.15 * k, Eigen::Vector3d::UnitY()).toRotationMatrix();
    Points V = rest;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if (V(v, 1) > neck.y()) V.row(v) = (R * (V.row(v).transpose() - neck) + neck).transpose();
    V.col(2).array() += 0.003 * k;
    frames.push_back(V);
    clip.poses.emplace_back();
    clip.sourceFrame.push_back(2 * k);
    clip.rootRotation.push_back(
        Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitY()).toRotationMatrix());
  }
  clip.rootTravel = Points::Zero(nk, 3);
  clip.rootTravel.col(0) = Eigen::VectorXd::LinSpaced(nk, 0, 0.5);
  const Eigen::Vector3d pivot = r.skin.joints.rest.row(0).transpose();
  const GlbOptions o = animationGlb(rest, frames, clip, pivot, 1e-4, &*dressing);
  EXPECT_EQ(o.uv.corner, dressing->uv.corner);
  ASSERT_EQ(o.parts.size(), 2u);
  ASSERT_TRUE(o.animation.has_value());
  const GlbAnimation& a = *o.animation;
  ASSERT_EQ(a.partKeys.size(), 2u);
  EXPECT_EQ(a.bodyRotation.size(), static_cast<std::size_t>(nk)) << "the root moves the body node";
  const Points restEyes = eyesOf(*dressing, rest);
  for (std::size_t s = 0; s < 2; ++s) {
    const GlbPart& p = o.parts[s];
    const GlbNodeKeys& keys = a.partKeys[s];
    SCOPED_TRACE(p.name);
    EXPECT_TRUE(p.childOfBody) << "the body node's root channels move it too";
    ASSERT_EQ(keys.translation.rows(), nk);
    ASSERT_EQ(keys.rotation.size(), static_cast<std::size_t>(nk));
    ASSERT_EQ(keys.scale.size(), static_cast<std::size_t>(nk));
    // The node's vertices in the body's frame by (translation, rotation, scale), against the eyes
    // of that side (rows of side s, in order).
    const auto expectPlaced = [&](const Eigen::Vector3d& t, const Eigen::Quaterniond& q, double sc,
                                  const Points& want, const std::string& what) {
      double worst = 0;
      Eigen::Index row = 0;
      for (Eigen::Index i = 0; i < want.rows(); ++i) {
        if (dressing->eyes.side[static_cast<std::size_t>(i)] != static_cast<int>(s)) continue;
        const Eigen::Vector3d x = t + sc * (q * p.V.row(row++).transpose());
        worst = std::max(worst, (x - want.row(i).transpose()).norm());
      }
      EXPECT_LE(worst, 1e-9) << what;
    };
    expectPlaced(p.translation, p.rotation, p.scale, restEyes, "at rest, before it plays");
    for (int k = 0; k < nk; ++k) {
      Points held = rest;
      for (std::size_t t = 0; t < o.morphTargets.size(); ++t)
        held += a.morphWeights(k, static_cast<Eigen::Index>(t)) * (o.morphTargets[t].second - rest);
      const auto ek = static_cast<Eigen::Index>(k);
      expectPlaced(keys.translation.row(ek).transpose(), keys.rotation[static_cast<std::size_t>(k)],
                   keys.scale[static_cast<std::size_t>(k)], eyesOf(*dressing, held),
                   "key " + std::to_string(k));
      const Eigen::Vector3d eyeJoint =
          (dressing->eyeRegressor * held).row(static_cast<Eigen::Index>(s)).transpose();
      EXPECT_LE((keys.translation.row(ek).transpose() - eyeJoint).norm(), 1e-12) << k;
    }
    // The head turns by 0.15 rad a frame: so do the eyes.
    EXPECT_NEAR(keys.rotation.back().angularDistance(keys.rotation.front()), 0.15 * (nk - 1), 1e-6);
  }
  // Without a dressing: the plain body of before.
  const GlbOptions plain = animationGlb(rest, frames, clip, pivot, 1e-4, nullptr);
  EXPECT_TRUE(plain.parts.empty());
  EXPECT_TRUE(plain.uv.empty());
  EXPECT_TRUE(plain.animation->partKeys.empty());
}

TEST(Animation, FoldedEdgesCountsOnlyEdgesThatFoldAwayFromRest) {
  const TriMesh mesh = testmesh::icosphere(2);
  const Topology topo(mesh.F, static_cast<int>(mesh.V.rows()), "sphere");
  EXPECT_EQ(foldedEdges(topo, mesh.V, mesh.V), 0);
  EXPECT_EQ(foldedEdges(topo, mesh.V, Points(mesh.V * 2.5)), 0) << "a scaled sphere does not fold";
  Points dented = mesh.V;
  dented.row(0) *= -0.2;  // one vertex pushed through the centre: its fan folds over
  EXPECT_GT(foldedEdges(topo, mesh.V, dented), 0);
}

TEST(RigExport, GltfSkinningIsTheRestAtRestAndRigidUnderARootMotion) {
  const TemplateRig& r = rig();
  const auto W = limitInfluences(r.skin.weights, 8);
  for (Eigen::Index v = 0; v < W.rows(); v += 97) {
    EXPECT_LE(W.row(v).nonZeros(), 8);
    EXPECT_NEAR(W.row(v).sum(), 1.0, 1e-12);
  }
  SkeletonPose pose;
  pose.local.assign(r.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  EXPECT_LT((gltfSkin(r.skin.joints, W, r.mesh.V, pose) - r.mesh.V).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.local[0] = R;
  pose.rootTranslation = Eigen::Vector3d(0.1, -0.2, 0.3);
  const Eigen::Vector3d c = r.skin.joints.rest.row(0).transpose();
  const Points expected = ((r.mesh.V.rowwise() - c.transpose()) * R.transpose()).rowwise() +
                          (c + pose.rootTranslation).transpose();
  EXPECT_LT((gltfSkin(r.skin.joints, W, r.mesh.V, pose) - expected).cwiseAbs().maxCoeff(), 1e-9);
  // A vertex without a weight is refused.
  Eigen::SparseMatrix<double, Eigen::RowMajor> empty(3, 2);
  EXPECT_THROW(limitInfluences(empty, 8), Error);
}

TEST(FoldFree, TonesOnlyTheFramesThatFoldUntilTheSkinningDoesNot) {
  const TemplateRig& r = rig();
  const Topology& topo = r.topo;
  SkeletonPose rest;
  rest.local.assign(r.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  // The left upper arm swung down and in, through the side of the chest (the armpit folds),
  // and the knee bent far back.
  SkeletonPose deep = rest;
  const auto frames = anatomicalFrames(r.skin.joints);
  const int shoulder = r.skeleton.index("shoulder_l"), knee = r.skeleton.index("knee_l");
  deep.local[static_cast<std::size_t>(shoulder)] =
      Eigen::AngleAxisd(0.9, frames[static_cast<std::size_t>(shoulder)].side).toRotationMatrix();
  deep.local[static_cast<std::size_t>(knee)] =
      Eigen::AngleAxisd(2.4, frames[static_cast<std::size_t>(knee)].flex).toRotationMatrix();
  const auto folds = [&](const SkeletonPose& p) {
    return foldedEdgeList(topo, r.mesh.V, skinMesh(r.skin, r.mesh.V, p),
                          FoldFreeOptions{}.minRestCos)
        .size();
  };
  ASSERT_GT(folds(deep), 0u) << "the test pose must fold the skinning";
  std::vector<SkeletonPose> poses = {rest, deep};
  FoldFreeOptions o;
  o.window = 0;  // each frame on its own: the rest frame must stay as it is
  const FoldFreeReport report = makeFoldFree(poses, topo, r.mesh.V, r.skin, o);
  EXPECT_EQ(report.frames, 2);
  EXPECT_EQ(report.toned, 1);
  for (std::size_t j = 0; j < rest.local.size(); ++j)
    EXPECT_EQ(poses[0].local[j], rest.local[j]) << "an unfolded frame is kept exactly";
  EXPECT_EQ(folds(poses[1]) > 0 ? 1 : 0, report.stillFolded);
  EXPECT_LT(folds(poses[1]), folds(deep));
  EXPECT_LT(report.minSwingKept, 1.0);
  EXPECT_GT(report.jointShiftMeanMm, 0.0);
  // The untouched joints keep their rotation.
  const int head = r.skeleton.index("head");
  EXPECT_EQ(poses[1].local[static_cast<std::size_t>(head)],
            deep.local[static_cast<std::size_t>(head)]);
}

// A cancel stops the toning at the next frame and leaves every pose as it was given, also the
// folding one it had begun to tone.
TEST(FoldFree, ACancelLeavesThePosesAsGiven) {
  const TemplateRig& r = rig();
  SkeletonPose rest;
  rest.local.assign(r.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  SkeletonPose deep = rest;
  const auto frames = anatomicalFrames(r.skin.joints);
  const int knee = r.skeleton.index("knee_l");
  deep.local[static_cast<std::size_t>(knee)] =
      Eigen::AngleAxisd(2.4, frames[static_cast<std::size_t>(knee)].flex).toRotationMatrix();
  std::vector<SkeletonPose> poses = {deep, deep, rest};
  int asked = 0;
  FoldFreeOptions o;
  o.cancelled = [&] { return ++asked > 1; };  // after the first frame's toning
  const FoldFreeReport report = makeFoldFree(poses, r.topo, r.mesh.V, r.skin, o);
  EXPECT_TRUE(report.cancelled);
  EXPECT_EQ(asked, 2);
  EXPECT_EQ(report.toned, 0);
  for (std::size_t k = 0; k < 2; ++k)
    EXPECT_EQ(poses[k].local[static_cast<std::size_t>(knee)],
              deep.local[static_cast<std::size_t>(knee)])
        << "frame " << k;
  // Not cancelled: the same frames are toned.
  std::vector<SkeletonPose> again = {deep, deep, rest};
  o.cancelled = [] { return false; };
  const FoldFreeReport full = makeFoldFree(again, r.topo, r.mesh.V, r.skin, o);
  EXPECT_FALSE(full.cancelled);
  EXPECT_GT(full.toned, 0);
}

TEST(FoldFree, WithRelaxFirstAFoldTheRelaxationOpensTonesNothing) {
  const TemplateRig& r = rig();
  const Topology& topo = r.topo;
  SkeletonPose rest;
  rest.local.assign(r.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  const auto frames = anatomicalFrames(r.skin.joints);
  FoldFreeOptions o;
  o.window = 0;
  FoldRelaxOptions relax;
  relax.maxRounds = o.relaxRounds;
  const auto folds = [&](const SkeletonPose& p, bool relaxed) {
    Points V = skinMesh(r.skin, r.mesh.V, p);
    if (relaxed) relaxFolds(topo, r.mesh.V, V, relax);
    return foldedEdgeList(topo, r.mesh.V, V, o.minRestCos).size();
  };
  // A knee or a shoulder bent just far enough that the skinning folds a little: a pleat the
  // relaxation opens.
  std::optional<SkeletonPose> pleat;
  for (const char* name : {"knee_l", "shoulder_l", "hip_l"}) {
    const auto j = static_cast<std::size_t>(r.skeleton.index(name));
    const Eigen::Vector3d axis =
        std::string(name) == "shoulder_l" ? frames[j].side : frames[j].flex;
    for (double angle = 0.2; angle <= 2.6 && !pleat; angle += 0.1) {
      SkeletonPose p = rest;
      p.local[j] = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      if (folds(p, false) > 0 && folds(p, true) == 0) pleat = p;
    }
  }
  ASSERT_TRUE(pleat.has_value()) << "the test needs a fold that the relaxation opens";
  std::vector<SkeletonPose> plain = {*pleat}, relaxed = {*pleat};
  const FoldFreeReport a = makeFoldFree(plain, topo, r.mesh.V, r.skin, o);
  o.relaxFirst = true;
  const FoldFreeReport b = makeFoldFree(relaxed, topo, r.mesh.V, r.skin, o);
  EXPECT_EQ(a.toned, 1) << "the skinning as it is folds, so it is toned";
  EXPECT_EQ(b.toned, 0) << "the relaxed skinning does not fold";
  EXPECT_EQ(b.stillFolded, 0);
  for (std::size_t j = 0; j < pleat->local.size(); ++j)
    EXPECT_EQ(relaxed[0].local[j], pleat->local[j]) << "kept exactly";
}
