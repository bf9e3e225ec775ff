// The theta -> beta MLP (paper Fig. 9): its forward pass and input checks on a synthetic model,
// and training it on the --quick dataset of the real template.
#include "core/model/theta_mlp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "core/data/synth.h"
#include "core/geometry/rla.h"
#include "core/io/dataset.h"
#include "core/io/template_mesh.h"
#include "core/model/beta_fit.h"
#include "core/model/model_eval.h"
#include "core/model/train.h"
#include "core/rig/template_rig.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

Eigen::VectorXd randomVector(Eigen::Index n, std::mt19937& rng) {
  std::normal_distribution<double> d(0.0, 1.0);
  return Eigen::VectorXd::NullaryExpr(n, [&] { return d(rng); });
}

/// Theta row `i` of subset `s` in double.
Eigen::VectorXd thetaRow(const DatasetSubset& s, int i) {
  return Eigen::Map<const Eigen::VectorXf>(
             s.theta.data() + static_cast<std::size_t>(i) * s.thetaColumns, s.thetaColumns)
      .cast<double>();
}

/// All beta of p in the MLP's output order (rl_body, rl_face, rl_hand, ra_body, ...).
Eigen::VectorXd allBeta(const ModelParams& p) {
  Eigen::VectorXd out(0);
  for (const auto& kind : p.beta)
    for (const Eigen::VectorXd& b : kind) {
      out.conservativeResize(out.size() + b.size());
      out.tail(b.size()) = b;
    }
  return out;
}

/// The --quick dataset of `panoman synth` in dir/data, read.
Dataset quickDataset(const TemplateRig& rig, const fs::path& dir) {
  SynthOptions so;
  so.outDir = (dir / "data").string();
  so.quick = true;
  synthesiseDataset(rig, so);
  return loadDataset(so.outDir, rig.topo);
}

}  // namespace

TEST(ThetaMlp, ThetaToBetaIsTheDocumentedForwardPass) {
  const PanoManModel m = testmodel::syntheticModel(testmesh::icosphere(1), {}, 31);
  ASSERT_TRUE(hasThetaMlp(m));
  const int nj = m.numJoints();
  EXPECT_EQ(thetaMlpThetaSize(m), 3 * nj + m.thetaMlp.expressions);
  std::mt19937 rng(32);
  const Eigen::VectorXd alpha = randomVector(4, rng);
  const Eigen::VectorXd theta = randomVector(thetaMlpThetaSize(m), rng);
  ModelParams p;
  thetaToBeta(m, alpha, theta, p);

  // By hand: x = (alpha padded to 10, theta without the root's 3), normalised, two ReLU layers.
  const ThetaMlp& t = m.thetaMlp;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(t.numInputs());
  x.head(4) = alpha;
  for (Eigen::Index i = 3; i < theta.size(); ++i) x[kModelShapeComponents + i - 3] = theta[i];
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = (x[i] - t.inputOffset[i]) / t.inputScale[i];
  Eigen::VectorXd h1 = t.b1, h2 = t.b2, y = t.b3;
  for (Eigen::Index r = 0; r < h1.size(); ++r) {
    for (Eigen::Index c = 0; c < x.size(); ++c) h1[r] += t.w1(r, c) * x[c];
    h1[r] = std::max(0.0, h1[r]);
  }
  for (Eigen::Index r = 0; r < h2.size(); ++r) {
    for (Eigen::Index c = 0; c < h1.size(); ++c) h2[r] += t.w2(r, c) * h1[c];
    h2[r] = std::max(0.0, h2[r]);
  }
  for (Eigen::Index r = 0; r < y.size(); ++r)
    for (Eigen::Index c = 0; c < h2.size(); ++c) y[r] += t.w3(r, c) * h2[c];
  EXPECT_GT(h2.maxCoeff(), 0.0);
  ASSERT_EQ(p.alpha.size(), kModelShapeComponents);
  EXPECT_EQ(p.alpha.head(4), alpha);
  EXPECT_TRUE(p.alpha.tail(6).isZero(0.0));
  const Eigen::VectorXd got = allBeta(p);
  ASSERT_EQ(got.size(), y.size());
  EXPECT_LE((got - y).cwiseAbs().maxCoeff(), 1e-12 * (1 + y.cwiseAbs().maxCoeff()));
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) EXPECT_EQ(p.beta[k][g].size(), m.numComponents(k, g));
  // The parameters evaluate.
  EXPECT_TRUE(evaluateModel(m, p).allFinite());

  // The root's three entries are ignored (RL / RA do not see a global rotation).
  Eigen::VectorXd turned = theta;
  turned.head(3) << 0.3, -1.2, 2.0;
  ModelParams q;
  thetaToBeta(m, alpha, turned, q);
  EXPECT_EQ(allBeta(q), got);
}

TEST(ThetaMlp, ThetaToBetaRejectsWrongSizesAndNonFiniteInput) {
  const PanoManModel m = testmodel::syntheticModel(testmesh::icosphere(1), {}, 33);
  const int n = thetaMlpThetaSize(m);
  ModelParams p;
  const Eigen::VectorXd alpha = Eigen::VectorXd::Zero(10), theta = Eigen::VectorXd::Zero(n);
  thetaToBeta(m, alpha, theta, p);  // fine
  thetaToBeta(m, Eigen::VectorXd(0), theta, p);
  testfiles::expectError([&] { thetaToBeta(m, Eigen::VectorXd::Zero(11), theta, p); },
                         {"alpha", "11", "at most 10"});
  testfiles::expectError([&] { thetaToBeta(m, alpha, Eigen::VectorXd::Zero(n - 1), p); },
                         {"theta", std::to_string(n - 1), std::to_string(n)});
  testfiles::expectError([&] { thetaToBeta(m, alpha, Eigen::VectorXd::Zero(n + 3), p); },
                         {"theta", std::to_string(n)});
  Eigen::VectorXd bad = theta;
  bad[n - 1] = std::numeric_limits<double>::quiet_NaN();
  testfiles::expectError([&] { thetaToBeta(m, alpha, bad, p); }, {"theta", "not finite"});
  Eigen::VectorXd badAlpha = alpha;
  badAlpha[2] = std::numeric_limits<double>::infinity();
  testfiles::expectError([&] { thetaToBeta(m, badAlpha, theta, p); }, {"alpha", "not finite"});

  testmodel::SynthSizes none;
  none.thetaHidden[0] = 0;
  const PanoManModel without = testmodel::syntheticModel(testmesh::icosphere(1), none, 34);
  EXPECT_FALSE(hasThetaMlp(without));
  EXPECT_EQ(thetaMlpThetaSize(without), 0);
  testfiles::expectError([&] { thetaToBeta(without, alpha, theta, p); }, {"no theta MLP"});
}

TEST(ThetaMlp, TrainedOnTheQuickDatasetBeatsTheBaselines) {
  const fs::path dir = testfiles::freshScratch("theta_mlp");
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  const Dataset data = quickDataset(rig, dir);
  const TrainOptions options = quickTrainOptions();
  TrainReport report;
  const PanoManModel m = trainModel(data, rig.topo, rig.mesh.V, rig.skeleton, options, &report);

  ASSERT_TRUE(hasThetaMlp(m));
  const ThetaMlpReport& r = report.thetaMlp;
  EXPECT_TRUE(r.trained) << r.note;
  EXPECT_TRUE(r.note.empty()) << r.note;
  const int nj = m.numJoints();
  EXPECT_EQ(thetaMlpThetaSize(m), data.subsets[0].thetaColumns);
  EXPECT_EQ(m.thetaMlp.numInputs(), kModelShapeComponents + 3 * (nj - 1) + m.thetaMlp.expressions);
  int outputs = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) outputs += m.numComponents(k, g);
  EXPECT_EQ(m.thetaMlp.numOutputs(), outputs);
  EXPECT_EQ(m.thetaMlp.w1.rows(), options.thetaMlpHidden[0]);
  EXPECT_EQ(m.thetaMlp.w2.rows(), options.thetaMlpHidden[1]);
  EXPECT_EQ(r.validationSamples, r.validation.samples);
  EXPECT_EQ(r.trainSamples + r.validationSamples,
            data.subsets[0].samples + data.subsets[1].samples + data.subsets[2].samples);
  EXPECT_TRUE(std::isfinite(r.validation.mse));
  EXPECT_GT(r.validation.mseZero, 0.0);
  EXPECT_EQ(r.validationBodyVertices.samples,
            std::min(kThetaMlpVertexSamples, r.validationBySubset[kGroupBody].samples));
  EXPECT_TRUE(std::isfinite(r.validationBodyVertices.meanMm));
  EXPECT_GE(r.validationBodyVertices.maxMm, r.validationBodyVertices.meanMm);
  const nlohmann::json j = toJson(report);
  EXPECT_EQ(j["theta_mlp"]["hidden"], nlohmann::json(options.thetaMlpHidden));
  EXPECT_TRUE(j["theta_mlp"]["validation"].contains("mse_mean"));
  EXPECT_TRUE(j["theta_mlp"]["validation_by_subset"].contains("hand"));

  // Over the samples (90 % of them trained on), the MLP's beta is nearer the robust fit than
  // both baselines: the samples' mean beta and beta = 0.
  std::vector<Eigen::VectorXd> fitted, predicted;
  for (const DatasetSubset& s : data.subsets)
    for (int i = 0; i < s.samples; ++i) {
      const int nv = rig.topo.numVertices();
      const Points rest = s.restOf(i, nv);
      const Rla rla = computeRla(rig.topo, rest, s.sample(i, nv));
      fitted.push_back(allBeta(fitBeta(m, rla.rl, rla.ra, true)));
      ModelParams p;
      thetaToBeta(m, fitAlpha(m, rest), thetaRow(s, i), p);
      predicted.push_back(allBeta(p));
    }
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(outputs);
  for (const auto& b : fitted) mean += b / static_cast<double>(fitted.size());
  double mlp = 0, meanErr = 0, zero = 0;
  for (std::size_t i = 0; i < fitted.size(); ++i) {
    mlp += (predicted[i] - fitted[i]).squaredNorm();
    meanErr += (mean - fitted[i]).squaredNorm();
    zero += fitted[i].squaredNorm();
  }
  std::printf("sum of squared beta errors over %zu samples: MLP %.4g, mean %.4g, zero %.4g\n",
              fitted.size(), mlp, meanErr, zero);
  EXPECT_LT(mlp, meanErr);
  EXPECT_LT(mlp, zero);

  // The file keeps it: what loads back gives the same beta as the model in memory (float32).
  const std::string path = (dir / "model.npz").string();
  saveModel(path, m);
  const PanoManModel l = loadModel(path);
  ASSERT_TRUE(hasThetaMlp(l));
  ModelParams a, b;
  const DatasetSubset& body = data.subsets[kGroupBody];
  const Eigen::VectorXd alpha = fitAlpha(m, body.restOf(0, rig.topo.numVertices()));
  thetaToBeta(m, alpha, thetaRow(body, 0), a);
  thetaToBeta(l, alpha, thetaRow(body, 0), b);
  EXPECT_LE((allBeta(a) - allBeta(b)).cwiseAbs().maxCoeff(),
            1e-4 * (1 + allBeta(a).cwiseAbs().maxCoeff()));
  EXPECT_EQ(toJson(describeModel(l, path))["theta_mlp"]["hidden"],
            nlohmann::json(options.thetaMlpHidden));

  // Retraining only the theta MLP (with mirrored samples) keeps everything else.
  PanoManModel re = l;
  TrainOptions mirrored = options;
  mirrored.thetaMlpMirror = true;
  mirrored.thetaMlpHidden = {16, 24};
  TrainReport rr;
  retrainThetaMlp(re, data, rig.topo, mirrored, &rr);
  EXPECT_EQ(re.thetaMlp.w1.rows(), 16);
  EXPECT_EQ(re.thetaMlp.w2.rows(), 24);
  EXPECT_EQ(rr.thetaMlp.mirroredSamples, rr.thetaMlp.trainSamples) << "the template is symmetric";
  EXPECT_EQ(re.mlp.w1, l.mlp.w1);
  EXPECT_EQ(re.shapeBasis, l.shapeBasis);
  EXPECT_EQ(re.components[kKindRa][kGroupHand].comp.toDense(),
            l.components[kKindRa][kGroupHand].comp.toDense());
  // Asking for no theta MLP is not a retraining.
  mirrored.thetaMlpHidden = {};
  testfiles::expectError([&] { retrainThetaMlp(re, data, rig.topo, mirrored); },
                         {"no theta MLP asked for"});
  mirrored.thetaMlpHidden = {8};
  testfiles::expectError([&] { retrainThetaMlp(re, data, rig.topo, mirrored); },
                         {"two hidden layers"});
}

TEST(ThetaMlp, ADatasetWithoutThetaTrainsNoThetaMlp) {
  const fs::path dir = testfiles::freshScratch("theta_mlp");
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  quickDataset(rig, dir);
  fs::remove(dir / "data" / "face" / "theta.npy");
  const Dataset data = loadDataset((dir / "data").string(), rig.topo);
  TrainOptions o = quickTrainOptions();
  o.mlpEpochs = 2;
  TrainReport report;
  PanoManModel m = trainModel(data, rig.topo, rig.mesh.V, rig.skeleton, o, &report);
  EXPECT_FALSE(hasThetaMlp(m));
  EXPECT_FALSE(report.thetaMlp.trained);
  EXPECT_NE(report.thetaMlp.note.find("face/theta.npy"), std::string::npos) << report.thetaMlp.note;
  EXPECT_NE(toJson(report)["theta_mlp"]["note"].get<std::string>().find("missing"),
            std::string::npos);
  // Retraining it is an error naming the file.
  testfiles::expectError([&] { retrainThetaMlp(m, data, rig.topo, o); },
                         {"face/theta.npy", "missing"});
  // A model of another mesh.
  const PanoManModel other = testmodel::syntheticModel(testmesh::icosphere(1), {}, 35);
  PanoManModel copy = other;
  testfiles::expectError([&] { retrainThetaMlp(copy, data, rig.topo, o); },
                         {"model's mesh differs"});
}
