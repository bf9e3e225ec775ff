// Training on the real template: the dataset reader, the trainer's invariants, the beta fit.
#include "core/model/train.h"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>

#include <cmath>
#include <filesystem>
#include <random>

#include "core/base/error.h"
#include "core/data/synth.h"
#include "core/io/dataset.h"
#include "core/io/npy_file.h"
#include "core/io/template_mesh.h"
#include "core/model/beta_fit.h"
#include "core/model/model_eval.h"
#include "core/model/sploc.h"
#include "core/rig/template_rig.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

fs::path scratch() { return testfiles::freshScratch("train"); }

/// The --quick dataset of `panoman synth` in `dir`.
void quickDataset(const TemplateRig& rig, const fs::path& dir) {
  SynthOptions o;
  o.outDir = dir.string();
  o.quick = true;
  synthesiseDataset(rig, o);
}

/// Replaces `path` (an .npy of floats) by the same array with element `flat` set to `value`.
void poke(const fs::path& path, std::size_t flat, float value) {
  NpyArray a = readNpy(path.string());
  std::vector<float> v = a.asFloats();
  v.at(flat) = value;
  writeNpy(path.string(), NpyArray::fromFloats(v, a.shape));
}

}  // namespace

TEST(Dataset, RejectsFoldersItCannotTrainOn) {
  const fs::path dir = scratch();
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  const fs::path good = dir / "good";
  quickDataset(rig, good);
  const Dataset d = loadDataset(good.string(), rig.topo);
  EXPECT_EQ(d.numVertices, rig.topo.numVertices());
  EXPECT_GE(d.identities, 2);
  for (const auto& s : d.subsets) {
    EXPECT_GT(s.samples, 0) << s.name;
    EXPECT_EQ(s.vertices.size(), static_cast<std::size_t>(s.samples) * d.numVertices * 3);
    EXPECT_EQ(s.theta.size(), static_cast<std::size_t>(s.samples) * s.thetaColumns);
  }

  auto damaged = [&](const std::string& name) {
    const fs::path p = dir / name;
    fs::copy(good, p, fs::copy_options::recursive);
    return p;
  };
  testfiles::expectError([&] { loadDataset((dir / "absent").string(), rig.topo); },
                         {"absent", "no such dataset folder"});
  {
    const fs::path p = damaged("missing");
    fs::remove(p / "hand" / "identity.npy");
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"hand/identity.npy", "missing"});
  }
  {
    const fs::path p = damaged("nan");
    poke(p / "face" / "vertices.npy", 17, std::nanf(""));
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"face/vertices.npy", "nan"});
  }
  {
    // A mesh of another topology: the first 100 vertices only.
    const fs::path p = damaged("topology");
    NpyArray a = readNpy((p / "body" / "vertices.npy").string());
    std::vector<float> v = a.asFloats(), cut;
    for (std::int64_t i = 0; i < a.shape[0]; ++i)
      for (int k = 0; k < 300; ++k) cut.push_back(v[static_cast<std::size_t>(i * a.shape[1] * 3 + k)]);
    writeNpy((p / "body" / "vertices.npy").string(), NpyArray::fromFloats(cut, {a.shape[0], 100, 3}));
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"body/vertices.npy", "100 vertices", "13380"});
  }
  {
    const fs::path p = damaged("identity");
    const auto ids = readNpy((p / "body" / "identity.npy").string()).asInt32();
    std::vector<std::int32_t> bad = ids;
    bad[0] = 9999;
    writeNpy((p / "body" / "identity.npy").string(),
             NpyArray::fromInt32(bad, {static_cast<std::int64_t>(bad.size())}));
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"body/identity.npy", "9999"});
  }
  {
    // A vertex moved far away: edges stretched beyond what a registered mesh can have.
    const fs::path p = damaged("stretched");
    poke(p / "hand" / "vertices.npy", 3 * 500, 50.0f);
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"hand/vertices.npy", "sample 0", "not registered"});
  }
  {
    // The slider identities the synthesis lists: each an identity, in increasing order.
    EXPECT_FALSE(d.sliderIdentities.empty());
    for (std::size_t k = 0; k < d.sliderIdentities.size(); ++k) {
      EXPECT_LT(d.sliderIdentities[k], d.identities);
      if (k > 0) {
        EXPECT_GT(d.sliderIdentities[k], d.sliderIdentities[k - 1]);
      }
    }
    const fs::path p = damaged("sliders");
    std::vector<std::int32_t> bad = d.sliderIdentities;
    bad.back() = d.identities;
    writeNpy((p / "shape" / "slider_identities.npy").string(),
             NpyArray::fromInt32(bad, {static_cast<std::int64_t>(bad.size())}));
    testfiles::expectError([&] { loadDataset(p.string(), rig.topo); },
                           {"shape/slider_identities.npy", std::to_string(d.identities)});
  }
  // Too few samples for the components asked.
  TrainOptions o = quickTrainOptions();
  o.groups[kGroupFace].components = d.subsets[kGroupFace].samples + 1;
  testfiles::expectError([&] { checkTrainable(d, o); }, {"face", "too few"});
}

TEST(Train, QuickModelKeepsTheInvariants) {
  const fs::path dir = scratch();
  const TemplateRig rig = buildTemplateRig(kTemplatePath, defaultAssetsDir());
  quickDataset(rig, dir / "data");
  const Dataset data = loadDataset((dir / "data").string(), rig.topo);
  const TrainOptions options = quickTrainOptions();
  TrainReport report;
  const PanoManModel trained =
      trainModel(data, rig.topo, rig.mesh.V, rig.skeleton, options, &report);
  const std::string path = (dir / "model.npz").string();
  saveModel(path, trained);
  const PanoManModel m = loadModel(path);

  // The file round-trips: saving what was loaded gives the same model again.
  saveModel((dir / "again.npz").string(), m);
  const PanoManModel again = loadModel((dir / "again.npz").string());
  EXPECT_EQ(again.shapeBasis, m.shapeBasis);
  EXPECT_EQ(again.mlp.w2, m.mlp.w2);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      EXPECT_EQ(again.components[k][g].comp.toDense(), m.components[k][g].comp.toDense());

  // The pose prior: every body sample's joint rotations (theta labels) and their mirror images
  // (each joint takes its left / right partner's axis-angle reflected through x = 0).
  {
    const int nj = m.numJoints();
    const Eigen::MatrixXd& prior = m.posePriorTheta;
    ASSERT_EQ(prior.cols(), 3 * nj);
    const DatasetSubset& body = data.subsets[kGroupBody];
    EXPECT_GE(prior.rows(), 1);
    EXPECT_LE(prior.rows(), 2 * body.samples);
    auto has = [&](const Eigen::RowVectorXd& r) {
      for (Eigen::Index i = 0; i < prior.rows(); ++i)
        if ((prior.row(i) - r).cwiseAbs().maxCoeff() < 1e-6) return true;
      return false;
    };
    auto partner = [&](int j) {
      std::string n = m.jointNames[static_cast<std::size_t>(j)];
      if (n.size() > 2 && n[n.size() - 2] == '_') n.back() = n.back() == 'l' ? 'r' : 'l';
      return static_cast<int>(std::find(m.jointNames.begin(), m.jointNames.end(), n) - m.jointNames.begin());
    };
    for (int i = 0; i < body.samples; ++i) {
      Eigen::RowVectorXd r(3 * nj), mirrored(3 * nj);
      for (int c = 0; c < 3 * nj; ++c)
        r[c] = body.theta[static_cast<std::size_t>(i) * static_cast<std::size_t>(body.thetaColumns) + static_cast<std::size_t>(c)];
      for (int j = 0; j < nj; ++j) {
        const int q = partner(j);
        mirrored.segment<3>(3 * j) << r[3 * q], -r[3 * q + 1], -r[3 * q + 2];
      }
      EXPECT_TRUE(has(r)) << "sample " << i;
      EXPECT_TRUE(has(mirrored)) << "mirror of sample " << i;
    }
  }

  // Counts as asked, six decompositions reported.
  ASSERT_EQ(report.decompositions.size(), 6u);
  for (int g = 0; g < kModelGroups; ++g)
    for (int k = 0; k < kModelKinds; ++k)
      EXPECT_EQ(m.numComponents(k, g), options.groups[static_cast<std::size_t>(g)].components);
  EXPECT_EQ(m.mlp.numHidden(), options.mlpHidden);

  // Face components never reach an edge with an end more than faceSupportBelowNeck_m below the
  // neck joint (issue 18: a face beta must not bend the body), yet every one has entries.
  {
    const double neck = rig.skin.joints.rest(rig.skeleton.index("neck"), 1);
    const double lowest = neck - options.faceSupportBelowNeck_m;
    for (int k = 0; k < kModelKinds; ++k) {
      const auto& C = m.components[k][kGroupFace].comp;
      for (int c = 0; c < C.cols(); ++c) {
        EXPECT_GT(C.col(c).nonZeros(), 0) << k << " " << c;
        for (Eigen::SparseMatrix<double>::InnerIterator it(C, c); it; ++it)
          for (int end = 0; end < 2; ++end)
            ASSERT_GT(rig.mesh.V(m.edges(it.row(), end), 1), lowest) << "face " << k << "." << c;
      }
    }
  }

  // alpha = 0 with the neutral beta is the template (rest pose: RL = RA = 0, R(0) = 0).
  EXPECT_FALSE(m.betaNeutral.has_value());
  const Eigen::VectorXd zeros = Eigen::VectorXd::Zero(m.mlp.numInputs());
  EXPECT_LT(mlpCorrection(m.mlp, zeros).cwiseAbs().maxCoeff(), 1e-9);
  const Points neutral = evaluateModel(m, neutralParams(m));
  EXPECT_LT((neutral - rig.mesh.V).cwiseAbs().maxCoeff(), 1e-6);

  // The cached evaluator is the one-shot path.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  ModelParams p = neutralParams(m);
  for (auto& kind : p.beta)
    for (auto& b : kind)
      for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = u(rng);
  p.alpha = Eigen::VectorXd::Constant(3, 0.5);
  ModelEvaluator evaluator(m);
  EXPECT_LT((evaluator.evaluate(p) - evaluateModel(m, p)).cwiseAbs().maxCoeff(), 1e-9);

  // Components are sparse and local: every non-zero lies within twice the largest support
  // radius of the component's largest entry (its centre is within one radius of it).
  const EdgeGeodesicDistance geodesic(rig.topo, rig.mesh.V);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const auto& C = m.components[k][g].comp;
      const double radius = options.groups[static_cast<std::size_t>(g)].maxSupport_m;
      for (int c = 0; c < C.outerSize(); ++c) {
        Eigen::Index peak = -1;
        double best = 0;
        for (Eigen::SparseMatrix<double>::InnerIterator it(C, c); it; ++it)
          if (std::abs(it.value()) > best) {
            best = std::abs(it.value());
            peak = it.row();
          }
        if (peak < 0) continue;
        const Eigen::VectorXd d = geodesic.from(static_cast<int>(peak));
        int nnz = 0;
        for (Eigen::SparseMatrix<double>::InnerIterator it(C, c); it; ++it, ++nnz)
          EXPECT_LE(d[it.row()], 2 * radius + 1e-9) << kModelGroupNames[g] << " component " << c;
        EXPECT_LT(nnz, m.numEdges() / 2) << kModelGroupNames[g] << " component " << c;
      }
    }

  // Retraining only the correction keeps shape and components and gives the MLP asked for.
  PanoManModel retrained = trained;
  TrainOptions small = options;
  small.mlpHidden = 16;
  small.mlpCoefficients = 4;
  small.mlpClip = 0;
  retrainCorrection(retrained, data, rig.topo, small);
  EXPECT_EQ(retrained.mlp.numHidden(), 16);
  EXPECT_EQ(retrained.mlp.numCoefficients(), 4);
  EXPECT_EQ(retrained.shapeBasis, trained.shapeBasis);
  EXPECT_EQ(retrained.components[kKindRa][kGroupBody].comp.toDense(),
            trained.components[kKindRa][kGroupBody].comp.toDense());
  EXPECT_LT(mlpCorrection(retrained.mlp, zeros).cwiseAbs().maxCoeff(), 1e-9);
  small.mlpValidation = 0.0;
  testfiles::expectError([&] { retrainCorrection(retrained, data, rig.topo, small); },
                         {"too few to train and validate"});

  // The shape basis: alpha is recovered from the rest shape it makes.
  Eigen::VectorXd alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  alpha.head(3) << 1.0, -0.5, 0.25;
  const Eigen::VectorXd back = fitAlpha(m, modelRestShape(m, alpha));
  EXPECT_LT((modelRestShape(m, back) - modelRestShape(m, alpha)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(BetaFit, RecoversBlendsAndIgnoresSpikesWhenRobust) {
  const TriMesh mesh = testmesh::icosphere(2);
  testmodel::SynthSizes sizes;
  sizes.betaNeutral = false;
  sizes.density = 0.3;
  const PanoManModel m = testmodel::syntheticModel(mesh, sizes, 5);
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  ModelParams p = neutralParams(m);
  for (auto& kind : p.beta)
    for (auto& b : kind)
      for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = n(rng);
  const BetaFitter fit(m, kKindRa);
  const Eigen::VectorXd x = fit.blend(p);

  for (const Solver solver : {Solver::Own, Solver::Ceres}) {
    SCOPED_TRACE(solverName(solver));
    // Exact data: both fits reproduce it.
    for (bool robust : {false, true}) {
      ModelParams q = neutralParams(m);
      fit.fit(x, q, robust, solver);
      EXPECT_LT((fit.blend(q) - x).norm(), 1e-8 * x.norm()) << robust;
    }
    // A few spikes (a crease the components cannot make): the robust fit stays closer, and its
    // Huber objective is below the least-squares weights'.
    Eigen::VectorXd spiked = x;
    for (int e : {3, 40, 77}) spiked[e] += 3.0;
    ModelParams plain = neutralParams(m), robust = neutralParams(m);
    fit.fit(spiked, plain, false, solver);
    fit.fit(spiked, robust, true, solver);
    EXPECT_LT((fit.blend(robust) - x).norm(), (fit.blend(plain) - x).norm());
    EXPECT_LT(fit.huberObjective(spiked, robust), fit.huberObjective(spiked, plain));
  }
  ModelParams q = neutralParams(m);
  testfiles::expectError([&] { fit.fit(Eigen::VectorXd::Zero(3), q); }, {"beta fit", "edges"});
}

TEST(HeldOut, RigidAlignmentRemovesRigidMotionOnly) {
  const TriMesh mesh = testmesh::icosphere(2);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Points moved = (mesh.V * R.transpose()).rowwise() + Eigen::RowVector3d(0.3, -2, 5);
  const AlignedError same = rigidAlignedError(moved, mesh.V);
  EXPECT_LT(same.max, 1e-12);
  Points bumped = mesh.V;
  bumped(0, 0) += 0.1;
  const AlignedError bump = rigidAlignedError(moved, bumped);
  EXPECT_GT(bump.max, 0.05);
  std::vector<char> region(static_cast<std::size_t>(mesh.V.rows()), 0);
  region[5] = 1;
  EXPECT_LT(rigidAlignedError(moved, bumped, region).regionMean, bump.max);
}

namespace {

/// R = U diag(s) V^T with random orthonormal U (d by r), V (N by r) and s_i = 0.9^i.
Eigen::MatrixXf decayingMatrix(Eigen::Index d, Eigen::Index N, Eigen::Index r, Eigen::MatrixXd& U) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto orthonormal = [&](Eigen::Index rows) {
    const Eigen::MatrixXd G = Eigen::MatrixXd(rows, r).unaryExpr([&](double) { return normal(rng); });
    return Eigen::MatrixXd(Eigen::HouseholderQR<Eigen::MatrixXd>(G).householderQ() *
                           Eigen::MatrixXd::Identity(rows, r));
  };
  U = orthonormal(d);
  const Eigen::MatrixXd V = orthonormal(N);
  Eigen::VectorXd s(r);
  for (Eigen::Index i = 0; i < r; ++i) s[i] = std::pow(0.9, static_cast<double>(i));
  return (U * s.asDiagonal() * V.transpose()).cast<float>();
}

}  // namespace

// Both of residualBasis's paths (the Gram matrix for few columns, the randomised subspace
// iteration for many) give orthonormal rows spanning the leading left singular subspace.
TEST(ResidualBasis, SpansTheLeadingSingularSubspaceOnBothPaths) {
  for (const Eigen::Index N : {Eigen::Index{60}, Eigen::Index{900}}) {
    Eigen::MatrixXd U;
    const Eigen::MatrixXf R = decayingMatrix(2000, N, 50, U);
    const int P = 12;
    const Eigen::MatrixXd B = residualBasis(R, P, 3).cast<double>();
    ASSERT_EQ(B.rows(), P) << N;
    ASSERT_EQ(B.cols(), R.rows()) << N;
    EXPECT_LT((B * B.transpose() - Eigen::MatrixXd::Identity(P, P)).cwiseAbs().maxCoeff(), 1e-4) << N;
    // Cosines of the principal angles between span(B^T) and the leading P columns of U.
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B * U.leftCols(P));
    EXPECT_GT(svd.singularValues().minCoeff(), 1 - 1e-3) << N;
    // Ordered by singular value: row i is (up to sign) the i-th singular vector.
    for (int i = 0; i < 3; ++i)
      EXPECT_GT(std::abs(B.row(i).dot(U.col(i))), 0.99) << N << " row " << i;
  }
  Eigen::MatrixXd U;
  EXPECT_EQ(residualBasis(decayingMatrix(30, 20, 10, U), 25, 1).rows(), 20);  // at most N rows
}

namespace {

/// Squared error, summed over the columns of c (pool coefficients), of a head's reconstruction
/// c ~ B0 basis^T analysis B0^T c, in the metric Mr.
double headErrorInMetric(const Eigen::MatrixXd& B0, const Eigen::MatrixXd& basis,
                         const Eigen::MatrixXd& analysis, const Eigen::MatrixXd& c,
                         const Eigen::MatrixXd& Mr) {
  const Eigen::MatrixXd r = B0.transpose() * c;
  const Eigen::MatrixXd back = B0 * (basis.transpose() * (analysis * r));
  const Eigen::MatrixXd e = c - back;
  return (e.transpose() * Mr * e).trace();
}

}  // namespace

TEST(MetricHead, IsBiorthogonalCarriesTheMetricAndBeatsThePlainPcaHeadInIt) {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto gaussian = [&](Eigen::Index rows, Eigen::Index cols) {
    return Eigen::MatrixXd(rows, cols).unaryExpr([&](double) { return normal(rng); }).eval();
  };
  const Eigen::Index d = 150, P0 = 20, N = 400;
  const int P = 6;
  Eigen::MatrixXd B0 = Eigen::HouseholderQR<Eigen::MatrixXd>(gaussian(d, P0)).householderQ() *
                       Eigen::MatrixXd::Identity(d, P0);
  B0.transposeInPlace();  // P0 by d, orthonormal rows
  // Coefficients whose variance falls along the pool, and a metric that weighs the small-variance
  // directions most: the plain PCA head keeps the wrong directions for this metric.
  Eigen::VectorXd scale(P0), weight(P0);
  for (Eigen::Index i = 0; i < P0; ++i) {
    scale[i] = std::pow(0.8, static_cast<double>(i));
    weight[i] = std::pow(1.25, static_cast<double>(i));
  }
  const Eigen::MatrixXd c = scale.asDiagonal() * gaussian(P0, N);
  const Eigen::MatrixXd A = gaussian(P0, P0) * 0.2 + Eigen::MatrixXd::Identity(P0, P0);
  const Eigen::MatrixXd M = A.transpose() * weight.cwiseAbs2().asDiagonal() * A;
  const double ridge = 0.01;
  Eigen::MatrixXd Mr = M;
  Mr.diagonal().array() += ridge * M.diagonal().mean();

  const MetricHead h = metricHead(B0.cast<float>(), c.cast<float>(), M, ridge, P);
  ASSERT_EQ(h.basis.rows(), P);
  ASSERT_EQ(h.analysis.rows(), P);
  ASSERT_EQ(h.basis.cols(), d);
  ASSERT_EQ(h.metric.rows(), P);
  const Eigen::MatrixXd basis = h.basis.cast<double>(), analysis = h.analysis.cast<double>();
  // z = analysis (basis^T z): the head's coefficients come back.
  EXPECT_LT((analysis * basis.transpose() - Eigen::MatrixXd::Identity(P, P)).cwiseAbs().maxCoeff(),
            1e-4);
  // z^T metric z is the pool metric of the residual basis^T z.
  const Eigen::MatrixXd z = gaussian(P, 5);
  const Eigen::MatrixXd cz = B0 * (basis.transpose() * z);
  const double viaPool = (cz.transpose() * M * cz).trace(), viaHead = (z.transpose() * h.metric * z).trace();
  EXPECT_NEAR(viaHead, viaPool, 1e-4 * viaPool);
  // In the ridged metric it approximates the residuals better than the plain PCA head (the
  // leading P left singular vectors of the residuals, orthogonal projection) by a clear margin.
  const Eigen::MatrixXd r = B0.transpose() * c;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeThinU);
  const Eigen::MatrixXd pca = svd.matrixU().leftCols(P).transpose();
  const double metricError = headErrorInMetric(B0, basis, analysis, c, Mr);
  const double pcaError = headErrorInMetric(B0, pca, pca, c, Mr);
  EXPECT_LT(metricError, 0.8 * pcaError);
  // And better than any small rotation of its own subspace mixed with the rest of the pool.
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::MatrixXd mixed = basis + 0.05 * gaussian(P, P0) * B0;
    const Eigen::MatrixXd T = mixed.transpose();  // residuals r ~ T y, y the Mr-optimal fit
    const Eigen::MatrixXd Tc = B0 * T;             // in pool coordinates
    const Eigen::MatrixXd gram = Tc.transpose() * Mr * Tc;
    const Eigen::MatrixXd best = gram.ldlt().solve(Tc.transpose() * Mr);  // y = best c
    const Eigen::MatrixXd e = c - Tc * (best * c);
    EXPECT_LE(metricError, (e.transpose() * Mr * e).trace() * (1 + 1e-6)) << trial;
  }
  // With the identity metric and no ridge, it is the plain PCA head's subspace.
  const MetricHead id =
      metricHead(B0.cast<float>(), c.cast<float>(), Eigen::MatrixXd::Identity(P0, P0), 0.0, P);
  const Eigen::JacobiSVD<Eigen::MatrixXd> angles(id.basis.cast<double>() * pca.transpose());
  EXPECT_GT(angles.singularValues().minCoeff(), 1 - 1e-3);
}
