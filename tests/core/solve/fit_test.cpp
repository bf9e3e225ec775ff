// Fitting (paper §5): IK on the model's skeleton, the targets file, the fit, the feature points.
#include "core/solve/fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <limits>
#include <random>

#include "core/base/error.h"
#include "core/data/synth.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"
#include "core/io/dataset.h"
#include "core/io/mesh_image.h"
#include "core/io/template_mesh.h"
#include "core/model/beta_fit.h"
#include "core/model/model_eval.h"
#include "core/model/train.h"
#include "core/rig/articulation.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/template_rig.h"
#include "core/solve/arap.h"
#include "core/solve/feature_points.h"
#include "core/solve/ik.h"
#include "core/solve/pose_prior.h"
#include "core/solve/shell_energy.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

/// A model on the real template and skeleton with smooth shape modes (scalings along the axes)
/// and components made from real articulations (the left arm bent and twisted), no MLPs: enough
/// for IK, the targets file and the solver's invariants.
PanoManModel templateModel() {
  const TriMesh mesh = loadTemplate();
  testmodel::SynthSizes sizes;
  sizes.hidden = 0;
  sizes.coeffs = 0;
  sizes.betaNeutral = false;
  sizes.thetaHidden[0] = sizes.thetaHidden[1] = 0;
  PanoManModel m = testmodel::syntheticModel(mesh, sizes, 5);
  const Eigen::Index nv = mesh.V.rows();
  const Eigen::RowVector3d centre = mesh.V.colwise().mean();
  m.shapeBasis.setZero();
  for (int k = 0; k < kModelShapeComponents; ++k)
    for (Eigen::Index v = 0; v < nv; ++v) {
      const double d = mesh.V(v, k % 3) - centre[k % 3];
      m.shapeBasis(k, 3 * v + (k % 3)) = (0.02 / (1 + k / 3)) * d;  // a 2 % stretch per unit
    }
  const Topology topo(mesh.F, static_cast<int>(nv));
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      ModelComponents& c = m.components[k][g];
      c.mean.setZero();
      Eigen::MatrixXd cols(topo.numEdges(), c.comp.cols());
      for (int j = 0; j < static_cast<int>(cols.cols()); ++j) {
        const Rla x = computeRla(topo, mesh.V,
                                 articulateLimb(mesh.V, templateLeftArm(), 0.3 * (j + 1) * (g + 1) / 3.0,
                                                0.2 * j));
        cols.col(j) = k == kKindRl ? x.rl : x.ra;
      }
      c.comp = cols.sparseView(1e-9, 1.0);
    }
  const Skeleton sk = readSkeleton(defaultAssetsDir() + "/skeleton.json", static_cast<int>(nv));
  m.jointNames = sk.names;
  m.jointParents = sk.parents;
  m.jointRegressor = Eigen::SparseMatrix<double>(sk.regressor);
  return m;
}

int joint(const PanoManModel& m, const std::string& name) {
  return static_cast<int>(std::find(m.jointNames.begin(), m.jointNames.end(), name) - m.jointNames.begin());
}

}  // namespace

TEST(Ik, ReachesTheJointsOfAKnownPoseAndShape) {
  const PanoManModel m = templateModel();
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd alpha(kModelShapeComponents);
  for (Eigen::Index k = 0; k < alpha.size(); ++k) alpha[k] = 0.5 * n(rng);
  Joints J;
  J.names = m.jointNames;
  J.parents = m.jointParents;
  J.rest = m.jointRegressor * modelRestShape(m, alpha);
  SkeletonPose pose;
  for (std::size_t j = 0; j < J.names.size(); ++j) {
    const bool faceRig = J.names[j] == "jaw" || J.names[j] == "eye_l" || J.names[j] == "eye_r";
    const Eigen::Vector3d w(n(rng), n(rng), n(rng));
    pose.local.push_back(faceRig ? Eigen::Matrix3d::Identity()
                                 : Eigen::Matrix3d(Eigen::AngleAxisd(0.3 * w.norm(), w.normalized())));
  }
  pose.rootTranslation = Eigen::Vector3d(0.2, -0.1, 0.4);
  const Points target = posedJoints(J, pose);
  std::vector<IkTarget> targets;
  for (int j = 0; j < m.numJoints(); ++j) targets.push_back({j, -1, target.row(j).transpose(), 1.0});
  // With a negligible prior either solver meets exact targets (the default prior, which keeps
  // unseen joints at rest, biases them by about a millimetre).
  for (const Solver solver : {Solver::Own, Solver::Ceres}) {
    SCOPED_TRACE(solverName(solver));
    IkOptions o;
    o.solver = solver;
    o.rotationPrior = 1e-9;
    o.shapePrior = 1e-9;
    o.rounds = 10;
    o.iterations = 100;
    const IkResult r = solveIk(m, targets, o);
    EXPECT_LT(r.rmsError_m, 5e-4);
    IkOptions defaults;
    defaults.solver = solver;
    EXPECT_LT(solveIk(m, targets, defaults).rmsError_m, 5e-3);
    const Points reached = ikPositions(m, r, targets);
    EXPECT_LT((reached - target).rowwise().norm().maxCoeff(), 5e-3);
    EXPECT_EQ(r.theta.size(), 3 * m.numJoints());
    EXPECT_LE(r.alpha.cwiseAbs().maxCoeff(), kIkAlphaLimit);
  }
  // A vertex target rides its bone: the IK of a pose reaches the vertex's own posed place.
  const std::vector<IkTarget> bad = {{-1, m.numVertices(), Eigen::Vector3d::Zero(), 1.0}};
  testfiles::expectError([&] { solveIk(m, bad); }, {"target 0", "out of range"});
  testfiles::expectError([&] { solveIk(m, {}); }, {"no targets"});
}

TEST(Ik, CeresKeepsEveryJointWithinItsLimits) {
  const PanoManModel m = templateModel();
  const int elbow = joint(m, "elbow_l"), wrist = joint(m, "wrist_l");
  ASSERT_LT(wrist, m.numJoints());
  // The left forearm bent by 1.2 rad about a skew axis; the targets are the wrist and the hand's
  // joints of that pose, the elbow may turn by at most 0.25 rad about each axis.
  Joints J;
  J.names = m.jointNames;
  J.parents = m.jointParents;
  J.rest = m.jointRegressor * modelRestShape(m, Eigen::VectorXd::Zero(kModelShapeComponents));
  SkeletonPose pose;
  pose.local.assign(J.names.size(), Eigen::Matrix3d::Identity());
  pose.local[static_cast<std::size_t>(elbow)] =
      Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 1, 0.5).normalized()).toRotationMatrix();
  const Points target = posedJoints(J, pose);
  std::vector<IkTarget> targets;
  for (int j = 0; j < m.numJoints(); ++j) targets.push_back({j, -1, target.row(j).transpose(), 1.0});
  IkOptions o;
  o.solver = Solver::Ceres;
  o.fitShape = false;
  o.jointLimits_rad.assign(static_cast<std::size_t>(m.numJoints()), Eigen::Vector3d::Constant(kIkJointLimit_rad));
  o.jointLimits_rad[static_cast<std::size_t>(elbow)] = Eigen::Vector3d::Constant(0.25);
  const IkResult bounded = solveIk(m, targets, o);
  for (int j = 1; j < m.numJoints(); ++j)
    EXPECT_LE(bounded.theta.segment<3>(3 * j).cwiseAbs().maxCoeff(),
              o.jointLimits_rad[static_cast<std::size_t>(j)].maxCoeff() + 1e-9)
        << m.jointNames[static_cast<std::size_t>(j)];
  // The limit costs reach: without it the same solve meets the wrist.
  o.jointLimits_rad.clear();
  const IkResult free = solveIk(m, targets, o);
  const Eigen::Vector3d want = target.row(wrist).transpose();
  const double missBounded = (ikPositions(m, bounded, targets).row(wrist).transpose() - want).norm();
  const double missFree = (ikPositions(m, free, targets).row(wrist).transpose() - want).norm();
  EXPECT_LT(missFree, 1e-3);
  EXPECT_GT(missBounded, 10 * missFree);
  o.jointLimits_rad.assign(3, Eigen::Vector3d::Zero());
  testfiles::expectError([&] { solveIk(m, targets, o); }, {"ik", "joint limits"});
  o.jointLimits_rad.assign(static_cast<std::size_t>(m.numJoints()), Eigen::Vector3d(-1, 0, 0));
  testfiles::expectError([&] { solveIk(m, targets, o); }, {"ik", "joint limit", "negative"});
}

TEST(FitTargets, ParsesEveryKindAndRejectsBadEntries) {
  const PanoManModel m = templateModel();
  const nlohmann::json good = nlohmann::json::parse(R"({"constraints": [
      {"vertex": 12, "position": [0.1, 1.2, 0.0], "weight": 2},
      {"joint": "wrist_l", "position": [0.5, 1.0, 0.1]},
      {"param": "alpha.3", "value": 0.5},
      {"param": "beta.body.rl.1", "value": -0.25, "weight": 3}]})");
  const FitTargets t = parseFitTargets(good, m, "T.json");
  ASSERT_EQ(t.points.size(), 2u);
  ASSERT_EQ(t.params.size(), 2u);
  EXPECT_EQ(t.points[0].vertex, 12);
  EXPECT_EQ(t.points[0].weight, 2);
  EXPECT_EQ(t.points[1].joint, joint(m, "wrist_l"));
  EXPECT_TRUE(t.params[0].alpha);
  EXPECT_EQ(t.params[0].index, 3);
  EXPECT_EQ(t.params[1].group, kGroupBody);
  EXPECT_EQ(t.params[1].kind, kKindRl);
  EXPECT_EQ(t.params[1].index, 1);

  auto bad = [&](const std::string& entry, const std::vector<std::string>& parts) {
    testfiles::expectError(
        [&] { parseFitTargets(nlohmann::json::parse(R"({"constraints": [{"vertex": 1, "position": [0, 0, 0]}, )" + entry + "]}"), m, "T.json"); },
        parts);
  };
  bad(R"({"joint": "wing_l", "position": [0, 0, 0]})", {"T.json", "constraints[1]", "unknown joint 'wing_l'"});
  bad(R"({"vertex": 99999999, "position": [0, 0, 0]})", {"constraints[1]", "out of range"});
  bad(R"({"vertex": -1, "position": [0, 0, 0]})", {"constraints[1]", "out of range"});
  {
    // JSON text has no NaN or Inf (the parser rejects 1e999, see below); a document built in
    // code can hold one.
    nlohmann::json withInf = good;
    withInf["constraints"][1]["position"][1] = std::numeric_limits<double>::infinity();
    testfiles::expectError([&] { parseFitTargets(withInf, m, "T.json"); },
                           {"constraints[1]", "not finite"});
  }
  bad(R"({"vertex": 3, "position": [0, 0]})", {"constraints[1]", "[x, y, z]"});
  bad(R"({"vertex": 3})", {"constraints[1]", "without 'position'"});
  bad(R"({"vertex": 3, "joint": "head", "position": [0, 0, 0]})", {"constraints[1]", "exactly one"});
  bad(R"({"vertex": 3, "position": [0, 0, 0], "colour": 1})", {"constraints[1]", "unknown key 'colour'"});
  bad(R"({"vertex": 3, "position": [0, 0, 0], "weight": -1})", {"constraints[1]", "negative"});
  bad(R"({"param": "beta.body.rl.99", "value": 1})", {"constraints[1]", "out of range"});
  bad(R"({"param": "beta.tail.rl.0", "value": 1})", {"constraints[1]", "beta.GROUP.KIND.INDEX"});
  bad(R"({"param": "gamma.0", "value": 1})", {"constraints[1]", "unknown parameter"});
  bad(R"({"param": "alpha.0"})", {"constraints[1]", "without 'value'"});
  testfiles::expectError([&] { parseFitTargets(nlohmann::json::parse(R"({"constraints": []})"), m, "T.json"); },
                         {"T.json", "empty"});
  testfiles::expectError([&] { parseFitTargets(nlohmann::json::parse("[1, 2]"), m, "T.json"); },
                         {"T.json", "constraints"});
  const fs::path dir = testfiles::freshScratch("fit_targets");
  testfiles::writeFile(dir / "broken.json", "{\"constraints\": [ {\"vertex\": 1,");
  testfiles::expectError([&] { readFitTargets((dir / "broken.json").string(), m); },
                         {"broken.json", "malformed JSON"});
  testfiles::writeFile(dir / "inf.json", R"({"constraints": [{"vertex": 1, "position": [0, 1e999, 0]}]})");
  testfiles::expectError([&] { readFitTargets((dir / "inf.json").string(), m); },
                         {"inf.json", "1e999"});
  testfiles::writeFile(dir / "nan.json", R"({"constraints": [{"vertex": 1, "position": [0, NaN, 0]}]})");
  testfiles::expectError([&] { readFitTargets((dir / "nan.json").string(), m); },
                         {"nan.json", "malformed JSON"});
  testfiles::expectError([&] { readFitTargets((dir / "missing.json").string(), m); },
                         {"missing.json", "cannot open"});
}

// Fuzzing regression: names from the file (keys, joints, parameters) went into the message as
// they were, so a "\n" in a JSON string broke the one-line rule of panoman::Error.
TEST(FitTargets, NamesFromTheFileInMessagesStayOnOneLine) {
  const PanoManModel m = templateModel();
  const fs::path dir = testfiles::freshScratch("fit_targets");
  for (const std::string entry :
       {R"({"joint": "wrist\nl", "position": [0, 0, 0]})",
        R"({"vertex": 1, "position": [0, 0, 0], "colo\r\nur": 1})",
        R"({"param": "alpha.\n1", "value": 1})", R"({"param": "beta.body.rl.9\n", "value": 1})",
        R"({"param": "gamma\u0000.0", "value": 1})"}) {
    SCOPED_TRACE(entry);
    testfiles::writeFile(dir / "T.json", R"({"constraints": [)" + entry + "]}");
    testfiles::expectError([&] { readFitTargets((dir / "T.json").string(), m); },
                           {"T.json", "constraints[0]"});
  }
}

TEST(Fit, MeetsPointAndParameterTargetsWithAFiniteUnfoldedMesh) {
  const PanoManModel m = templateModel();
  const Topology topo(m.faces, m.numVertices());
  FitTargets t;
  // The pelvis and the head where they are on the mean shape, the left wrist pulled 10 cm out.
  const Points J = m.jointRegressor * m.shapeMean;
  for (const char* name : {"pelvis", "head", "wrist_l", "wrist_r", "ankle_l", "ankle_r"}) {
    FitPoint p;
    p.joint = joint(m, name);
    p.position = J.row(p.joint).transpose();
    p.name = name;
    if (std::string(name) == "wrist_l") p.position += Eigen::Vector3d(0.1, 0.0, 0.0);
    t.points.push_back(p);
  }
  FitParam q;
  q.kind = kKindRa;
  q.group = kGroupHand;
  q.index = 1;
  q.value = 0.5;
  q.name = "beta.hand.ra.1";
  t.params.push_back(q);
  Fitter fitter(m);
  const FitReport r = fitter.fit(t);
  ASSERT_TRUE(r.V.allFinite());
  ASSERT_EQ(r.pointResidual_mm.size(), t.points.size());
  for (double e : r.pointResidual_mm) EXPECT_LT(e, 5.0);
  ASSERT_EQ(r.paramResidual.size(), 1u);
  EXPECT_LT(r.paramResidual[0], 0.05);
  EXPECT_LT(invertedTriangleFraction(topo, m.shapeMean, r.V), 1e-3);
  // Stages of the paper's Table 1, in order.
  std::vector<std::string> names;
  for (const FitStage& s : r.stages) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"ik", "g", "face", "body", "hand"}));
  // A second fit reuses the factorisations and gives the same result.
  const FitReport again = fitter.fit(t);
  EXPECT_LT((again.V - r.V).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Fit, ParameterTargetsAloneGiveTheModelsOwnPose) {
  const PanoManModel m = templateModel();
  FitTargets t;
  FitParam q;
  q.kind = kKindRa;
  q.group = kGroupBody;
  q.index = 2;
  q.value = 0.7;
  q.name = "beta.body.ra.2";
  t.params.push_back(q);
  Fitter fitter(m);
  const FitReport r = fitter.fit(t);
  ModelParams p = neutralParams(m);
  p.beta[kKindRa][kGroupBody][2] = 0.7;
  const Points expected = evaluateModel(m, p);
  EXPECT_LT(r.paramResidual.at(0), 0.02);
  // The model's mesh, polished by the final Gauss-Newton step on Eq. 6: close to g(alpha, beta)
  // and no higher in the shell energy of that pose's targets.
  EXPECT_LT(rigidAlignedError(r.V, expected).max, 0.02);
  const Topology topo(m.faces, m.numVertices());
  ShellEnergy energy(topo, m.shapeMean);
  const Rla x = modelRla(m, r.params);
  energy.setTargets(x.rl, x.ra);
  EXPECT_LE(energy.energy(r.V).total(), energy.energy(evaluateModel(m, r.params)).total() * (1 + 1e-9));
}

TEST(Fit, UnreachableTargetsGiveAFiniteMeshWithoutFolds) {
  const PanoManModel m = templateModel();
  const Topology topo(m.faces, m.numVertices());
  const Points J = m.jointRegressor * m.shapeMean;
  FitTargets t;
  FitPoint hand;
  hand.joint = joint(m, "wrist_l");
  hand.position = J.row(hand.joint).transpose() + Eigen::Vector3d(2.0, 0.0, 0.0);  // 2 m away
  hand.name = "wrist_l";
  t.points.push_back(hand);
  // Two handles on one vertex pulling apart.
  for (double dx : {-0.3, 0.3}) {
    FitPoint v;
    v.vertex = 100;
    v.position = m.shapeMean.row(100).transpose() + Eigen::Vector3d(dx, 0, 0);
    v.name = "vertex 100";
    t.points.push_back(v);
  }
  Fitter fitter(m);
  FitOptions o;
  if (std::getenv("PANOMAN_TEST_TRACE"))
    o.trace = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const FitReport r = fitter.fit(t, o);
  ASSERT_TRUE(r.V.allFinite());
  if (std::getenv("PANOMAN_TEST_TRACE")) {
    RenderView view;
    view.width = 400;
    view.height = 400;
    writePng("/tmp/unreach.png", renderMesh(r.V, m.faces, view));
  }
  EXPECT_LT(invertedTriangleFraction(topo, m.shapeMean, r.V), 0.01);
}

TEST(Arap, ReproducesARigidMotionOfTheGuidance) {
  const PanoManModel m = templateModel();
  const Topology topo(m.faces, m.numVertices());
  // Guidance moved rigidly; three vertex handles at its positions: ARAP's minimum is the guidance.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Points G = ((m.shapeMean * R.transpose()).rowwise() + Eigen::RowVector3d(0.3, 0.1, -0.2)).eval();
  // The joints as constraints (rings of vertices; single vertices would only pull spikes).
  std::vector<PointConstraint> c(static_cast<std::size_t>(m.numJoints()));
  for (Eigen::Index v = 0; v < m.jointRegressor.outerSize(); ++v)
    for (Eigen::SparseMatrix<double>::InnerIterator it(m.jointRegressor, v); it; ++it)
      c[static_cast<std::size_t>(it.row())].coefficients.emplace_back(static_cast<int>(v), it.value());
  const Points GJ = m.jointRegressor * G;
  for (int j = 0; j < m.numJoints(); ++j) c[static_cast<std::size_t>(j)].target = GJ.row(j).transpose();
  ArapDeformer arap(topo, m.shapeMean);
  arap.setConstraints(c, 1e4);
  // From the guidance turned a little further about its centroid.
  const Eigen::Matrix3d T = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::RowVector3d centre = G.colwise().mean();
  Points V = (((G.rowwise() - centre) * T.transpose()).rowwise() + centre).eval();
  const double start = (V - G).rowwise().norm().maxCoeff();
  arap.solve(G, V, 100);
  EXPECT_LT((V - G).rowwise().norm().maxCoeff(), 0.2 * start);
  EXPECT_EQ(arap.factorizations(), 1);
  arap.setConstraints(c, 1e4);  // the same set: no new factorisation
  EXPECT_EQ(arap.factorizations(), 1);
}

TEST(FeaturePoints, AreTheTotalcaptureSetOnTheTemplate) {
  const PanoManModel m = templateModel();
  const FaceLandmarks lm = readFaceLandmarks(defaultAssetsDir() + "/face_landmarks.json");
  const std::vector<FeaturePoint> f = totalCaptureFeatures(m, lm);
  int count[kModelGroups] = {};
  for (const FeaturePoint& p : f) {
    ++count[p.region];
    EXPECT_NE(p.joint >= 0, p.vertex >= 0) << p.name;
  }
  EXPECT_EQ(count[kGroupBody], 15);
  EXPECT_EQ(count[kGroupFace], 70);
  EXPECT_EQ(count[kGroupHand], 42);
  // Face vertices are distinct; fingertips lie beyond their last joint.
  std::vector<int> face;
  for (const FeaturePoint& p : f)
    if (p.region == kGroupFace) face.push_back(p.vertex);
  std::sort(face.begin(), face.end());
  EXPECT_EQ(std::adjacent_find(face.begin(), face.end()), face.end());
  const Points J = m.jointRegressor * m.shapeMean;
  for (const FeaturePoint& p : f)
    if (p.region == kGroupHand && p.name.find("_tip") != std::string::npos) {
      const std::string digit = p.name.substr(0, p.name.find("_tip"));
      const std::string side = p.name.substr(p.name.size() - 2);
      const Eigen::Vector3d j2 = J.row(joint(m, digit + "2" + side)).transpose();
      const Eigen::Vector3d j3 = J.row(joint(m, digit + "3" + side)).transpose();
      EXPECT_GT((m.shapeMean.row(p.vertex).transpose() - j3).dot(j3 - j2), 0) << p.name;
    }
}

TEST(Fit, RecoversAPoseOfATrainedModelFromItsFeaturePoints) {
  // A --quick model trained on the real template; a pose it makes (the beta of a skinned body
  // pose) is fitted from its own 127 feature points.
  const fs::path dir = testfiles::freshScratch("fit_recover");
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  SynthOptions so;
  so.outDir = (dir / "data").string();
  so.quick = true;
  synthesiseDataset(rig, so);
  const Dataset data = loadDataset(so.outDir, rig.topo);
  const PanoManModel m = trainModel(data, rig.topo, rig.mesh.V, rig.skeleton, quickTrainOptions());
  std::mt19937_64 rng(21);
  const SkeletonPose pose = sampleBodyPose(rig.skin.joints, anatomicalFrames(rig.skin.joints), rng, 0.5);
  const Points skinned = skinMesh(rig.skin, rig.mesh.V, pose);
  const Rla x = computeRla(rig.topo, rig.mesh.V, skinned);
  const ModelParams truthParams = fitBeta(m, x.rl, x.ra, true);
  const Points truth = evaluateModel(m, truthParams);

  // At the model's own pose the shell energy is far below the rest shape's: g realises its targets
  // as well as a mesh can (blended components are not exactly realisable).
  ShellEnergy energy(rig.topo, rig.mesh.V);
  const Rla targets = modelRla(m, truthParams);
  energy.setTargets(targets.rl, targets.ra);
  EXPECT_LT(energy.energy(truth).total(), 0.5 * energy.energy(rig.mesh.V).total());
  // ... and exactly zero at the neutral pose, the template.
  const Rla neutral = modelRla(m, neutralParams(m));
  energy.setTargets(neutral.rl, neutral.ra);
  EXPECT_LT(energy.energy(evaluateModel(m, neutralParams(m))).total(), 1e-12);

  const std::vector<FeaturePoint> f =
      totalCaptureFeatures(m, readFaceLandmarks(defaultAssetsDir() + "/face_landmarks.json"));
  const Points tp = featurePositions(m, f, truth);
  FitTargets t;
  for (std::size_t k = 0; k < f.size(); ++k)
    t.points.push_back({f[k].vertex, f[k].joint, tp.row(static_cast<Eigen::Index>(k)).transpose(), 1.0, f[k].name});
  Fitter fitter(m);
  const FitReport r = fitter.fit(t);
  ASSERT_TRUE(r.V.allFinite());
  const Points fitted = featurePositions(m, f, r.V);
  EXPECT_LT(1e3 * (fitted - tp).rowwise().norm().mean(), 3.0);  // the issue's feature target
  // Much closer to the truth than the neutral pose placed on the same targets is.
  const double fitError = (r.V - truth).rowwise().norm().mean();
  const double neutralError = rigidAlignedError(evaluateModel(m, neutralParams(m)), truth).mean;
  EXPECT_LT(fitError, 0.5 * neutralError);
  EXPECT_LT(invertedTriangleFraction(rig.topo, rig.mesh.V, r.V), 1e-3);
}

// The 127 feature points leave only the feet unobserved (the body joints end at the ankles):
// the prior's vertices ride the ankles and toes, at the positions IK's skeleton gives them; a
// vertex target on a foot makes its ankle observed, and its prior points go.
TEST(Ik, UnobservedPartsOfTheFeaturePointsAreTheFeet) {
  const PanoManModel m = templateModel();
  const std::vector<FeaturePoint> f =
      totalCaptureFeatures(m, readFaceLandmarks(defaultAssetsDir() + "/face_landmarks.json"));
  const Points tp = featurePositions(m, f, m.shapeMean);
  std::vector<IkTarget> targets;
  for (std::size_t k = 0; k < f.size(); ++k)
    targets.push_back({f[k].joint, f[k].vertex, tp.row(static_cast<Eigen::Index>(k)).transpose(), 1.0});
  const IkResult ik = solveIk(m, targets);
  const int perJoint = 7;
  const std::vector<IkTarget> prior = unobservedPartTargets(m, ik, targets, perJoint);
  ASSERT_FALSE(prior.empty());
  const Points J = m.jointRegressor * m.shapeMean;
  const int ankles[2] = {joint(m, "ankle_l"), joint(m, "ankle_r")};
  const int toes[2] = {joint(m, "toes_l"), joint(m, "toes_r")};
  int left = 0;
  const Points at = ikPositions(m, ik, prior);
  std::vector<int> seen;
  for (std::size_t i = 0; i < prior.size(); ++i) {
    const IkTarget& q = prior[i];
    ASSERT_GE(q.vertex, 0);
    EXPECT_LT(q.joint, 0);
    EXPECT_EQ(std::count(seen.begin(), seen.end(), q.vertex), 0) << "vertex " << q.vertex << " twice";
    seen.push_back(q.vertex);
    // On a foot: below its ankle, nearer an ankle or toe joint than the knee.
    const Eigen::RowVector3d x = m.shapeMean.row(q.vertex);
    const int side = x.x() * J(ankles[0], 0) > 0 ? 0 : 1;
    left += side == 0;
    EXPECT_LT(x.y(), J(ankles[side], 1) + 0.03) << "vertex " << q.vertex;
    EXPECT_LT(std::min((x - J.row(ankles[side])).norm(), (x - J.row(toes[side])).norm()),
              (x - J.row(joint(m, side == 0 ? "knee_l" : "knee_r"))).norm());
    EXPECT_LT((q.position - at.row(static_cast<Eigen::Index>(i)).transpose()).norm(), 1e-12);
  }
  EXPECT_EQ(left, static_cast<int>(prior.size()) - left);  // both feet alike
  EXPECT_LE(prior.size(), static_cast<std::size_t>(4 * perJoint));  // two joints per foot
  // At the rest pose IK's skeleton puts every prior point where the mesh has it.
  for (const IkTarget& q : prior)
    EXPECT_LT((q.position - m.shapeMean.row(q.vertex).transpose()).norm(), 0.01) << q.vertex;

  // A target on one foot: fewer of its vertices are unobserved, the other foot's stay.
  const int first = m.shapeMean(prior.front().vertex, 0) * J(ankles[0], 0) > 0 ? 0 : 1;
  std::vector<IkTarget> more = targets;
  more.push_back({-1, prior.front().vertex, prior.front().position, 1.0});
  int onFirst = 0, onOther = 0;
  for (const IkTarget& q : unobservedPartTargets(m, ik, more, perJoint))
    ++((m.shapeMean(q.vertex, 0) * J(ankles[0], 0) > 0 ? 0 : 1) == first ? onFirst : onOther);
  EXPECT_LT(onFirst, first == 0 ? left : static_cast<int>(prior.size()) - left);
  EXPECT_EQ(onOther, first == 0 ? static_cast<int>(prior.size()) - left : left);
  EXPECT_TRUE(unobservedPartTargets(m, ik, targets, 0).empty());
}

namespace {

Eigen::Matrix3d aboutX(double a) { return Eigen::Matrix3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())); }

/// An IK result on the model's mean skeleton with both knees bent by `knee` (rad).
IkResult kneesBent(const PanoManModel& m, double knee) {
  IkResult r;
  r.alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  r.joints.names = m.jointNames;
  r.joints.parents = m.jointParents;
  r.joints.rest = m.jointRegressor * m.shapeMean;
  r.pose.local.assign(static_cast<std::size_t>(m.numJoints()), Eigen::Matrix3d::Identity());
  r.theta = Eigen::VectorXd::Zero(3 * m.numJoints());
  for (const char* k : {"knee_l", "knee_r"}) {
    r.pose.local[static_cast<std::size_t>(joint(m, k))] = aboutX(knee);
    r.theta[3 * joint(m, k)] = knee;
  }
  return r;
}

}  // namespace

// The description is made of unit bone directions in the root's frame: turning the whole body
// or scaling its bones leaves it as it is, bending a knee changes it.
TEST(PosePrior, DescriptionIgnoresHeadingAndProportionsNotPose) {
  const PanoManModel m = templateModel();
  const std::vector<int> observed = {0, joint(m, "neck"), joint(m, "hip_l"), joint(m, "knee_l"),
                                     joint(m, "ankle_l"), joint(m, "shoulder_r"), joint(m, "wrist_r")};
  IkResult r = kneesBent(m, 0.7);
  const Eigen::VectorXd d = poseDescription(r.joints, r.pose, observed);
  ASSERT_EQ(d.size(), 3 * static_cast<Eigen::Index>(observed.size() - 1));
  for (Eigen::Index i = 0; i + 2 < d.size(); i += 3) EXPECT_NEAR(d.segment<3>(i).norm(), 1.0, 1e-12) << i;
  SkeletonPose turned = r.pose;
  turned.local[0] = Eigen::Matrix3d(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.2, 1.0, -0.3).normalized()));
  turned.rootTranslation = Eigen::Vector3d(0.3, -0.2, 2.0);
  EXPECT_LT((poseDescription(r.joints, turned, observed) - d).norm(), 1e-12);
  Joints scaled = r.joints;
  scaled.rest *= 1.3;
  EXPECT_LT((poseDescription(scaled, r.pose, observed) - d).norm(), 1e-12);
  const IkResult straight = kneesBent(m, 0.0);
  EXPECT_GT((poseDescription(straight.joints, straight.pose, observed) - d).norm(), 0.3);
  // The first joint must be an ancestor of the others.
  EXPECT_THROW(poseDescription(r.joints, r.pose, {joint(m, "knee_l"), joint(m, "neck")}), Error);
}

// Training poses where the feet follow the knees (bent: ankles +0.4 rad, straight: -0.4) turn
// the unobserved ankles of a fitted pose as its knees say; training poses whose ankles do not
// depend on the rest of the body leave them near the rest. Observed joints stay as IK had them.
TEST(PosePrior, TurnsUnobservedJointsAsTheNearestTrainingPosesAgree) {
  PanoManModel m = templateModel();
  const int nj = m.numJoints();
  const std::vector<int> observed = {0,
                                     joint(m, "neck"),
                                     joint(m, "hip_l"),
                                     joint(m, "hip_r"),
                                     joint(m, "knee_l"),
                                     joint(m, "knee_r"),
                                     joint(m, "ankle_l"),
                                     joint(m, "ankle_r")};
  const std::vector<int> unobserved = {joint(m, "ankle_l"), joint(m, "ankle_r"), joint(m, "toes_l"),
                                       joint(m, "toes_r")};
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_real_distribution<double> wide(-0.5, 0.5);
  auto rows = [&](bool coupled) {
    Eigen::MatrixXd theta = Eigen::MatrixXd::Zero(400, 3 * nj);
    for (Eigen::Index i = 0; i < theta.rows(); ++i) {
      const bool bent = i % 2 == 0;
      for (const char* k : {"knee_l", "knee_r"}) theta(i, 3 * joint(m, k)) = (bent ? 1.0 : 0.0) + noise(rng);
      theta(i, 3 * joint(m, "spine2")) = noise(rng);
      for (const char* a : {"ankle_l", "ankle_r"})
        for (int c = 0; c < 3; ++c)
          theta(i, 3 * joint(m, a) + c) = coupled ? (c == 0 ? (bent ? 0.4 : -0.4) + noise(rng) : noise(rng))
                                                  : wide(rng);
    }
    return theta;
  };
  auto ankleAboutX = [&](const IkResult& r, const char* a) {
    return Eigen::AngleAxisd(r.pose.local[static_cast<std::size_t>(joint(m, a))]).angle() *
           Eigen::AngleAxisd(r.pose.local[static_cast<std::size_t>(joint(m, a))]).axis().x();
  };

  // No prior in the model: nothing changes.
  IkResult none = kneesBent(m, 0.9);
  EXPECT_EQ(applyPosePrior(m, observed, unobserved, none), 0);
  EXPECT_TRUE(none.pose.local[static_cast<std::size_t>(joint(m, "ankle_l"))].isIdentity());

  m.posePriorTheta = rows(true);
  for (const double knee : {0.9, 0.1}) {
    IkResult r = kneesBent(m, knee);
    const IkResult before = r;
    ASSERT_EQ(applyPosePrior(m, observed, unobserved, r), 4);
    const double want = knee > 0.5 ? 0.4 : -0.4;
    for (const char* a : {"ankle_l", "ankle_r"}) {
      EXPECT_NEAR(ankleAboutX(r, a), want, 0.03) << a << " knee " << knee;
      const Eigen::Vector3d w = r.theta.segment<3>(3 * joint(m, a));
      const Eigen::AngleAxisd aa(r.pose.local[static_cast<std::size_t>(joint(m, a))]);
      EXPECT_LT((w - aa.angle() * aa.axis()).norm(), 1e-9) << "theta and pose agree, " << a;
    }
    for (const char* t : {"toes_l", "toes_r"})  // the training poses keep them at rest
      EXPECT_LT(Eigen::AngleAxisd(r.pose.local[static_cast<std::size_t>(joint(m, t))]).angle(), 0.03) << t;
    for (int j = 0; j < nj; ++j) {
      if (std::find(unobserved.begin(), unobserved.end(), j) != unobserved.end()) continue;
      EXPECT_TRUE(r.pose.local[static_cast<std::size_t>(j)].isApprox(before.pose.local[static_cast<std::size_t>(j)]))
          << m.jointNames[static_cast<std::size_t>(j)];
    }
  }
  // Ankles independent of the knees: the neighbours disagree, the estimate stays near the rest.
  m.posePriorTheta = rows(false);
  IkResult r = kneesBent(m, 0.9);
  applyPosePrior(m, observed, unobserved, r);
  for (const char* a : {"ankle_l", "ankle_r"})
    EXPECT_LT(Eigen::AngleAxisd(r.pose.local[static_cast<std::size_t>(joint(m, a))]).angle(), 0.1) << a;
  // No neighbours asked, or nothing observed but the root: no change.
  IkResult off = kneesBent(m, 0.9);
  EXPECT_EQ(applyPosePrior(m, observed, unobserved, off, PosePriorOptions{0, 100.0}), 0);
  EXPECT_EQ(applyPosePrior(m, {0}, unobserved, off), 0);
}
