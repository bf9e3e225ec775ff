#include "core/solve/fit_eval.h"

#include <Eigen/Geometry>
#include <chrono>
#include <nlohmann/json.hpp>
#include <numbers>

#include "core/base/error.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/skinning.h"
#include "core/solve/feature_points.h"

namespace panoman {
namespace {

const char* const kStages[] = {"ik", "g", "face", "body", "hand"};
constexpr int kStageCount = 5;

FitTargets targetsFor(const std::vector<FeaturePoint>& features, const Points& positions) {
  FitTargets t;
  for (std::size_t i = 0; i < features.size(); ++i) {
    FitPoint p;
    p.joint = features[i].joint;
    p.vertex = features[i].vertex;
    p.position = positions.row(static_cast<Eigen::Index>(i)).transpose();
    p.name = features[i].name;
    t.points.push_back(std::move(p));
  }
  return t;
}

/// Each vertex's part (kFitParts) by its largest skinning weight.
std::vector<int> vertexParts(const SkinningRig& skin) {
  std::vector<int> jointPart(skin.joints.names.size());
  for (std::size_t j = 0; j < jointPart.size(); ++j) jointPart[j] = fitPartOfJoint(skin.joints.names[j]);
  std::vector<int> part(static_cast<std::size_t>(skin.weights.rows()), 1);
  for (int v = 0; v < skin.weights.outerSize(); ++v) {
    double best = -1;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skin.weights, v); it; ++it)
      if (it.value() > best) {
        best = it.value();
        part[static_cast<std::size_t>(v)] = jointPart[static_cast<std::size_t>(it.col())];
      }
  }
  return part;
}

/// Adds one fit's errors into `e` (sums; finish() divides).
void accumulate(FitSubsetErrors& e, const std::vector<FeaturePoint>& features,
                const Points& targets, const Points& fitted, const Points& truth, const Points& V,
                const std::vector<char>& face, const std::vector<char>& hand,
                const std::vector<int>& parts, const FitReport& r) {
  double fsum = 0;
  double rsum[kModelGroups] = {}, rn[kModelGroups] = {};
  for (std::size_t i = 0; i < features.size(); ++i) {
    const double d = 1e3 * (fitted.row(static_cast<Eigen::Index>(i)) - targets.row(static_cast<Eigen::Index>(i))).norm();
    fsum += d;
    e.featureMaxMm = std::max(e.featureMaxMm, d);
    rsum[features[i].region] += d;
    rn[features[i].region] += 1;
  }
  e.featureMeanMm += fsum / static_cast<double>(features.size());
  for (int g = 0; g < kModelGroups; ++g)
    if (rn[g] > 0) e.featureRegionMeanMm[g] += rsum[g] / rn[g];
  const Eigen::VectorXd d = 1e3 * (V - truth).rowwise().norm();
  e.vertexMeanMm += d.mean();
  e.vertexMeanPerFitMm.push_back(d.mean());
  e.vertexMaxMm = std::max(e.vertexMaxMm, d.maxCoeff());
  e.partShareMm.resize(kFitPartCount, 0.0);
  e.partMeanMm.resize(kFitPartCount, 0.0);
  std::vector<double> sum(kFitPartCount, 0.0), count(kFitPartCount, 0.0);
  for (Eigen::Index v = 0; v < d.size(); ++v) {
    sum[static_cast<std::size_t>(parts[static_cast<std::size_t>(v)])] += d[v];
    count[static_cast<std::size_t>(parts[static_cast<std::size_t>(v)])] += 1;
  }
  for (std::size_t k = 0; k < sum.size(); ++k) {
    e.partShareMm[k] += sum[k] / static_cast<double>(d.size());
    e.partMeanMm[k] += count[k] > 0 ? sum[k] / count[k] : 0.0;
  }
  double fs = 0, hs = 0, fn = 0, hn = 0;
  for (Eigen::Index v = 0; v < d.size(); ++v) {
    if (face[static_cast<std::size_t>(v)]) { fs += d[v]; fn += 1; }
    if (hand[static_cast<std::size_t>(v)]) { hs += d[v]; hn += 1; }
  }
  e.vertexFaceMeanMm += fn > 0 ? fs / fn : 0;
  e.vertexHandMeanMm += hn > 0 ? hs / hn : 0;
  e.secondsMean += r.seconds;
  e.secondsMax = std::max(e.secondsMax, r.seconds);
  e.stageSecondsMean.resize(kStageCount, 0.0);
  e.stageIterationsMean.resize(kStageCount, 0.0);
  for (const FitStage& s : r.stages)
    for (int k = 0; k < kStageCount; ++k)
      if (s.name == kStages[k]) {
        e.stageSecondsMean[static_cast<std::size_t>(k)] += s.seconds;
        e.stageIterationsMean[static_cast<std::size_t>(k)] += s.iterations;
      }
  ++e.fits;
}

void finish(FitSubsetErrors& e) {
  const double n = std::max(1, e.fits);
  e.featureMeanMm /= n;
  for (double& x : e.featureRegionMeanMm) x /= n;
  e.vertexMeanMm /= n;
  e.vertexFaceMeanMm /= n;
  e.vertexHandMeanMm /= n;
  e.secondsMean /= n;
  for (double& x : e.partShareMm) x /= n;
  for (double& x : e.partMeanMm) x /= n;
  for (double& x : e.stageSecondsMean) x /= n;
  for (double& x : e.stageIterationsMean) x /= n;
}

nlohmann::json subsetJson(const FitSubsetErrors& e) {
  nlohmann::json stages, iterations;
  for (int k = 0; k < kStageCount && k < static_cast<int>(e.stageSecondsMean.size()); ++k) {
    stages[kStages[k]] = e.stageSecondsMean[static_cast<std::size_t>(k)];
    iterations[kStages[k]] = e.stageIterationsMean[static_cast<std::size_t>(k)];
  }
  nlohmann::json parts;
  for (int k = 0; k < kFitPartCount && k < static_cast<int>(e.partShareMm.size()); ++k)
    parts[kFitParts[k]] = {{"share_mm", e.partShareMm[static_cast<std::size_t>(k)]},
                           {"mean_mm", e.partMeanMm[static_cast<std::size_t>(k)]}};
  return {{"name", e.name},
          {"fits", e.fits},
          {"feature_mean_mm", e.featureMeanMm},
          {"feature_max_mm", e.featureMaxMm},
          {"feature_body_mean_mm", e.featureRegionMeanMm[kGroupBody]},
          {"feature_face_mean_mm", e.featureRegionMeanMm[kGroupFace]},
          {"feature_hand_mean_mm", e.featureRegionMeanMm[kGroupHand]},
          {"vertex_mean_mm", e.vertexMeanMm},
          {"vertex_max_mm", e.vertexMaxMm},
          {"vertex_face_mean_mm", e.vertexFaceMeanMm},
          {"vertex_hand_mean_mm", e.vertexHandMeanMm},
          {"vertex_parts", parts},
          {"vertex_mean_mm_per_fit", e.vertexMeanPerFitMm},
          {"seconds_mean", e.secondsMean},
          {"seconds_max", e.secondsMax},
          {"stage_seconds_mean", stages},
          {"stage_iterations_mean", iterations}};
}

}  // namespace

int fitPartOfJoint(const std::string& n) {
  auto starts = [&](const char* p) { return n.rfind(p, 0) == 0; };
  if (starts("neck") || starts("head") || starts("jaw") || starts("eye")) return 0;
  if (starts("shoulder")) return 2;
  if (starts("elbow")) return 3;
  if (starts("wrist") || starts("thumb") || starts("index") || starts("middle") || starts("ring") ||
      starts("pinky"))
    return 4;
  if (starts("hip")) return 5;
  if (starts("knee")) return 6;
  if (starts("ankle") || starts("toes")) return 7;
  return 1;  // pelvis, spine, clavicles and any other joint
}

FitEvalReport evaluateFits(const PanoManModel& model, const TemplateRig& rig,
                           const HeldOutOptions& o, const FitOptions& fo, int fitsPerSubset) {
  const auto start = std::chrono::steady_clock::now();
  const HeldOutData data = makeHeldOutData(model, rig, o);
  const std::string assets = o.assetsDir.empty() ? defaultAssetsDir() : o.assetsDir;
  const std::vector<FeaturePoint> features =
      totalCaptureFeatures(model, readFaceLandmarks(assets + "/face_landmarks.json"));
  Fitter fitter(model);
  const std::vector<int> parts = vertexParts(rig.skin);
  FitEvalReport rep;
  rep.featurePoints = static_cast<int>(features.size());
  rep.all.name = "all";
  const int n = o.quick ? 1 : std::max(1, fitsPerSubset);
  const std::pair<const char*, const std::vector<HeldOutSample>*> subsets[] = {
      {"composite", &data.composite}, {"motion 01_03", &data.motion},
      {"body (generator identities)", &data.bodyGenerator}};
  int done = 0;
  const int total = 3 * n;
  for (const auto& [name, samples] : subsets) {
    FitSubsetErrors e;
    e.name = name;
    for (int i = 0; i < n && i < static_cast<int>(samples->size()); ++i) {
      const Points& truth = (*samples)[static_cast<std::size_t>(i)].V;
      const Points targets = featurePositions(model, features, truth);
      const FitReport r = fitter.fit(targetsFor(features, targets), fo);
      const Points fitted = featurePositions(model, features, r.V);
      accumulate(e, features, targets, fitted, truth, r.V, data.faceRegion, data.handRegion, parts, r);
      accumulate(rep.all, features, targets, fitted, truth, r.V, data.faceRegion, data.handRegion, parts, r);
      if (o.progress) o.progress("fit held-out", ++done, total);
    }
    finish(e);
    rep.subsets.push_back(std::move(e));
  }
  finish(rep.all);

  // The twist comparison on the template's left forearm.
  const int el = rig.skeleton.index("elbow_l"), wr = rig.skeleton.index("wrist_l");
  const Eigen::Vector3d ce = rig.skin.joints.rest.row(el).transpose();
  const Eigen::Vector3d cw = rig.skin.joints.rest.row(wr).transpose();
  SkeletonPose twist;
  twist.local.assign(rig.skin.joints.names.size(), Eigen::Matrix3d::Identity());
  twist.local[static_cast<std::size_t>(el)] =
      Eigen::AngleAxisd(150.0 * std::numbers::pi / 180.0, (cw - ce).normalized()).toRotationMatrix();
  const Points truth = skinMesh(rig.skin, rig.mesh.V, twist);
  const FitReport r = fitter.fit(targetsFor(features, featurePositions(model, features, truth)), fo);
  rep.twist150AreaRatio = forearmAreaRatio(rig.mesh.V, r.V, rig.mesh.F, ce, cw);
  // LBS on the same rig, posed by the fit's IK (the skeleton pose a skinning fit would find).
  std::vector<IkTarget> ikTargets;
  const Points tp = featurePositions(model, features, truth);
  for (std::size_t i = 0; i < features.size(); ++i)
    ikTargets.push_back({features[i].joint, features[i].vertex, tp.row(static_cast<Eigen::Index>(i)).transpose(), 1.0});
  IkOptions io = fo.ik;
  io.fitShape = false;  // the template's own shape: the rig's rest
  const IkResult ik = solveIk(model, ikTargets, io);
  SkinningRig lbsRig = rig.skin;
  lbsRig.joints.rest = ik.joints.rest;  // the model's skeleton of that shape
  const Points lbs = linearBlendSkin(lbsRig, modelRestShape(model, ik.alpha), ik.pose);
  rep.twist150AreaRatioLbs = forearmAreaRatio(rig.mesh.V, lbs, rig.mesh.F, ce, cw);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

nlohmann::json toJson(const FitEvalReport& r) {
  const FitSubsetErrors& a = r.all;
  nlohmann::json j = {{"fit_feature_points", r.featurePoints},
                      {"fit_feature_mean_mm", a.featureMeanMm},
                      {"fit_feature_max_mm", a.featureMaxMm},
                      {"fit_feature_body_mean_mm", a.featureRegionMeanMm[kGroupBody]},
                      {"fit_feature_face_mean_mm", a.featureRegionMeanMm[kGroupFace]},
                      {"fit_feature_hand_mean_mm", a.featureRegionMeanMm[kGroupHand]},
                      {"fit_vertex_mean_mm", a.vertexMeanMm},
                      {"fit_vertex_max_mm", a.vertexMaxMm},
                      {"fit_vertex_face_mean_mm", a.vertexFaceMeanMm},
                      {"fit_vertex_hand_mean_mm", a.vertexHandMeanMm},
                      {"fit_seconds_mean", a.secondsMean},
                      {"fit_seconds_max", a.secondsMax},
                      {"fit_twist150_area_ratio", r.twist150AreaRatio},
                      {"fit_twist150_area_ratio_lbs", r.twist150AreaRatioLbs},
                      {"fit_eval_seconds", r.seconds}};
  j["fit_stage_seconds_mean"] = subsetJson(a)["stage_seconds_mean"];
  j["fit_stage_iterations_mean"] = subsetJson(a)["stage_iterations_mean"];
  j["fit_vertex_parts"] = subsetJson(a)["vertex_parts"];
  nlohmann::json subsets = nlohmann::json::array();
  for (const FitSubsetErrors& e : r.subsets) subsets.push_back(subsetJson(e));
  j["fit_subsets"] = subsets;
  return j;
}

}  // namespace panoman
