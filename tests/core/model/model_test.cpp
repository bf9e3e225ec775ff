#include "core/model/model.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "core/base/error.h"
#include "core/io/npz.h"
#include "core/io/template_mesh.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;
using testmodel::q;
using testmodel::randomDense;
using testmodel::randomSparse;
using testmodel::syntheticModel;
using testmodel::SynthSizes;

fs::path testDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(PANOMAN_TEST_TMP) / "model" / info->test_suite_name() / info->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void expectSparseIdentical(const Eigen::SparseMatrix<double>& a0,
                           const Eigen::SparseMatrix<double>& b0) {
  Eigen::SparseMatrix<double> a = a0, b = b0;
  a.makeCompressed();
  b.makeCompressed();
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  ASSERT_EQ(a.nonZeros(), b.nonZeros());
  for (Eigen::Index c = 0; c <= a.cols(); ++c)
    EXPECT_EQ(a.outerIndexPtr()[c], b.outerIndexPtr()[c]);
  for (Eigen::Index i = 0; i < a.nonZeros(); ++i) {
    EXPECT_EQ(a.innerIndexPtr()[i], b.innerIndexPtr()[i]);
    EXPECT_EQ(a.valuePtr()[i], b.valuePtr()[i]);
  }
}

TEST(ModelFile, RoundTripIsBitExact) {
  const fs::path dir = testDir();
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 1);
  const std::string p1 = (dir / "a.npz").string(), p2 = (dir / "b.npz").string();
  saveModel(p1, m);
  const PanoManModel l = loadModel(p1);
  EXPECT_EQ(l.formatVersion, kModelFormatVersion);
  EXPECT_EQ(l.faces, m.faces);
  EXPECT_EQ(l.edges, m.edges);
  EXPECT_EQ(l.shapeMean, m.shapeMean);
  EXPECT_EQ(l.shapeBasis, m.shapeBasis);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      EXPECT_EQ(l.components[k][g].mean, m.components[k][g].mean);
      expectSparseIdentical(l.components[k][g].comp, m.components[k][g].comp);
      ASSERT_TRUE(l.betaNeutral);
      EXPECT_EQ((*l.betaNeutral)[k][g], (*m.betaNeutral)[k][g]);
    }
  EXPECT_EQ(l.mlp.w1, m.mlp.w1);
  EXPECT_EQ(l.mlp.b1, m.mlp.b1);
  EXPECT_EQ(l.mlp.w2, m.mlp.w2);
  EXPECT_EQ(l.mlp.b2, m.mlp.b2);
  EXPECT_EQ(l.mlp.basis, m.mlp.basis);
  EXPECT_EQ(l.mlp.basisMean, m.mlp.basisMean);
  ASSERT_TRUE(hasThetaMlp(l));
  EXPECT_EQ(l.thetaMlp.expressions, m.thetaMlp.expressions);
  {
    auto arrays = [](const ThetaMlp& t) {
      return std::vector<Eigen::MatrixXd>{t.inputOffset, t.inputScale, t.w1, t.b1,
                                          t.w2,          t.b2,         t.w3, t.b3};
    };
    const std::vector<Eigen::MatrixXd> la = arrays(l.thetaMlp), ma = arrays(m.thetaMlp);
    for (std::size_t i = 0; i < la.size(); ++i) {
      ASSERT_EQ(la[i].rows(), ma[i].rows()) << i;
      ASSERT_EQ(la[i].cols(), ma[i].cols()) << i;
      EXPECT_EQ(la[i], ma[i]) << "theta MLP array " << i;
    }
  }
  EXPECT_EQ(l.jointNames, m.jointNames);
  EXPECT_EQ(l.jointParents, m.jointParents);
  expectSparseIdentical(l.jointRegressor, m.jointRegressor);
  EXPECT_EQ(l.trainingData, m.trainingData);
  EXPECT_EQ(l.date, m.date);

  // Saving the loaded model again writes identical arrays.
  saveModel(p2, l);
  const NpzArchive a = readNpz(p1), b = readNpz(p2);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, arr] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_EQ(arr.dtype, b.at(name).dtype) << name;
    EXPECT_EQ(arr.shape, b.at(name).shape) << name;
    EXPECT_EQ(arr.bytes, b.at(name).bytes) << name;
  }
  // The documented array set, with the expected dtypes.
  EXPECT_EQ(a.at("format_version").dtype, DType::Int32);
  EXPECT_TRUE(a.at("format_version").shape.empty());
  EXPECT_EQ(a.at("shape_basis").shape, (std::vector<std::int64_t>{10, m.numVertices(), 3}));
  EXPECT_EQ(a.at("rl_face_comp_shape").asInt32(), (std::vector<std::int32_t>{m.numEdges(), 3}));
  EXPECT_EQ(a.at("mlp_basis").dtype, DType::Float32);
  EXPECT_EQ(a.at("info_date").dtype, DType::Unicode);
  EXPECT_EQ(a.at("theta_mlp_expressions").dtype, DType::Int32);
  EXPECT_TRUE(a.at("theta_mlp_expressions").shape.empty());
  EXPECT_EQ(a.at("theta_mlp_w1").shape,
            (std::vector<std::int64_t>{m.thetaMlp.w1.rows(), 10 + 3 * 2 + 2}));
  EXPECT_EQ(a.at("theta_mlp_w3").dtype, DType::Float32);
  // format_version, faces, edges, shape x2, 6 x (mean, 4 CSC, beta_neutral), joints 2 + 4,
  // mlp 6, theta mlp 9, info 2.
  EXPECT_EQ(a.size(), 3u + 2 + 6 * 6 + 2 + 4 + 6 + 9 + 2);
}

TEST(ModelFile, WithoutBetaNeutralOrMlp) {
  const fs::path dir = testDir();
  SynthSizes s;
  s.betaNeutral = false;
  s.hidden = 0;
  s.coeffs = 0;
  s.thetaHidden[0] = 0;
  const PanoManModel m = syntheticModel(testmesh::icosphere(1), s, 2);
  const std::string p = (dir / "m.npz").string();
  saveModel(p, m);
  EXPECT_EQ(readNpz(p).count("theta_mlp_w1"), 0u);
  const PanoManModel l = loadModel(p);
  EXPECT_FALSE(l.betaNeutral);
  EXPECT_EQ(l.mlp.numHidden(), 0);
  EXPECT_FALSE(hasThetaMlp(l));
  EXPECT_EQ(thetaMlpThetaSize(l), 0);
  const ModelParams n = neutralParams(l);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) EXPECT_TRUE(n.beta[k][g].isZero(0.0));
}

TEST(ModelFile, AFileWithoutTheThetaMlpLoads) {
  // A file written before the theta MLP existed: the same arrays without theta_mlp_*.
  const fs::path dir = testDir();
  const std::string p = (dir / "m.npz").string(), old = (dir / "old.npz").string();
  saveModel(p, syntheticModel(testmesh::icosphere(1), {}, 2));
  NpzArchive a = readNpz(p);
  std::erase_if(a, [](const auto& kv) { return kv.first.rfind("theta_mlp_", 0) == 0; });
  writeNpz(old, a);
  const PanoManModel l = loadModel(old);
  EXPECT_FALSE(hasThetaMlp(l));
  EXPECT_TRUE(l.thetaMlp.empty());
  EXPECT_GT(l.mlp.numHidden(), 0);
  EXPECT_EQ(toJson(describeModel(l, old))["theta_mlp"]["hidden"], nlohmann::json::array());
}

// Writes `a` after `damage` and expects loadModel to fail naming the file and `array`.
void expectRejected(const fs::path& dir, const NpzArchive& good,
                    const std::function<void(NpzArchive&)>& damage, const std::string& array,
                    const std::string& what) {
  NpzArchive a = good;
  damage(a);
  const std::string p = (dir / "bad.npz").string();
  writeNpz(p, a);
  try {
    loadModel(p);
    ADD_FAILURE() << what << ": accepted";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p), std::string::npos) << what << ": " << msg;
    EXPECT_NE(msg.find("'" + array + "'"), std::string::npos) << what << ": " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << what << ": " << msg;
  }
}

TEST(ModelFile, RejectsDamagedFiles) {
  const fs::path dir = testDir();
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 3);
  const std::string path = (dir / "good.npz").string();
  saveModel(path, m);
  const NpzArchive good = readNpz(path);

  // Every array is required (the six beta_neutral ones once any is present).
  for (const auto& entry : good) {
    const std::string& name = entry.first;
    expectRejected(
        dir, good, [&](NpzArchive& a) { a.erase(name); }, name, "missing " + name);
  }

  // Wrong dtype: float32 arrays as float64, int32 as int64, strings as numbers.
  for (const auto& entry : good) {
    const std::string& name = entry.first;
    expectRejected(
        dir, good,
        [&](NpzArchive& a) {
          const NpyArray& x = a.at(name);
          if (x.dtype == DType::Float32) {
            const std::vector<float> f = x.asFloats();
            a[name] = NpyArray::fromDoubles(std::vector<double>(f.begin(), f.end()), x.shape);
          } else if (x.dtype == DType::Int32) {
            const std::vector<std::int32_t> i = x.asInt32();
            a[name] = NpyArray::fromInt64(std::vector<std::int64_t>(i.begin(), i.end()), x.shape);
          } else {
            a[name] =
                NpyArray::fromFloats(std::vector<float>(static_cast<size_t>(x.size()), 0), x.shape);
          }
        },
        name, "dtype of " + name);
  }

  // Wrong shapes.
  auto reshape = [](const std::string& name, std::vector<std::int64_t> shape) {
    return [=](NpzArchive& a) { a[name].shape = shape; };
  };
  const std::int64_t nv = m.numVertices(), ne = m.numEdges();
  expectRejected(dir, good, reshape("shape_mean", {3, nv}), "shape_mean", "shape_mean 3 x V");
  expectRejected(dir, good, reshape("shape_basis", {5, 2 * nv, 3}), "shape_basis", "basis 5");
  expectRejected(dir, good, reshape("faces", {3, m.numFaces()}), "faces", "faces transposed");
  expectRejected(dir, good, reshape("mlp_w1", {8, 5}), "mlp_w1", "w1 transposed");
  expectRejected(dir, good, reshape("mlp_basis", {6 * ne, 1}), "mlp_basis", "basis flattened");
  {
    auto shorter = [](const std::string& name) {
      return [=](NpzArchive& a) {
        std::vector<float> f = a.at(name).asFloats();
        f.pop_back();
        a[name] = NpyArray::fromFloats(f);
      };
    };
    expectRejected(dir, good, shorter("ra_hand_mean"), "ra_hand_mean", "short mean");
    expectRejected(dir, good, shorter("mlp_b2"), "mlp_b2", "short b2");
    expectRejected(dir, good, shorter("mlp_basis_mean"), "mlp_basis_mean", "short basis mean");
    expectRejected(dir, good, shorter("rl_body_beta_neutral"), "rl_body_beta_neutral", "short");
    expectRejected(dir, good, shorter("rl_face_comp_data"), "rl_face_comp_data", "short data");
  }
  expectRejected(
      dir, good,
      [](NpzArchive& a) {
        a["ra_face_comp_shape"] = NpyArray::fromInt32(std::vector{480, 2});
      },
      "ra_face_comp_shape", "K differs between the kinds");

  // The theta MLP: shapes against each other, #J, #X and sum K_g; scales > 0.
  {
    const ThetaMlp& t = m.thetaMlp;
    const std::int64_t h1 = t.w1.rows(), h2 = t.w2.rows(), d = t.numInputs(), o = t.numOutputs();
    expectRejected(dir, good, reshape("theta_mlp_w1", {d, h1}), "theta_mlp_w1", "w1 transposed");
    expectRejected(dir, good, reshape("theta_mlp_w2", {h1, h2}), "theta_mlp_w2", "w2 transposed");
    auto resized = [](const std::string& name, std::vector<std::int64_t> shape) {
      return [=](NpzArchive& a) {
        std::int64_t n = 1;
        for (const std::int64_t e : shape) n *= e;
        a[name] = NpyArray::fromFloats(std::vector<float>(static_cast<size_t>(n), 0.5f), shape);
      };
    };
    expectRejected(dir, good, resized("theta_mlp_w3", {o + 1, h2}), "theta_mlp_w3",
                   "w3 rows beyond sum K");
    expectRejected(dir, good, resized("theta_mlp_b3", {o - 1}), "theta_mlp_b3", "short b3");
    expectRejected(dir, good, resized("theta_mlp_b1", {h1 + 1}), "theta_mlp_b1", "long b1");
    expectRejected(dir, good, resized("theta_mlp_input_offset", {d - 3}), "theta_mlp_input_offset",
                   "offset for another joint count");
    expectRejected(dir, good, resized("theta_mlp_w1", {0, d}), "theta_mlp_w1", "no hidden units");
    expectRejected(
        dir, good,
        [&](NpzArchive& a) {
          a["theta_mlp_expressions"] = NpyArray::scalarInt32(t.expressions + 1);
        },
        "theta_mlp_input_offset", "#X does not match the inputs");
    expectRejected(
        dir, good, [&](NpzArchive& a) { a["theta_mlp_expressions"] = NpyArray::scalarInt32(-1); },
        "theta_mlp_expressions", "negative #X");
    for (const float bad : {0.0f, -1.0f})
      expectRejected(
          dir, good,
          [&](NpzArchive& a) {
            std::vector<float> f = a.at("theta_mlp_input_scale").asFloats();
            f[1] = bad;
            a["theta_mlp_input_scale"] =
                NpyArray::fromFloats(f, a.at("theta_mlp_input_scale").shape);
          },
          "theta_mlp_input_scale", "scale not positive");
  }
  expectRejected(
      dir, good,
      [](NpzArchive& a) {
        a["joint_parents"] = NpyArray::fromInt32(std::vector{-1, 0});
      },
      "joint_parents", "too few parents");

  // NaN / infinity in every float array that has elements.
  for (const auto& entry : good) {
    const std::string& name = entry.first;
    if (entry.second.dtype == DType::Float32 && entry.second.size() > 0)
      expectRejected(
          dir, good,
          [&](NpzArchive& a) {
            std::vector<float> f = a.at(name).asFloats();
            f[f.size() / 2] = name.size() % 2 ? std::numeric_limits<float>::quiet_NaN()
                                              : std::numeric_limits<float>::infinity();
            a[name] = NpyArray::fromFloats(f, a.at(name).shape);
          },
          name, "non-finite " + name);
  }

  // CSC structure.
  auto editInts = [](const std::string& name, std::function<void(std::vector<std::int32_t>&)> f) {
    return [=](NpzArchive& a) {
      std::vector<std::int32_t> v = a.at(name).asInt32();
      f(v);
      a[name] = NpyArray::fromInt32(v, a.at(name).shape);
    };
  };
  for (const std::string c : {"rl_body_comp", "ra_hand_comp", "joint_regressor"}) {
    expectRejected(dir, good,
                   editInts(c + "_indptr",
                            [](auto& v) {
                              for (size_t i = 1; i + 1 < v.size(); ++i)
                                if (v[i] > 0) {
                                  v[i] = v[i + 1] + 1;  // later column starts before this one
                                  break;
                                }
                            }),
                   c + "_indptr", "non-monotone indptr of " + c);
    expectRejected(dir, good, editInts(c + "_indptr", [](auto& v) { v[0] = 1; }), c + "_indptr",
                   "indptr not at 0");
    expectRejected(dir, good, editInts(c + "_indptr", [](auto& v) { v.back() -= 1; }),
                   c + "_indptr", "indptr not ending at nnz");
    expectRejected(dir, good, editInts(c + "_indices", [](auto& v) { v[v.size() / 2] = 100000; }),
                   c + "_indices", "index out of range in " + c);
    expectRejected(dir, good, editInts(c + "_indices", [](auto& v) { v[0] = -1; }), c + "_indices",
                   "negative index in " + c);
    expectRejected(dir, good,
                   editInts(c + "_indices",
                            [&](auto& v) {
                              // Find two entries of one column and swap them.
                              const std::vector<std::int32_t> ptr =
                                  good.at(c + "_indptr").asInt32();
                              for (size_t col = 0; col + 1 < ptr.size(); ++col)
                                if (ptr[col + 1] - ptr[col] >= 2) {
                                  std::swap(v[static_cast<size_t>(ptr[col])],
                                            v[static_cast<size_t>(ptr[col]) + 1]);
                                  return;
                                }
                            }),
                   c + "_indices", "unsorted indices in " + c);
  }

  // Topology.
  expectRejected(dir, good, editInts("edges", [](auto& v) { std::swap(v[1], v[3]); }), "edges",
                 "edges reordered");
  expectRejected(dir, good, editInts("edges", [](auto& v) { v[5] = v[5] == 0 ? 1 : 0; }), "edges",
                 "edge changed");
  expectRejected(dir, good, editInts("faces", [&](auto& v) { v[7] = static_cast<int>(nv); }),
                 "faces", "face index out of range");
  expectRejected(dir, good, editInts("faces", [](auto& v) { std::swap(v[0], v[1]); }), "faces",
                 "flipped face");
  expectRejected(dir, good, editInts("format_version", [](auto& v) { v[0] = kModelFormatVersion + 1; }),
                 "format_version", "future version");
  expectRejected(dir, good, editInts("format_version", [](auto& v) { v[0] = 1; }), "format_version",
                 "version 1");
  {  // A version-1 file says how to rebuild.
    NpzArchive a = good;
    editInts("format_version", [](auto& v) { v[0] = 1; })(a);
    const std::string p = (dir / "v1.npz").string();
    writeNpz(p, a);
    try {
      loadModel(p);
      ADD_FAILURE() << "version 1 accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("panoman build-model"), std::string::npos) << e.what();
    }
  }
  expectRejected(dir, good, editInts("joint_parents", [](auto& v) { v[2] = 2; }), "joint_parents",
                 "self parent");
  expectRejected(
      dir, good,
      [](NpzArchive& a) {
        a["joint_names"] = NpyArray::fromStrings({"a", "b", "a"});
      },
      "joint_names", "repeated joint name");

  // Truncated files: cut at several lengths, every one rejected naming the file.
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  const std::string cut = (dir / "cut.npz").string();
  for (const double f : {0.0, 0.001, 0.1, 0.37, 0.5, 0.73, 0.9, 0.999}) {
    const size_t n = static_cast<size_t>(f * static_cast<double>(bytes.size()));
    {
      std::ofstream out(cut, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(n));
    }
    try {
      loadModel(cut);
      ADD_FAILURE() << "truncated at " << n << " accepted";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(cut), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
}

// The pose prior is one optional array: a model saves and loads it bit-exactly, loads without
// it, and rejects it when its width is not 3 #J, it has no rows or a value is not finite.
TEST(ModelFile, PosePriorIsOptionalAndChecked) {
  const fs::path dir = testDir();
  PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 5);
  std::mt19937 rng(2);
  m.posePriorTheta = testmodel::randomDense(7, 3 * m.numJoints(), 0.5, rng);
  const std::string path = (dir / "prior.npz").string();
  saveModel(path, m);
  const PanoManModel l = loadModel(path);
  EXPECT_EQ(l.posePriorTheta, m.posePriorTheta);
  EXPECT_EQ(toJson(describeModel(l, path))["pose_prior_poses"], 7);
  const NpzArchive good = readNpz(path);
  ASSERT_EQ(good.count("pose_prior_theta"), 1u);
  {
    NpzArchive a = good;
    a.erase("pose_prior_theta");
    const std::string p = (dir / "without.npz").string();
    writeNpz(p, a);
    EXPECT_EQ(loadModel(p).posePriorTheta.size(), 0);
  }
  const std::int64_t cols = 3 * m.numJoints();
  auto with = [](std::vector<float> values, std::vector<std::int64_t> shape) {
    return [=](NpzArchive& a) { a["pose_prior_theta"] = NpyArray::fromFloats(values, shape); };
  };
  expectRejected(dir, good, with(std::vector<float>(7 * (cols + 1), 0.1f), {7, cols + 1}),
                 "pose_prior_theta", "width not 3 #J");
  expectRejected(dir, good, with(std::vector<float>(cols, 0.1f), {cols}), "pose_prior_theta",
                 "one-dimensional");
  expectRejected(dir, good, with({}, {0, cols}), "pose_prior_theta", "no rows");
  std::vector<float> nan(static_cast<std::size_t>(2 * cols), 0.1f);
  nan[3] = std::numeric_limits<float>::quiet_NaN();
  expectRejected(dir, good, with(nan, {2, cols}), "pose_prior_theta", "NaN");
}

TEST(ModelFile, SaveRejectsInconsistentModel) {
  const fs::path dir = testDir();
  PanoManModel m = syntheticModel(testmesh::icosphere(1), {}, 4);
  m.components[kKindRa][kGroupFace].mean.conservativeResize(7);
  const std::string p = (dir / "m.npz").string();
  try {
    saveModel(p, m);
    ADD_FAILURE() << "saved";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'ra_face_mean'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p));
}

// A model whose means cancel at beta_neutral exactly: all values dyadic with few bits, so every
// sum and product below is exact in double.
PanoManModel cancellingModel(const TriMesh& mesh) {
  SynthSizes s;
  PanoManModel m = syntheticModel(mesh, s, 5);
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> small(-32, 32);
  const int ne = m.numEdges();
  for (int k = 0; k < kModelKinds; ++k) {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(ne);
    for (int g = 0; g < kModelGroups; ++g) {
      ModelComponents& c = m.components[k][g];
      for (Eigen::Index i = 0; i < c.comp.nonZeros(); ++i)
        c.comp.valuePtr()[i] = small(rng) / 1024.0;
      Eigen::VectorXd& b = (*m.betaNeutral)[k][g];
      for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = small(rng) / 16.0;
      if (g + 1 < kModelGroups)
        for (Eigen::Index i = 0; i < ne; ++i) c.mean[i] = small(rng) / 4096.0;
      else
        c.mean.setZero();
      sum += c.mean + c.comp * b;
    }
    m.components[k][kGroupHand].mean = -sum;
  }
  // The MLP's output head is zero: R = 0 whatever the hidden layer does.
  m.mlp.w2.setZero();
  m.mlp.b2.setZero();
  m.mlp.basisMean.setZero();
  return m;
}

TEST(ModelEval, NeutralGivesTheMeanShape) {
  const fs::path dir = testDir();
  const PanoManModel m0 = cancellingModel(testmesh::icosphere(2));
  const std::string p = (dir / "m.npz").string();
  saveModel(p, m0);
  const PanoManModel m = loadModel(p);
  const ModelParams n = neutralParams(m);
  const double scale = m.shapeMean.cwiseAbs().maxCoeff();
  const Points v = evaluateModel(m, n);
  EXPECT_LE((v - m.shapeMean).cwiseAbs().maxCoeff(), 1e-9 * scale);
  ModelEvaluator ev(m);
  const Points& w = ev.evaluate(n);
  EXPECT_TRUE(ev.lastRl().isZero(0.0));
  EXPECT_TRUE(ev.lastRa().isZero(0.0));
  EXPECT_LE((w - m.shapeMean).cwiseAbs().maxCoeff(), 1e-9 * scale);
}

ModelParams randomParams(const PanoManModel& m, std::mt19937& rng, double betaScale) {
  std::normal_distribution<double> n(0.0, 1.0);
  ModelParams p = neutralParams(m);
  p.alpha = Eigen::VectorXd::NullaryExpr(7, [&] { return n(rng); });
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      for (Eigen::Index i = 0; i < p.beta[k][g].size(); ++i) p.beta[k][g][i] = betaScale * n(rng);
  return p;
}

TEST(ModelEval, CachedEqualsOneShot) {
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 7);
  ModelEvaluator ev(m);
  std::mt19937 rng(8);
  for (int trial = 0; trial < 4; ++trial) {
    ModelParams p = randomParams(m, rng, 1.0);
    if (trial == 2) p.alpha.resize(0);  // no shape coefficients: the mean shape
    const Points a = evaluateModel(m, p);
    const Points& b = ev.evaluate(p);
    ASSERT_TRUE(a.allFinite());
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    EXPECT_GT((a - m.shapeMean).cwiseAbs().maxCoeff(), 1e-4);  // it did deform
  }
}

// A slider drag: one weight at a time, then a few, then many (the incremental blend and MLP
// first layer, then the full products). The cached RL / RA stay those of the one-shot blend to
// rounding, and the interactive (warm-started) evaluator's mesh stays the cold one's within what
// the frame tolerance allows.
TEST(ModelEval, IncrementalUpdatesMatchTheOneShotBlend) {
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 7);
  ASSERT_GT(m.mlp.numHidden(), 0);
  ModelEvaluator ev(m, interactiveReconstructorOptions());
  std::mt19937 rng(12);
  ModelParams p = randomParams(m, rng, 0.5);
  ev.evaluate(p);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int step = 0; step < 300; ++step) {
    const int k = step % kModelKinds, g = (step / 2) % kModelGroups;
    Eigen::VectorXd& b = p.beta[k][g];
    const int changes = step < 280 ? 1 : (step < 290 ? 3 : static_cast<int>(b.size()));
    for (int c = 0; c < changes; ++c) b[(step * 7 + c * 3) % b.size()] += u(rng);
    const Points& V = ev.evaluate(p);
    if (step % 37 != 0 && step < 280) continue;
    const Rla one = modelRla(m, p);
    const double scale = 1.0 + one.ra.cwiseAbs().maxCoeff();
    EXPECT_LE((ev.lastRl() - one.rl).cwiseAbs().maxCoeff(), 1e-10 * scale) << "step " << step;
    EXPECT_LE((ev.lastRa() - one.ra).cwiseAbs().maxCoeff(), 1e-10 * scale) << "step " << step;
    const Points cold = evaluateModel(m, p);
    EXPECT_LE((V - cold).cwiseAbs().maxCoeff(), 1e-4) << "step " << step;
  }
}

// The evaluator splits the MLP's products in two at the same place on one thread as on two, so
// the result does not depend on the thread count.
TEST(ModelEval, TwoThreadsGiveTheOneThreadMesh) {
  SynthSizes s;
  s.hidden = 9;
  s.coeffs = 7;
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), s, 13);
  ReconstructorOptions one = modelReconstructorOptions(), two = one;
  one.threads = 1;
  two.threads = 2;
  ModelEvaluator a(m, one), b(m, two);
  std::mt19937 rng(14);
  for (int trial = 0; trial < 3; ++trial) {
    const ModelParams p = randomParams(m, rng, 0.7);
    const Points& va = a.evaluate(p);
    const Points& vb = b.evaluate(p);
    EXPECT_EQ(a.lastCorrection(), b.lastCorrection()) << "trial " << trial;
    EXPECT_EQ(va, vb) << "trial " << trial;
    EXPECT_GT(a.lastCorrection().cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(ModelEval, ChangingOnlyBetaKeepsTheRest) {
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 9);
  ModelEvaluator ev(m);
  std::mt19937 rng(10);
  ModelParams p = randomParams(m, rng, 1.0);
  ev.evaluate(p);
  EXPECT_EQ(ev.restBuilds(), 1);
  EXPECT_TRUE(ev.lastTimings().restRebuilt);
  for (int i = 0; i < 3; ++i) {
    p.beta[kKindRa][kGroupFace] = randomParams(m, rng, 1.0).beta[kKindRa][kGroupFace];
    p.beta[kKindRl][kGroupBody] = randomParams(m, rng, 1.0).beta[kKindRl][kGroupBody];
    ev.evaluate(p);
    EXPECT_EQ(ev.restBuilds(), 1);
    EXPECT_FALSE(ev.lastTimings().restRebuilt);
    EXPECT_EQ(ev.lastTimings().rest_ms >= 0, true);
  }
  // Trailing zeros of alpha are the same shape.
  const Eigen::VectorXd a = p.alpha;
  p.alpha = Eigen::VectorXd::Zero(10);
  p.alpha.head(a.size()) = a;
  ev.evaluate(p);
  EXPECT_EQ(ev.restBuilds(), 1);
  p.alpha[0] += 0.5;
  ev.evaluate(p);
  EXPECT_EQ(ev.restBuilds(), 2);
  EXPECT_TRUE(ev.lastTimings().restRebuilt);
}

TEST(ModelEval, MlpMatchesAHandComputedForwardPass) {
  // K_body = 1 (input 2), H = 2, P = 2, 2 #E = 4.
  ModelMlp mlp;
  mlp.w1.resize(2, 2);
  mlp.w1 << 1.0, -2.0, 0.5, 1.0;
  mlp.b1.resize(2);
  mlp.b1 << 0.25, -3.0;
  mlp.w2.resize(2, 2);
  mlp.w2 << 2.0, 1.0, -1.0, 3.0;
  mlp.b2.resize(2);
  mlp.b2 << 0.5, -0.5;
  mlp.basis.resize(2, 4);
  mlp.basis << 1.0, 0.0, 2.0, -1.0, 0.5, 4.0, 0.0, 1.0;
  mlp.basisMean.resize(4);
  mlp.basisMean << 0.125, 0.0, -0.25, 1.0;
  Eigen::VectorXd x(2);
  x << 1.0, 0.5;
  // h = relu([1 - 1 + 0.25, 0.5 + 0.5 - 3]) = [0.25, 0]; c = [2*0.25 + 0.5, -0.25 - 0.5]
  //   = [1, -0.75]; r = mean + 1 * row0 - 0.75 * row1.
  const Eigen::VectorXd r = mlpCorrection(mlp, x);
  ASSERT_EQ(r.size(), 4);
  EXPECT_DOUBLE_EQ(r[0], 0.125 + 1.0 - 0.375);
  EXPECT_DOUBLE_EQ(r[1], 0.0 + 0.0 - 3.0);
  EXPECT_DOUBLE_EQ(r[2], -0.25 + 2.0 - 0.0);
  EXPECT_DOUBLE_EQ(r[3], 1.0 - 1.0 - 0.75);
  // Both hidden units off: r = mean + basis^T b2.
  x << -10.0, 0.0;  // clamped to -1: pre-activations -0.75, -3.5
  const Eigen::VectorXd r0 = mlpCorrection(mlp, x);
  EXPECT_DOUBLE_EQ(r0[0], 0.125 + 0.5 * 1.0 - 0.5 * 0.5);
  EXPECT_DOUBLE_EQ(r0[1], 0.0 + 0.0 - 0.5 * 4.0);
  EXPECT_THROW(mlpCorrection(mlp, Eigen::VectorXd::Zero(3)), Error);
  // Inputs beyond the training range are clamped to it.
  x << 1.0 + 4 * kMlpInputLimit, 0.5;
  const Eigen::VectorXd far = mlpCorrection(mlp, x);
  x << kMlpInputLimit, 0.5;
  EXPECT_EQ(far, mlpCorrection(mlp, x));

  // In the model: RL / RA = blend + R, for the body's rl and ra weights as input.
  const PanoManModel m = syntheticModel(testmesh::icosphere(1), {}, 11);
  std::mt19937 rng(12);
  const ModelParams p = randomParams(m, rng, 1.0);
  ModelEvaluator ev(m);
  ev.evaluate(p);
  const int nb = m.numComponents(kKindRl, kGroupBody), ne = m.numEdges();
  Eigen::VectorXd in(2 * nb);
  in << p.beta[kKindRl][kGroupBody], p.beta[kKindRa][kGroupBody];
  in = in.cwiseMax(-kMlpInputLimit).cwiseMin(kMlpInputLimit);
  Eigen::VectorXd h = m.mlp.b1;
  for (int i = 0; i < h.size(); ++i) {
    for (int j = 0; j < in.size(); ++j) h[i] += m.mlp.w1(i, j) * in[j];
    h[i] = std::max(h[i], 0.0);
  }
  EXPECT_GT(h.maxCoeff(), 0.0);
  for (int kind = 0; kind < kModelKinds; ++kind) {
    Eigen::VectorXd want = Eigen::VectorXd::Zero(ne);
    for (int g = 0; g < kModelGroups; ++g)
      want += m.components[kind][g].mean + m.components[kind][g].comp * p.beta[kind][g];
    for (int e = 0; e < ne; ++e) {
      double re = m.mlp.basisMean[kind * ne + e];
      for (int c = 0; c < m.mlp.numCoefficients(); ++c) {
        double cc = m.mlp.b2[c];
        for (int i = 0; i < h.size(); ++i) cc += m.mlp.w2(c, i) * h[i];
        re += m.mlp.basis(c, kind * ne + e) * cc;
      }
      want[e] += re;
      if (kind == kKindRl) want[e] = std::max(want[e], kModelMinRl);  // no edge shorter than that
    }
    const Eigen::VectorXd& got = kind == kKindRl ? ev.lastRl() : ev.lastRa();
    // The evaluator multiplies the output head in float32.
    EXPECT_LE((got - want).cwiseAbs().maxCoeff(), 1e-5 * (1 + want.cwiseAbs().maxCoeff()))
        << kModelKindNames[kind];
  }
}

TEST(ModelEval, RejectsWrongParameterSizes) {
  const PanoManModel m = syntheticModel(testmesh::icosphere(1), {}, 13);
  ModelParams p = neutralParams(m);
  p.beta[kKindRa][kGroupHand].resize(5);
  p.beta[kKindRa][kGroupHand].setZero();
  EXPECT_THROW(evaluateModel(m, p), Error);
  ModelEvaluator ev(m);
  EXPECT_THROW(ev.evaluate(p), Error);
  p = neutralParams(m);
  p.alpha = Eigen::VectorXd::Zero(11);
  EXPECT_THROW(ev.evaluate(p), Error);
  p = neutralParams(m);
  p.beta[kKindRl][kGroupFace][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ev.evaluate(p), Error);
}

TEST(ModelInfo, CountsAndJson) {
  const PanoManModel m = syntheticModel(testmesh::icosphere(2), {}, 14);
  const ModelInfo info = describeModel(m, "m.npz");
  EXPECT_EQ(info.vertices, 162);
  EXPECT_EQ(info.faces, 320);
  EXPECT_EQ(info.edges, 480);
  EXPECT_EQ(info.joints, 3);
  EXPECT_EQ(info.components[kKindRa][kGroupFace], 3);
  std::int64_t total = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      EXPECT_EQ(info.nonzeros[k][g], m.components[k][g].comp.nonZeros());
      total += info.nonzeros[k][g];
    }
  EXPECT_EQ(info.nonzerosTotal, total);
  EXPECT_DOUBLE_EQ(info.nonzerosPerEdge, static_cast<double>(total) / 480);
  EXPECT_EQ(info.mlpInputs, 8);
  EXPECT_EQ(info.mlpHidden, 5);
  EXPECT_EQ(info.mlpCoefficients, 3);
  EXPECT_EQ(info.mlpOutputs, 960);
  const nlohmann::json j = toJson(info);
  EXPECT_EQ(j["path"], "m.npz");
  EXPECT_EQ(j["components"]["rl"]["hand"], 2);
  EXPECT_EQ(j["nonzeros_total"], total);
  EXPECT_EQ(j["nonzeros_per_group"]["body"], info.nonzeros[0][0] + info.nonzeros[1][0]);
  EXPECT_EQ(j["mlp"]["hidden"], 5);
  EXPECT_EQ(j["beta_neutral"], true);
  EXPECT_EQ(j["theta_mlp"]["inputs"], 10 + 3 * 2 + 2);
  EXPECT_EQ(j["theta_mlp"]["hidden"], nlohmann::json::array({4, 5}));
  EXPECT_EQ(j["theta_mlp"]["outputs"], 2 * (4 + 3 + 2));
  EXPECT_EQ(j["theta_mlp"]["expressions"], 2);
  EXPECT_EQ(j["training_data"], m.trainingData);
  EXPECT_EQ(j["date"], m.date);
}

// Realistic size on the real template: K = 250 / 100 / 50 per kind, ~52 |E| non-zeros in all,
// H = 1500, P = 256. Prints the time of ModelEvaluator::evaluate and its parts; asserts nothing
// about speed.
TEST(ModelBench, EvaluateOnTheTemplate) {
  const TriMesh t = loadTemplate();
  const Topology topo(t.F, static_cast<int>(t.V.rows()));
  const int nv = static_cast<int>(t.V.rows()), ne = topo.numEdges();
  const int ks[kModelGroups] = {250, 100, 50};
  const double density = 52.0 / (2.0 * (250 + 100 + 50));  // nnz total = 52 |E|
  std::mt19937 rng(15);
  PanoManModel m;
  m.faces = t.F;
  m.edges = topo.edges();
  m.shapeMean = t.V;
  m.shapeBasis = randomDense(kModelShapeComponents, 3 * nv, 1e-4, rng);
  std::uniform_int_distribution<int> start(0, ne - 1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      // Localized: each component covers a run of consecutive edges.
      const int len = static_cast<int>(density * ne);
      std::vector<Eigen::Triplet<double>> trip;
      for (int c = 0; c < ks[g]; ++c) {
        const int s = start(rng) % (ne - len);
        for (int e = s; e < s + len; ++e) trip.emplace_back(e, c, 1e-4 * n(rng));
      }
      m.components[k][g].comp.resize(ne, ks[g]);
      m.components[k][g].comp.setFromTriplets(trip.begin(), trip.end());
      m.components[k][g].mean = Eigen::VectorXd::Zero(ne);
    }
  m.mlp.w1 = randomDense(1500, 500, 0.05, rng);
  m.mlp.b1 = randomDense(1500, 1, 0.05, rng);
  m.mlp.w2 = randomDense(256, 1500, 0.05, rng);
  m.mlp.b2 = randomDense(256, 1, 0.05, rng);
  m.mlp.basis = randomDense(256, 2 * ne, 1e-5, rng);
  m.mlp.basisMean = Eigen::VectorXd::Zero(2 * ne);
  m.jointNames = {"pelvis"};
  m.jointParents = {-1};
  m.jointRegressor.resize(1, nv);
  m.jointRegressor.insert(0, 0) = 1.0;
  m.jointRegressor.makeCompressed();
  const ModelInfo info = describeModel(m, "synthetic");
  std::printf("model: %d vertices, %d edges, %lld non-zeros (%.1f |E|), H %d, P %d\n",
              info.vertices, info.edges, static_cast<long long>(info.nonzerosTotal),
              info.nonzerosPerEdge, info.mlpHidden, info.mlpCoefficients);

  ModelEvaluator ev(m);
  ModelParams p = randomParams(m, rng, 0.5);
  ev.evaluate(p);  // builds the rest shape
  const ModelTimings first = ev.lastTimings();
  std::printf("first evaluate: %.1f ms (rest %.1f ms)\n", first.total_ms, first.rest_ms);
  for (int i = 0; i < 3; ++i) {
    p.beta[kKindRl][kGroupBody] = randomParams(m, rng, 0.5).beta[kKindRl][kGroupBody];
    const Points& v = ev.evaluate(p);
    ASSERT_TRUE(v.allFinite());
    const ModelTimings& tm = ev.lastTimings();
    std::printf(
        "evaluate: %.1f ms = blend %.2f + mlp %.2f + g %.1f (frames %d iterations, %.1f ms; "
        "poisson %.1f ms) + rest %.2f\n",
        tm.total_ms, tm.blend_ms, tm.mlp_ms, tm.g_ms, tm.g.frame_iterations, tm.g.frames_ms,
        tm.g.poisson_ms, tm.rest_ms);
  }
  EXPECT_EQ(ev.restBuilds(), 1);
}

TEST(ModelEval, NoEdgeIsAskedToShrinkBeyondTheLimit) {
  PanoManModel m = syntheticModel(testmesh::icosphere(1), {}, 21);
  ModelParams p = neutralParams(m);
  // A blend asking every edge for a negative length.
  for (auto& g : m.components[kKindRl]) g.mean.setConstant(-3.0);
  ModelEvaluator ev(m);
  const Points& V = ev.evaluate(p);
  EXPECT_TRUE(V.allFinite());
  EXPECT_GE(ev.lastRl().minCoeff(), kModelMinRl);
  EXPECT_LT((ev.lastRl().array() - kModelMinRl).abs().maxCoeff(), 0.5);
  EXPECT_LT((evaluateModel(m, p) - V).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace panoman
