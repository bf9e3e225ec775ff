#include "core/model/model_eval.h"

#include <Eigen/Geometry>
#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>

#include "core/base/error.h"
#include "core/base/parallel.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/reconstruct.h"
#include "core/geometry/rla.h"
#include "core/io/bvh.h"
#include "core/model/beta_fit.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/face_rig.h"
#include "core/model/shape_semantic.h"
#include "core/rig/mh_body.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/retarget.h"

namespace panoman {

namespace {

using Eigen::Index;
using Eigen::VectorXd;

using Sample = HeldOutSample;

std::mt19937_64 rngFor(std::uint64_t seed, std::uint64_t purpose, std::uint64_t index) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(purpose), static_cast<std::uint32_t>(index)};
  return std::mt19937_64(seq);
}

/// The pose scaled towards rest until the skin passes the training data's checks.
template <class Make>
Points plausible(const Topology& topo, const Points& rest, const Make& make) {
  Points V;
  for (int attempt = 0; attempt < 12; ++attempt) {
    V = make(std::pow(0.85, attempt));
    if (!V.allFinite()) continue;
    const auto [lo, hi] = edgeLengthRatioRange(topo, rest, V);
    if (invertedTriangleFraction(topo, rest, V) <= 1e-3 && lo >= 0.5 && hi <= 2.0) return V;
  }
  return make(0.0);
}

SkeletonPose scaledPose(const SkeletonPose& pose, double s) {
  SkeletonPose out = axisAngleToPose(s * poseToAxisAngle(pose));
  out.rootTranslation = pose.rootTranslation;
  return out;
}

std::vector<double> randomExpression(std::mt19937_64& rng, double s) {
  const int ne = static_cast<int>(expressionNames().size());
  std::vector<double> w(static_cast<std::size_t>(ne), 0.0);
  const int k = std::uniform_int_distribution<int>(1, 3)(rng);
  for (int e = 0; e < k; ++e)
    w[static_cast<std::size_t>(std::uniform_int_distribution<int>(0, ne - 1)(rng))] =
        std::uniform_real_distribution<double>(0.3, 1.0)(rng) * s;
  return w;
}

/// Joints at or below the wrists (the hand groups' joints).
std::vector<char> handJoints(const Joints& J) {
  std::vector<char> hand(J.names.size(), 0);
  for (std::size_t j = 0; j < J.names.size(); ++j) {
    const int p = J.parents[j];
    hand[j] = J.names[j].rfind("wrist", 0) == 0 || (p >= 0 && hand[static_cast<std::size_t>(p)]);
  }
  return hand;
}

/// Vertices skinned mostly to the hands.
std::vector<char> handRegion(const SkinningRig& skin) {
  const std::vector<char> hand = handJoints(skin.joints);
  std::vector<char> region(static_cast<std::size_t>(skin.weights.rows()), 0);
  for (int v = 0; v < skin.weights.outerSize(); ++v) {
    double h = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skin.weights, v); it; ++it)
      if (hand[static_cast<std::size_t>(it.col())]) h += it.value();
    region[static_cast<std::size_t>(v)] = h > 0.5;
  }
  return region;
}

/// Smallest ratio of posed to rest cross-section area over planes across the forearm.
/// The planes cross the rest forearm from restElbow to restWrist and the posed one from
/// elbow to wrist at the same fractions.
double minForearmRatio(const Points& rest, const Points& posed, const Triangles& F,
                       const Eigen::Vector3d& restElbow, const Eigen::Vector3d& restWrist,
                       const Eigen::Vector3d& elbow, const Eigen::Vector3d& wrist) {
  const Eigen::Vector3d axis = (wrist - elbow).normalized();
  const Eigen::Vector3d restAxis = (restWrist - restElbow).normalized();
  double worst = std::numeric_limits<double>::infinity();
  // From just past the elbow, where the skin of a linear blend passes from the upper arm's
  // weights to the forearm's, to 80 % of the way to the wrist.
  for (const double f : {0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8}) {
    const Eigen::Vector3d c = elbow + f * (wrist - elbow);
    const double a0 =
        crossSectionArea(rest, F, restElbow + f * (restWrist - restElbow), restAxis, 0.06);
    if (a0 > 0) worst = std::min(worst, crossSectionArea(posed, F, c, axis, 0.06) / a0);
  }
  return worst;
}

}  // namespace

double forearmAreaRatio(const Points& rest, const Points& posed, const Triangles& F,
                        const Eigen::Vector3d& elbow, const Eigen::Vector3d& wrist) {
  return minForearmRatio(rest, posed, F, elbow, wrist, elbow, wrist);
}

double forearmAreaRatio(const Points& rest, const Points& posed, const Triangles& F,
                        const Eigen::Vector3d& restElbow, const Eigen::Vector3d& restWrist,
                        const Eigen::Vector3d& elbow, const Eigen::Vector3d& wrist) {
  return minForearmRatio(rest, posed, F, restElbow, restWrist, elbow, wrist);
}

PanoManModel withoutMlp(const PanoManModel& model) {
  PanoManModel m = model;
  clearMlp(m);
  return m;
}

Eigen::VectorXd fitAlpha(const PanoManModel& model, const Points& rest) {
  if (rest.rows() != model.numVertices())
    throw Error("fitAlpha: " + std::to_string(rest.rows()) + " vertices, the model has " +
                std::to_string(model.numVertices()));
  const VectorXd x = Eigen::Map<const VectorXd>(rest.data(), rest.size()) -
                     Eigen::Map<const VectorXd>(model.shapeMean.data(), model.shapeMean.size());
  const Eigen::MatrixXd& B = model.shapeBasis;
  return Eigen::MatrixXd(B * B.transpose()).completeOrthogonalDecomposition().solve(B * x);
}

Points projectOnShapeSpace(const PanoManModel& model, const Points& rest) {
  if (rest.rows() != model.numVertices())
    throw Error("projectOnShapeSpace: " + std::to_string(rest.rows()) +
                " vertices, the model has " + std::to_string(model.numVertices()));
  Eigen::MatrixXd B(model.shapeBasis.rows() + model.shapeBasisMore.rows(), model.shapeBasis.cols());
  B << model.shapeBasis, model.shapeBasisMore;
  const VectorXd x = Eigen::Map<const VectorXd>(rest.data(), rest.size()) -
                     Eigen::Map<const VectorXd>(model.shapeMean.data(), model.shapeMean.size());
  const VectorXd c = Eigen::MatrixXd(B * B.transpose()).ldlt().solve(B * x);
  const VectorXd y = B.transpose() * c + Eigen::Map<const VectorXd>(model.shapeMean.data(),
                                                                   model.shapeMean.size());
  return Eigen::Map<const Points>(y.data(), rest.rows(), 3);
}

RealShapeFigures evaluateRealShapes(const PanoManModel& model, const TemplateRig& rig,
                                    const MakeHumanAssets& mh, const HeldOutOptions& o) {
  RealShapeFigures r;
  const int n = o.quick ? 4 : 60;
  r.people = r.localPeople = n;
  r.shapeComponents = static_cast<int>(model.shapeBasis.rows() + model.shapeBasisMore.rows());
  const MhBodyMaker maker(mh, rig.mesh.V.col(1).minCoeff());
  const std::vector<MhJointPair>& pairs = mhJointPairs();
  const Skeleton skeleton{model.jointNames, model.jointParents, model.jointRegressor};
  std::vector<int> joint(pairs.size());
  for (std::size_t p = 0; p < pairs.size(); ++p) joint[p] = skeleton.index(pairs[p].joint);
  std::vector<double> shape(n), local(n), local10(n);
  std::vector<Eigen::VectorXd> jointErr(n);
  parallelFor(n, o.threads, "real bodies", o.progress, [&](int i) {
    auto rng = rngFor(o.seed, 301, static_cast<std::uint64_t>(i));
    MhPerson person;
    person.macro = sampleMhMacro(rng);
    const Points all = maker.macroVertices(person.macro);
    const Points V = MhBodyMaker::body(all);
    shape[i] = (modelRestShape(model, fitAlpha(model, V)) - V).rowwise().norm().mean();
    const Points J = regressJoints(skeleton, V), cubes = maker.pairJoints(all);
    jointErr[i].resize(static_cast<Index>(pairs.size()));
    for (std::size_t p = 0; p < pairs.size(); ++p)
      jointErr[i][static_cast<Index>(p)] =
          (J.row(joint[p]) - cubes.row(static_cast<Index>(p))).norm();
    person.local = sampleMhLocalVariation(rng, 0.7);
    const Points L = maker.personRest(person, rig.mesh.F, rig.skeleton, rig.skin.weights);
    local[i] = (projectOnShapeSpace(model, L) - L).rowwise().norm().mean();
    local10[i] = (modelRestShape(model, fitAlpha(model, L)) - L).rowwise().norm().mean();
  });
  double fingers = 0;
  int fingerTerms = 0;
  for (int i = 0; i < n; ++i) {
    r.shapeMeanMm += 1000 * shape[i] / n;
    r.shapeLocalMeanMm += 1000 * local[i] / n;
    r.shapeLocalMeanMm10 += 1000 * local10[i] / n;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const double e = 1000 * jointErr[i][static_cast<Index>(p)];
      r.jointMeanMm += e / (n * static_cast<double>(pairs.size()));
      if (e > r.jointMaxMm) r.jointMaxMm = e, r.worstJoint = pairs[p].joint;
      if (isFingerJoint(pairs[p].joint)) fingers += e, ++fingerTerms;
    }
  }
  r.fingerJointMeanMm = fingerTerms ? fingers / fingerTerms : 0;

  // The semantic height: for each gender and age, the heights MakeHuman's modifier spans.
  if (model.semanticMap.rows() == kModelShapeComponents) {
    r.semanticHeightMaxErrorCm = 0;
    for (const double gender : {0.0, 1.0})
      for (const double years : o.quick ? std::vector<double>{25} : std::vector<double>{10, 18, 25, 40, 60, 90}) {
        MhMacroParameters p;
        p.gender = gender;
        p.age = mhAgeFromYears(years);
        p.height = 0;
        const double lo = bodyHeightCm(MhBodyMaker::body(maker.macroVertices(p)));
        p.height = 1;
        const double hi = bodyHeightCm(MhBodyMaker::body(maker.macroVertices(p)));
        for (int k = 0; k <= (o.quick ? 2 : 6); ++k) {
          SemanticShape s;
          s.gender = gender;
          s.ageYears = years;
          s.height_cm = lo + (hi - lo) * k / (o.quick ? 2.0 : 6.0);
          const SemanticAlpha a = alphaFromSemantic(model, s);
          r.semanticHeightMaxErrorCm =
              std::max(r.semanticHeightMaxErrorCm, std::abs(a.height_cm - *s.height_cm));
        }
      }
  }
  return r;
}

AlignedError rigidAlignedError(const Points& A, const Points& B, const std::vector<char>& region) {
  const Eigen::VectorXd d = (rigidlyAligned(A, B) - B).rowwise().norm();
  AlignedError e;
  e.mean = d.mean();
  e.max = d.maxCoeff();
  e.regionMean = e.mean;
  if (!region.empty()) {
    double sum = 0;
    int n = 0;
    for (Index i = 0; i < d.size(); ++i)
      if (region[static_cast<std::size_t>(i)]) {
        sum += d[i];
        ++n;
      }
    e.regionMean = n > 0 ? sum / n : 0.0;
  }
  return e;
}

HeldOutData makeHeldOutData(const PanoManModel& model, const TemplateRig& rig,
                            const HeldOutOptions& o) {
  if (model.numVertices() != rig.mesh.V.rows() || model.faces.rows() != rig.mesh.F.rows() ||
      model.faces != rig.mesh.F)
    throw Error("eval: the model's mesh is not the template's (" +
                std::to_string(model.numVertices()) + " vertices, the template has " +
                std::to_string(rig.mesh.V.rows()) + ")");
  const std::string assets = o.assetsDir.empty() ? defaultAssetsDir() : o.assetsDir;
  const Topology& topo = rig.topo;
  const Triangles& F = rig.mesh.F;
  const int ids = o.quick ? 2 : 12;
  const int nBody = o.quick ? 3 : 40, nFace = o.quick ? 2 : 20, nHand = o.quick ? 2 : 20;
  const int nMotion = o.quick ? 2 : 20, nComposite = o.quick ? 2 : 20;

  // Held-out identities. The pose figures use people drawn from the model's own shape space
  // (alpha ~ N(0, I), clamped to 2.5 standard deviations, as the population), so they measure
  // the pose model alone; bodyGenerator repeats the body figure on MakeHuman people of another
  // seed than the training data's (every second with local variation), whose rest shapes the 10
  // shape components only approximate (the full path, shape fit included).
  const MakeHumanAssets mh = loadMakeHumanAssets(assets + "/makehuman");
  const MhBodyMaker maker(mh, rig.mesh.V.col(1).minCoeff());
  const FaceLandmarks landmarks = readFaceLandmarks(assets + "/face_landmarks.json");
  HeldOutData data;
  std::vector<HeldOutIdentity>& people = data.people;
  data.modelSpaceIdentities = ids;
  people.resize(static_cast<std::size_t>(2 * ids));
  parallelFor(2 * ids, o.threads, "identities", o.progress, [&](int i) {
    auto rng = rngFor(o.seed, 101, static_cast<std::uint64_t>(i));
    HeldOutIdentity& h = people[static_cast<std::size_t>(i)];
    Points joints;
    if (i < ids) {
      std::normal_distribution<double> normal(0.0, 1.0);
      Eigen::VectorXd alpha(kModelShapeComponents);
      for (Index k = 0; k < alpha.size(); ++k) alpha[k] = std::clamp(normal(rng), -2.5, 2.5);
      h.rest = modelRestShape(model, alpha);
      joints = regressJoints(rig.skeleton, h.rest);
    } else {
      MhPerson person;
      person.macro = sampleMhMacro(rng);
      if (i % 2 == 1) person.local = sampleMhLocalVariation(rng, 0.7);
      h.rest = maker.personRest(person, F, rig.skeleton, rig.skin.weights);
      joints = regressJoints(rig.skeleton, h.rest);
    }
    h.skin = rigForIdentity(rig, h.rest, joints);
    h.frames = anatomicalFrames(h.skin.joints);
    h.face = buildFaceRig(h.rest, F, landmarks);
  });

  const std::string clip = o.bvhDir + "/01_03.bvh";
  const BvhMotion motion = readBvh(clip);
  const Retargeter retarget(motion, rig.skin.joints, retargetMapFor(motion, clip), clip);
  const std::vector<char> hand = handJoints(rig.skin.joints);

  auto makeSubset = [&](const std::string& name, int n, std::uint64_t purpose, auto draw,
                        int firstId = 0) {
    std::vector<Sample> s(static_cast<std::size_t>(n));
    parallelFor(n, o.threads, "held-out " + name, o.progress, [&](int i) {
      auto rng = rngFor(o.seed, purpose, static_cast<std::uint64_t>(i));
      const int id = firstId + i % ids;
      const HeldOutIdentity& h = people[static_cast<std::size_t>(id)];
      s[static_cast<std::size_t>(i)] = {draw(rng, h, i), id};
    });
    return s;
  };
  const auto drawBody = [&](auto& rng, const auto& h, int) {
    const SkeletonPose pose = sampleBodyPose(h.skin.joints, h.frames, rng);
    return plausible(topo, h.rest,
                     [&](double s) { return skinMesh(h.skin, h.rest, scaledPose(pose, s)); });
  };
  data.body = makeSubset("body", nBody, 102, drawBody);
  data.bodyGenerator = makeSubset("body (generator)", nBody, 102, drawBody, ids);
  data.face = makeSubset("face", nFace, 103, [&](auto& rng, const auto& h, int) {
    const std::vector<double> w = randomExpression(rng, 1.0);
    return applyExpressions(h.face, h.rest, w);
  });
  data.hand = makeSubset("hand", nHand, 104, [&](auto& rng, const auto& h, int) {
    const SkeletonPose pose = sampleHandPose(h.skin.joints, h.frames, rng);
    return plausible(topo, h.rest,
                     [&](double s) { return skinMesh(h.skin, h.rest, scaledPose(pose, s)); });
  });
  data.motion = makeSubset("motion", nMotion, 105, [&](auto&, const auto& h, int i) {
    const int frame = static_cast<int>((static_cast<std::int64_t>(i) * motion.frameCount()) /
                                       std::max(1, nMotion));
    const SkeletonPose pose = retarget.pose(frame);
    return plausible(topo, h.rest,
                     [&](double s) { return skinMesh(h.skin, h.rest, scaledPose(pose, s)); });
  });
  data.composite =
      makeSubset("composite", nComposite, 106, [&](auto& rng, const auto& h, int) {
        SkeletonPose pose = sampleBodyPose(h.skin.joints, h.frames, rng);
        const SkeletonPose gesture = sampleHandPose(h.skin.joints, h.frames, rng);
        for (std::size_t j = 0; j < hand.size(); ++j)
          if (hand[j] && h.skin.joints.names[j].rfind("wrist", 0) != 0)
            pose.local[j] = gesture.local[j];
        const Points face = applyExpressions(h.face, h.rest, randomExpression(rng, 1.0));
        return plausible(topo, h.rest,
                         [&](double s) { return skinMesh(h.skin, face, scaledPose(pose, s)); });
      });

  data.faceRegion = buildFaceRig(rig.mesh.V, F, landmarks).head;
  data.handRegion = handRegion(rig.skin);
  return data;
}

HeldOutReport evaluateHeldOut(const PanoManModel& model, const TemplateRig& rig,
                              const HeldOutOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const HeldOutData data = makeHeldOutData(model, rig, o);
  const std::vector<HeldOutIdentity>& people = data.people;
  const Topology& topo = rig.topo;
  const Triangles& F = rig.mesh.F;

  // Model evaluation of every sample, with and without the MLP.
  const PanoManModel plain = withoutMlp(model);
  ModelEvaluator withMlp(model), componentsOnly(plain);
  const BetaFitter fitRl(model, kKindRl), fitRa(model, kKindRa);

  auto evaluate = [&](const std::string& name, const std::vector<Sample>& samples,
                      const std::vector<char>& region) {
    SubsetErrors e;
    e.name = name;
    e.samples = static_cast<int>(samples.size());
    int done = 0;
    for (const Sample& s : samples) {
      const Points& rest = people[static_cast<std::size_t>(s.identity)].rest;
      const Rla r = computeRla(topo, rest, s.V);
      ModelParams p = neutralParams(model);
      fitRl.fit(r.rl, p, true, o.betaSolver);
      fitRa.fit(r.ra, p, true, o.betaSolver);
      p.alpha = fitAlpha(model, rest);
      const AlignedError a = rigidAlignedError(withMlp.evaluate(p), s.V, region);
      const AlignedError b = rigidAlignedError(componentsOnly.evaluate(p), s.V);
      e.meanMm += 1e3 * a.mean;
      e.regionMeanMm += 1e3 * a.regionMean;
      e.maxMm = std::max(e.maxMm, 1e3 * a.max);
      e.meanMmComponentsOnly += 1e3 * b.mean;
      e.maxMmComponentsOnly = std::max(e.maxMmComponentsOnly, 1e3 * b.max);
      if (o.progress) o.progress("eval " + name, ++done, e.samples);
    }
    const double n = std::max(1, e.samples);
    e.meanMm /= n;
    e.regionMeanMm /= n;
    e.meanMmComponentsOnly /= n;
    return e;
  };
  HeldOutReport rep;
  rep.real = evaluateRealShapes(model, rig, loadMakeHumanAssets(
                                                (o.assetsDir.empty() ? defaultAssetsDir() : o.assetsDir) +
                                                "/makehuman"),
                                o);
  rep.body = evaluate("body", data.body, {});
  rep.bodyGenerator = evaluate("body (generator identities)", data.bodyGenerator, {});
  rep.face = evaluate("face", data.face, data.faceRegion);
  rep.hand = evaluate("hand", data.hand, data.handRegion);
  rep.motion = evaluate("motion", data.motion, {});
  rep.composite = evaluate("composite", data.composite, {});

  // The twist test on the template's left forearm.
  const int el = rig.skeleton.index("elbow_l"), wr = rig.skeleton.index("wrist_l");
  const Eigen::Vector3d e = rig.skin.joints.rest.row(el).transpose();
  const Eigen::Vector3d w = rig.skin.joints.rest.row(wr).transpose();
  for (double degrees : {90.0, 150.0}) {
    SkeletonPose pose;
    pose.local.assign(rig.skin.joints.names.size(), Eigen::Matrix3d::Identity());
    pose.local[static_cast<std::size_t>(el)] =
        Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, (w - e).normalized())
            .toRotationMatrix();
    const Points target = skinMesh(rig.skin, rig.mesh.V, pose);
    const Points lbs = linearBlendSkin(rig.skin, rig.mesh.V, pose);
    const Rla r = computeRla(topo, rig.mesh.V, target);
    ModelParams p = neutralParams(model);
    fitRl.fit(r.rl, p, true, o.betaSolver);
    fitRa.fit(r.ra, p, true, o.betaSolver);
    p.alpha = fitAlpha(model, rig.mesh.V);
    const Points ours = rigidlyAligned(withMlp.evaluate(p), target);
    TwistResult t;
    t.degrees = degrees;
    t.areaRatio = minForearmRatio(rig.mesh.V, ours, F, e, w, e, w);
    t.areaRatioLbs = minForearmRatio(rig.mesh.V, lbs, F, e, w, e, w);
    t.areaRatioRig = minForearmRatio(rig.mesh.V, target, F, e, w, e, w);
    rep.twist.push_back(t);
  }
  rep.nonzerosPerEdge = describeModel(model, "").nonzerosPerEdge;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

nlohmann::json toJson(const HeldOutReport& r) {
  auto subset = [](const SubsetErrors& e) {
    return nlohmann::json{{"samples", e.samples},
                          {"mean_mm", e.meanMm},
                          {"max_mm", e.maxMm},
                          {"mean_mm_components_only", e.meanMmComponentsOnly},
                          {"max_mm_components_only", e.maxMmComponentsOnly},
                          {"region_mean_mm", e.regionMeanMm}};
  };
  nlohmann::json j = {
      {"body_mean_mm", r.body.meanMm},
      {"body_mean_mm_components_only", r.body.meanMmComponentsOnly},
      {"body_max_mm", r.body.maxMm},
      {"body_generator_identities_mean_mm", r.bodyGenerator.meanMm},
      {"face_mean_mm", r.face.regionMeanMm},
      {"hand_mean_mm", r.hand.regionMeanMm},
      {"heldout_motion_mean_mm", r.motion.meanMm},
      {"composite_mean_mm", r.composite.meanMm},
      {"nnz_per_edge", r.nonzerosPerEdge},
      {"real_shape_mean_mm", r.real.shapeMeanMm},
      {"real_shape_local_mean_mm", r.real.shapeLocalMeanMm},
      {"real_shape_local_mean_mm_10", r.real.shapeLocalMeanMm10},
      {"shape_components", r.real.shapeComponents},
      {"joint_error_mm", r.real.jointMeanMm},
      {"joint_error_max_mm", r.real.jointMaxMm},
      {"joint_error_max_joint", r.real.worstJoint},
      {"finger_joint_error_mm", r.real.fingerJointMeanMm},
      {"semantic_height_max_error_cm", r.real.semanticHeightMaxErrorCm},
      {"real_people", r.real.people},
      {"seconds", r.seconds},
      {"subsets",
       {{"body", subset(r.body)},
        {"face", subset(r.face)},
        {"hand", subset(r.hand)},
        {"motion_01_03", subset(r.motion)},
        {"body_generator_identities", subset(r.bodyGenerator)},
        {"composite", subset(r.composite)}}}};
  for (const TwistResult& t : r.twist) {
    const std::string key = "twist" + std::to_string(static_cast<int>(t.degrees)) + "_area_ratio";
    j[key] = t.areaRatio;
    j[key + "_lbs"] = t.areaRatioLbs;
    j[key + "_rig"] = t.areaRatioRig;
  }
  return j;
}

}  // namespace panoman
