#include "core/model/model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <span>

#include "core/base/error.h"
#include "core/io/npz.h"
#include "core/model/shape_semantic.h"

namespace panoman {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string prefix(int k, int g) {
  return std::string(kModelKindNames[k]) + "_" + kModelGroupNames[g];
}

// ---- writing -------------------------------------------------------------------------------

std::vector<float> toFloats(const double* p, std::int64_t n) {
  std::vector<float> out(static_cast<size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) out[static_cast<size_t>(i)] = static_cast<float>(p[i]);
  return out;
}

NpyArray floatArray(const double* p, std::int64_t n, std::vector<std::int64_t> shape) {
  return NpyArray::fromFloats(toFloats(p, n), std::move(shape));
}

// A row-major copy of a column-major matrix as float32 (C order for the file).
NpyArray floatMatrix(const Eigen::MatrixXd& m) {
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
  return floatArray(r.data(), r.size(), {r.rows(), r.cols()});
}

void putCsc(NpzArchive& a, const std::string& name, const Eigen::SparseMatrix<double>& m0) {
  Eigen::SparseMatrix<double> m = m0;
  m.makeCompressed();
  const std::int64_t nnz = m.nonZeros();
  a[name + "_data"] = floatArray(m.valuePtr(), nnz, {nnz});
  a[name + "_indices"] = NpyArray::fromInt32(
      std::span<const std::int32_t>(m.innerIndexPtr(), static_cast<size_t>(nnz)), {nnz});
  a[name + "_indptr"] = NpyArray::fromInt32(
      std::span<const std::int32_t>(m.outerIndexPtr(), static_cast<size_t>(m.cols() + 1)),
      {m.cols() + 1});
  const std::vector<std::int32_t> shape = {static_cast<std::int32_t>(m.rows()),
                                           static_cast<std::int32_t>(m.cols())};
  a[name + "_shape"] = NpyArray::fromInt32(shape, {2});
}

// ---- reading -------------------------------------------------------------------------------

class Reader {
 public:
  Reader(const NpzArchive& a, const std::string& file) : a_(a), file_(file) {}

  [[noreturn]] void fail(const std::string& name, const std::string& what) const {
    throw Error(file_ + ": array '" + name + "' " + what);
  }

  const NpyArray& get(const std::string& name, DType dtype,
                      const std::vector<std::int64_t>& shape) const {
    return requireArray(a_, file_, name, dtype, shape);
  }
  bool has(const std::string& name) const { return a_.count(name) != 0; }

  std::vector<double> floats(const std::string& name,
                             const std::vector<std::int64_t>& shape) const {
    const NpyArray& arr = get(name, DType::Float32, shape);
    requireFinite(arr, file_, name);
    const std::vector<float> f = arr.asFloats();
    return std::vector<double>(f.begin(), f.end());
  }
  std::vector<std::int32_t> ints(const std::string& name,
                                 const std::vector<std::int64_t>& shape) const {
    return get(name, DType::Int32, shape).asInt32();
  }
  std::int64_t extent(const std::string& name, DType dtype, const std::vector<std::int64_t>& shape,
                      size_t axis) const {
    return get(name, dtype, shape).shape[axis];
  }

  Eigen::MatrixXd matrix(const std::string& name, std::int64_t rows, std::int64_t cols) const {
    const NpyArray& arr = get(name, DType::Float32, {rows, cols});
    requireFinite(arr, file_, name);
    // The stored bytes are read in place (little-endian float32, checked by get).
    const std::uint8_t* bytes = arr.bytes.data();
    auto value = [bytes](std::int64_t i) {
      float f;
      std::memcpy(&f, bytes + i * static_cast<std::int64_t>(sizeof(float)), sizeof(float));
      return static_cast<double>(f);
    };
    // Row-major file to column-major matrix, in tiles: the MLP basis (256 x 80268) is the
    // largest array of the model, and a plain strided copy made it the slowest part of loading.
    Eigen::MatrixXd m(rows, cols);
    constexpr std::int64_t kTile = 64;
    for (std::int64_t c0 = 0; c0 < cols; c0 += kTile)
      for (std::int64_t r0 = 0; r0 < rows; r0 += kTile) {
        const std::int64_t r1 = std::min(rows, r0 + kTile), c1 = std::min(cols, c0 + kTile);
        for (std::int64_t c = c0; c < c1; ++c)
          for (std::int64_t r = r0; r < r1; ++r) m(r, c) = value(r * cols + c);
      }
    return m;
  }
  Eigen::VectorXd vector(const std::string& name, std::int64_t n) const {
    const std::vector<double> v = floats(name, {n});
    return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
  }

  // CSC matrix "{name}_data/indices/indptr/shape"; rows must equal `rows` (-1: any), cols
  // `cols` (-1: any).
  Eigen::SparseMatrix<double> csc(const std::string& name, std::int64_t rows,
                                  std::int64_t cols) const {
    const std::string sn = name + "_shape", pn = name + "_indptr", in = name + "_indices",
                      dn = name + "_data";
    const std::vector<std::int32_t> shape = ints(sn, {2});
    if (shape[0] < 0 || shape[1] < 0) fail(sn, "holds a negative extent");
    if (rows >= 0 && shape[0] != rows)
      fail(sn, "says " + std::to_string(shape[0]) + " rows, expected " + std::to_string(rows));
    if (cols >= 0 && shape[1] != cols)
      fail(sn, "says " + std::to_string(shape[1]) + " columns, expected " + std::to_string(cols));
    const std::int64_t nr = shape[0], nc = shape[1];
    const std::vector<std::int32_t> indptr = ints(pn, {nc + 1});
    const std::vector<std::int32_t> indices = ints(in, {-1});
    const std::int64_t nnz = static_cast<std::int64_t>(indices.size());
    const std::vector<double> data = floats(dn, {nnz});
    if (indptr[0] != 0) fail(pn, "does not start at 0");
    for (std::int64_t c = 0; c < nc; ++c)
      if (indptr[static_cast<size_t>(c + 1)] < indptr[static_cast<size_t>(c)])
        fail(pn, "decreases at element " + std::to_string(c + 1));
    if (indptr[static_cast<size_t>(nc)] != nnz)
      fail(pn, "ends at " + std::to_string(indptr[static_cast<size_t>(nc)]) +
                   ", the number of stored entries is " + std::to_string(nnz));
    for (std::int64_t c = 0; c < nc; ++c)
      for (std::int32_t p = indptr[static_cast<size_t>(c)]; p < indptr[static_cast<size_t>(c + 1)];
           ++p) {
        const std::int32_t r = indices[static_cast<size_t>(p)];
        if (r < 0 || r >= nr)
          fail(in, "element " + std::to_string(p) + " is " + std::to_string(r) + ", outside [0, " +
                       std::to_string(nr) + ")");
        if (p > indptr[static_cast<size_t>(c)] && r <= indices[static_cast<size_t>(p - 1)])
          fail(in, "is not strictly increasing within column " + std::to_string(c) +
                       " at element " + std::to_string(p));
      }
    Eigen::SparseMatrix<double> m(nr, nc);
    m.resizeNonZeros(nnz);
    std::copy(indptr.begin(), indptr.end(), m.outerIndexPtr());
    std::copy(indices.begin(), indices.end(), m.innerIndexPtr());
    std::copy(data.begin(), data.end(), m.valuePtr());
    return m;
  }

  std::string string(const std::string& name) const {
    return get(name, DType::Unicode, {}).asScalarString();
  }

 private:
  const NpzArchive& a_;
  const std::string& file_;
};

NpzArchive toArchive(const PanoManModel& m) {
  NpzArchive a;
  const std::int64_t nv = m.shapeMean.rows(), nf = m.faces.rows(), ne = m.edges.rows();
  a["format_version"] = NpyArray::scalarInt32(m.formatVersion);
  a["faces"] = NpyArray::fromInt32(
      std::span<const std::int32_t>(m.faces.data(), static_cast<size_t>(m.faces.size())), {nf, 3});
  a["edges"] = NpyArray::fromInt32(
      std::span<const std::int32_t>(m.edges.data(), static_cast<size_t>(m.edges.size())), {ne, 2});
  a["shape_mean"] = floatArray(m.shapeMean.data(), m.shapeMean.size(), {nv, 3});
  {
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> b = m.shapeBasis;
    if (b.cols() != 3 * nv)
      throw Error("array 'shape_basis' has " + std::to_string(b.cols()) +
                  " columns, expected 3 #V = " + std::to_string(3 * nv));
    a["shape_basis"] = floatArray(b.data(), b.size(), {b.rows(), nv, 3});
  }
  if (m.shapeBasisMore.rows() > 0) {
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> b =
        m.shapeBasisMore;
    if (b.cols() != 3 * nv || b.rows() > kModelMaxShapeComponents - kModelShapeComponents)
      throw Error("array 'shape_basis_more' has " + std::to_string(b.rows()) + " x " +
                  std::to_string(b.cols()) + " entries, expected at most " +
                  std::to_string(kModelMaxShapeComponents - kModelShapeComponents) + " x 3 #V");
    a["shape_basis_more"] = floatArray(b.data(), b.size(), {b.rows(), nv, 3});
  }
  if (m.semanticMap.rows() > 0) a["shape_semantic_map"] = floatMatrix(m.semanticMap);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const ModelComponents& c = m.components[k][g];
      const std::string p = prefix(k, g);
      a[p + "_mean"] = floatArray(c.mean.data(), c.mean.size(), {c.mean.size()});
      putCsc(a, p + "_comp", c.comp);
      if (m.betaNeutral) {
        const Eigen::VectorXd& b = (*m.betaNeutral)[k][g];
        a[p + "_beta_neutral"] = floatArray(b.data(), b.size(), {b.size()});
      }
    }
  a["joint_names"] = NpyArray::fromStrings(m.jointNames, {m.numJoints()});
  const std::vector<std::int32_t> parents(m.jointParents.begin(), m.jointParents.end());
  a["joint_parents"] = NpyArray::fromInt32(parents, {static_cast<std::int64_t>(parents.size())});
  putCsc(a, "joint_regressor", m.jointRegressor);
  a["mlp_w1"] = floatMatrix(m.mlp.w1);
  a["mlp_b1"] = floatArray(m.mlp.b1.data(), m.mlp.b1.size(), {m.mlp.b1.size()});
  a["mlp_w2"] = floatMatrix(m.mlp.w2);
  a["mlp_b2"] = floatArray(m.mlp.b2.data(), m.mlp.b2.size(), {m.mlp.b2.size()});
  a["mlp_basis"] = floatMatrix(m.mlp.basis);
  a["mlp_basis_mean"] =
      floatArray(m.mlp.basisMean.data(), m.mlp.basisMean.size(), {m.mlp.basisMean.size()});
  if (!m.thetaMlp.empty()) {
    const ThetaMlp& t = m.thetaMlp;
    auto vec = [](const Eigen::VectorXd& v) { return floatArray(v.data(), v.size(), {v.size()}); };
    a["theta_mlp_expressions"] = NpyArray::scalarInt32(t.expressions);
    a["theta_mlp_input_offset"] = vec(t.inputOffset);
    a["theta_mlp_input_scale"] = vec(t.inputScale);
    a["theta_mlp_w1"] = floatMatrix(t.w1);
    a["theta_mlp_b1"] = vec(t.b1);
    a["theta_mlp_w2"] = floatMatrix(t.w2);
    a["theta_mlp_b2"] = vec(t.b2);
    a["theta_mlp_w3"] = floatMatrix(t.w3);
    a["theta_mlp_b3"] = vec(t.b3);
  }
  if (m.posePriorTheta.size() > 0) a["pose_prior_theta"] = floatMatrix(m.posePriorTheta);
  a["info_training_data"] = NpyArray::scalarString(m.trainingData);
  a["info_date"] = NpyArray::scalarString(m.date);
  return a;
}

PanoManModel fromArchive(const NpzArchive& a, const std::string& file) {
  const Reader r(a, file);
  PanoManModel m;
  m.formatVersion = r.get("format_version", DType::Int32, {}).asScalarInt32();
  if (m.formatVersion == 1)
    r.fail("format_version",
           "is 1, a model from before MakeHuman's bodies; this program reads " +
               std::to_string(kModelFormatVersion) +
               " only: rebuild it with `panoman build-model` (or `panoman train` on a dataset "
               "made by `panoman synth`)");
  if (m.formatVersion != kModelFormatVersion)
    r.fail("format_version", "is " + std::to_string(m.formatVersion) + ", this program reads " +
                                 std::to_string(kModelFormatVersion) + " only");

  // Vertices from the shape mean, faces and their topology, edges.
  const std::int64_t nv = r.extent("shape_mean", DType::Float32, {-1, 3}, 0);
  if (nv < 3) r.fail("shape_mean", "has " + std::to_string(nv) + " vertices");
  {
    const std::vector<double> v = r.floats("shape_mean", {nv, 3});
    m.shapeMean = Eigen::Map<const Points>(v.data(), nv, 3);
  }
  {
    const std::vector<std::int32_t> f = r.ints("faces", {-1, 3});
    const std::int64_t nf = static_cast<std::int64_t>(f.size() / 3);
    if (nf == 0) r.fail("faces", "is empty");
    for (size_t i = 0; i < f.size(); ++i)
      if (f[i] < 0 || f[i] >= nv)
        r.fail("faces", "element " + std::to_string(i) + " is " + std::to_string(f[i]) +
                            ", outside [0, " + std::to_string(nv) + ")");
    m.faces = Eigen::Map<const Triangles>(f.data(), nf, 3);
  }
  const std::string facesWhat = file + ": array 'faces'";
  const Topology topo(m.faces, static_cast<int>(nv), facesWhat);
  topo.requireClosedConnected(facesWhat);
  const std::int64_t ne = topo.numEdges();
  {
    const std::vector<std::int32_t> e = r.ints("edges", {-1, 2});
    if (static_cast<std::int64_t>(e.size()) != 2 * ne)
      r.fail("edges", "has " + std::to_string(e.size() / 2) + " rows, the faces have " +
                          std::to_string(ne) + " edges");
    for (std::int64_t i = 0; i < ne; ++i)
      if (e[static_cast<size_t>(2 * i)] != topo.edges()(i, 0) ||
          e[static_cast<size_t>(2 * i + 1)] != topo.edges()(i, 1))
        r.fail("edges", "row " + std::to_string(i) + " differs from the edges of the faces");
    m.edges = topo.edges();
  }

  // Shape basis.
  {
    const std::vector<double> b = r.floats("shape_basis", {kModelShapeComponents, nv, 3});
    m.shapeBasis.resize(kModelShapeComponents, 3 * nv);
    for (int i = 0; i < kModelShapeComponents; ++i)
      for (std::int64_t j = 0; j < 3 * nv; ++j)
        m.shapeBasis(i, j) = b[static_cast<size_t>(i * 3 * nv + j)];
  }
  if (r.has("shape_basis_more")) {
    const std::int64_t k = r.extent("shape_basis_more", DType::Float32, {-1, nv, 3}, 0);
    if (k < 1 || k > kModelMaxShapeComponents - kModelShapeComponents)
      r.fail("shape_basis_more", "has " + std::to_string(k) + " components, expected 1 to " +
                                     std::to_string(kModelMaxShapeComponents -
                                                    kModelShapeComponents));
    const std::vector<double> b = r.floats("shape_basis_more", {k, nv, 3});
    m.shapeBasisMore =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            b.data(), k, 3 * nv);
  }
  if (r.has("shape_semantic_map"))
    m.semanticMap = r.matrix("shape_semantic_map", kModelShapeComponents, kSemanticFeatures);

  // Components; K_g must agree between the kinds.
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const std::string p = prefix(k, g);
      ModelComponents& c = m.components[k][g];
      c.mean = r.vector(p + "_mean", ne);
      c.comp = r.csc(p + "_comp", ne, k == 0 ? -1 : m.components[0][g].comp.cols());
    }
  const int nb = static_cast<int>(m.components[0][kGroupBody].comp.cols());

  // Optional neutral beta: all six arrays or none.
  int present = 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) present += r.has(prefix(k, g) + "_beta_neutral");
  if (present != 0) {
    m.betaNeutral.emplace();
    for (int k = 0; k < kModelKinds; ++k)
      for (int g = 0; g < kModelGroups; ++g)
        (*m.betaNeutral)[k][g] =
            r.vector(prefix(k, g) + "_beta_neutral", m.components[k][g].comp.cols());
  }

  // Skeleton.
  {
    const NpyArray& names = r.get("joint_names", DType::Unicode, {-1});
    m.jointNames = names.asStrings();
    const std::int64_t nj = static_cast<std::int64_t>(m.jointNames.size());
    std::set<std::string> seen;
    for (std::int64_t j = 0; j < nj; ++j) {
      const std::string& n = m.jointNames[static_cast<size_t>(j)];
      if (n.empty()) r.fail("joint_names", "element " + std::to_string(j) + " is empty");
      if (!seen.insert(n).second) r.fail("joint_names", "repeats '" + n + "'");
    }
    const std::vector<std::int32_t> par = r.ints("joint_parents", {nj});
    for (std::int64_t j = 0; j < nj; ++j) {
      const std::int32_t p = par[static_cast<size_t>(j)];
      if (j == 0 ? p != -1 : (p < 0 || p >= j))
        r.fail("joint_parents", "element " + std::to_string(j) + " is " + std::to_string(p) +
                                    (j == 0 ? ", the root must have -1"
                                            : ", parents must come before their children"));
    }
    m.jointParents.assign(par.begin(), par.end());
    m.jointRegressor = r.csc("joint_regressor", nj, nv);
  }

  // MLP.
  {
    const std::int64_t h = r.extent("mlp_w1", DType::Float32, {-1, 2 * nb}, 0);
    const std::int64_t p = r.extent("mlp_w2", DType::Float32, {-1, h}, 0);
    m.mlp.w1 = r.matrix("mlp_w1", h, 2 * nb);
    m.mlp.b1 = r.vector("mlp_b1", h);
    m.mlp.w2 = r.matrix("mlp_w2", p, h);
    m.mlp.b2 = r.vector("mlp_b2", p);
    m.mlp.basis = r.matrix("mlp_basis", p, 2 * ne);
    m.mlp.basisMean = r.vector("mlp_basis_mean", 2 * ne);
    if (h == 0 && p != 0)
      r.fail("mlp_w2", "has " + std::to_string(p) + " rows with no hidden units; expected 0");
    if (h == 0 && m.mlp.basisMean.cwiseAbs().maxCoeff() != 0)
      r.fail("mlp_basis_mean", "is not zero although the MLP has no hidden units");
  }

  // Optional theta -> beta MLP: all nine arrays or none.
  {
    static const char* const kNames[] = {
        "theta_mlp_expressions", "theta_mlp_input_offset", "theta_mlp_input_scale",
        "theta_mlp_w1",          "theta_mlp_b1",           "theta_mlp_w2",
        "theta_mlp_b2",          "theta_mlp_w3",           "theta_mlp_b3"};
    bool any = false;
    for (const char* n : kNames) any = any || r.has(n);
    if (any) {
      for (const char* n : kNames)
        if (!r.has(n))
          r.fail(n, "is missing although other theta_mlp arrays are present (all nine or none)");
      ThetaMlp& t = m.thetaMlp;
      const std::int64_t nj = m.numJoints();
      if (nj < 1) r.fail("theta_mlp_w1", "needs at least the root joint, the model has none");
      t.expressions = r.get("theta_mlp_expressions", DType::Int32, {}).asScalarInt32();
      if (t.expressions < 0)
        r.fail("theta_mlp_expressions", "is " + std::to_string(t.expressions) + ", negative");
      const std::int64_t d = kModelShapeComponents + 3 * (nj - 1) + t.expressions;
      std::int64_t outputs = 0;
      for (int k = 0; k < kModelKinds; ++k)
        for (int g = 0; g < kModelGroups; ++g) outputs += m.numComponents(k, g);
      t.inputOffset = r.vector("theta_mlp_input_offset", d);
      t.inputScale = r.vector("theta_mlp_input_scale", d);
      for (std::int64_t i = 0; i < d; ++i)
        if (!(t.inputScale[i] > 0))
          r.fail("theta_mlp_input_scale", "element " + std::to_string(i) + " is not positive");
      const std::int64_t h1 = r.extent("theta_mlp_w1", DType::Float32, {-1, d}, 0);
      if (h1 < 1) r.fail("theta_mlp_w1", "has no rows (hidden units)");
      const std::int64_t h2 = r.extent("theta_mlp_w2", DType::Float32, {-1, h1}, 0);
      if (h2 < 1) r.fail("theta_mlp_w2", "has no rows (hidden units)");
      t.w1 = r.matrix("theta_mlp_w1", h1, d);
      t.b1 = r.vector("theta_mlp_b1", h1);
      t.w2 = r.matrix("theta_mlp_w2", h2, h1);
      t.b2 = r.vector("theta_mlp_b2", h2);
      t.w3 = r.matrix("theta_mlp_w3", outputs, h2);
      t.b3 = r.vector("theta_mlp_b3", outputs);
    }
  }

  // Optional pose prior: N >= 1 body poses of 3 #J angles.
  if (r.has("pose_prior_theta")) {
    const std::int64_t cols = 3 * static_cast<std::int64_t>(m.numJoints());
    const std::int64_t n = r.extent("pose_prior_theta", DType::Float32, {-1, cols}, 0);
    if (n < 1) r.fail("pose_prior_theta", "has no rows (poses)");
    m.posePriorTheta = r.matrix("pose_prior_theta", n, cols);
  }

  m.trainingData = r.string("info_training_data");
  m.date = r.string("info_date");
  return m;
}

void checkParams(const PanoManModel& m, const ModelParams& p) {
  if (p.alpha.size() > kModelShapeComponents)
    throw Error("model parameters: alpha has " + std::to_string(p.alpha.size()) +
                " entries, at most " + std::to_string(kModelShapeComponents));
  if (!p.alpha.allFinite()) throw Error("model parameters: alpha is not finite");
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      const Eigen::VectorXd& b = p.beta[k][g];
      if (b.size() != m.numComponents(k, g))
        throw Error("model parameters: beta[" + prefix(k, g) + "] has " + std::to_string(b.size()) +
                    " entries, the model " + std::to_string(m.numComponents(k, g)));
      if (!b.allFinite()) throw Error("model parameters: beta[" + prefix(k, g) + "] is not finite");
    }
}

// The MLP forward pass into preallocated buffers (sized by the caller); allocates nothing.
/// The hidden layer and the head's coefficients of the MLP for input x (clamped).
void mlpCoefficients(const ModelMlp& mlp, const Eigen::VectorXd& x, Eigen::VectorXd& hidden,
                     Eigen::VectorXd& coeff) {
  hidden = mlp.b1;
  hidden.noalias() += mlp.w1 * x.cwiseMax(-kMlpInputLimit).cwiseMin(kMlpInputLimit);
  hidden = hidden.cwiseMax(0.0);
  coeff = mlp.b2;
  coeff.noalias() += mlp.w2 * hidden;
}

void mlpForward(const ModelMlp& mlp, const Eigen::VectorXd& x, Eigen::VectorXd& hidden,
                Eigen::VectorXd& coeff, Eigen::VectorXd& out) {
  if (mlp.numHidden() == 0) {
    out.setZero();
    return;
  }
  mlpCoefficients(mlp, x, hidden, coeff);
  out = mlp.basisMean;
  out.noalias() += mlp.basis.transpose() * coeff;
}

/// The evaluation path of the MLP: as mlpForward, but the output head (the P x 2#E basis, which
/// the file stores as float32 anyway) multiplied in single precision from `head` =
/// basis.cast<float>(): half the memory traffic of the largest product of an evaluation.
void mlpForwardFloatHead(const ModelMlp& mlp, const Eigen::MatrixXf& head, const Eigen::VectorXd& x,
                         Eigen::VectorXd& hidden, Eigen::VectorXd& coeff, Eigen::VectorXf& coeffF,
                         Eigen::VectorXf& outF, Eigen::VectorXd& out) {
  if (mlp.numHidden() == 0) {
    out.setZero();
    return;
  }
  mlpCoefficients(mlp, x, hidden, coeff);
  coeffF = coeff.cast<float>();
  outF.noalias() = head.transpose() * coeffF;
  out = mlp.basisMean + outF.cast<double>();
}

}  // namespace

void saveModel(const std::string& path, const PanoManModel& model) {
  NpzArchive a;
  try {
    a = toArchive(model);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  // Write only what loads back: the reader's checks on the float32 values to be written.
  fromArchive(a, path);
  writeNpz(path, a);
}

PanoManModel loadModel(const std::string& path) { return fromArchive(readNpz(path), path); }

PanoManModel modelFromArchive(const NpzArchive& archive, const std::string& file) {
  return fromArchive(archive, file);
}

void clearMlp(PanoManModel& m) {
  const Eigen::Index E = m.numEdges();
  m.mlp.w1.resize(0, 2 * m.numComponents(kKindRl, kGroupBody));
  m.mlp.b1.resize(0);
  m.mlp.w2.resize(0, 0);
  m.mlp.b2.resize(0);
  m.mlp.basis.resize(0, 2 * E);
  m.mlp.basisMean = Eigen::VectorXd::Zero(2 * E);
}

ModelParams neutralParams(const PanoManModel& model) {
  ModelParams p;
  p.alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      p.beta[k][g] = model.betaNeutral ? (*model.betaNeutral)[k][g]
                                       : Eigen::VectorXd::Zero(model.numComponents(k, g));
  return p;
}

Eigen::VectorXd mlpCorrection(const ModelMlp& mlp, const Eigen::VectorXd& x) {
  if (x.size() != mlp.numInputs())
    throw Error("MLP input has " + std::to_string(x.size()) + " entries, the MLP takes " +
                std::to_string(mlp.numInputs()));
  Eigen::VectorXd h(mlp.numHidden()), c(mlp.numCoefficients()), out(mlp.basisMean.size());
  mlpForward(mlp, x, h, c, out);
  return out;
}

Points modelRestShape(const PanoManModel& model, const Eigen::VectorXd& alpha) {
  if (alpha.size() > model.shapeBasis.rows())
    throw Error("model parameters: alpha has " + std::to_string(alpha.size()) +
                " entries, at most " + std::to_string(model.shapeBasis.rows()));
  Points rest = model.shapeMean;
  Eigen::Map<Eigen::RowVectorXd> flat(rest.data(), rest.size());
  for (Eigen::Index i = 0; i < alpha.size(); ++i) flat += alpha[i] * model.shapeBasis.row(i);
  return rest;
}

ReconstructorOptions modelReconstructorOptions() {
  ReconstructorOptions o;
  o.frameTolerance = 1e-4;
  o.threads = 2;
  return o;
}

ReconstructorOptions interactiveReconstructorOptions() {
  ReconstructorOptions o = modelReconstructorOptions();
  o.warmStart = true;
  return o;
}

ReconstructorOptions draftReconstructorOptions() {
  ReconstructorOptions o = interactiveReconstructorOptions();
  o.maxFrameIterations = kDraftFrameIterations;
  return o;
}

Rla modelRla(const PanoManModel& model, const ModelParams& params) {
  checkParams(model, params);
  Eigen::VectorXd x(2 * model.numComponents(kKindRl, kGroupBody));
  x << params.beta[kKindRl][kGroupBody], params.beta[kKindRa][kGroupBody];
  Eigen::VectorXd h, c, r(2 * model.numEdges());
  Eigen::VectorXf cf, rf;
  mlpForwardFloatHead(model.mlp, model.mlp.basis.cast<float>(), x, h, c, cf, rf, r);
  const Eigen::Index ne = model.numEdges();
  // Same order of operations as ModelEvaluator, so both agree to rounding of g alone.
  Eigen::VectorXd v[kModelKinds];
  for (int k = 0; k < kModelKinds; ++k) {
    v[k] = model.components[k][0].mean;
    for (int g = 1; g < kModelGroups; ++g) v[k] += model.components[k][g].mean;
    for (int g = 0; g < kModelGroups; ++g)
      v[k].noalias() += model.components[k][g].comp * params.beta[k][g];
    if (model.mlp.numHidden() > 0) v[k] += r.segment(k * ne, ne);
  }
  v[kKindRl] = v[kKindRl].cwiseMax(kModelMinRl);
  return {std::move(v[kKindRl]), std::move(v[kKindRa])};
}

Points evaluateModel(const PanoManModel& model, const ModelParams& params) {
  checkParams(model, params);
  const Topology topo(model.faces, model.numVertices(), "model");
  const Points rest = modelRestShape(model, params.alpha);
  const Rla v = modelRla(model, params);
  Reconstructor recon(topo, rest, modelReconstructorOptions(), "model rest shape");
  return recon.reconstruct(v.rl, v.ra);
}

ModelEvaluator::ModelEvaluator(const PanoManModel& model, const ReconstructorOptions& options)
    : model_(model), options_(options), topo_(model.faces, model.numVertices(), "model") {
  const Eigen::Index ne = model.numEdges();
  rl_.resize(ne);
  ra_.resize(ne);
  mlpIn_.resize(2 * model.numComponents(kKindRl, kGroupBody));
  mlpHidden_.resize(model.mlp.numHidden());
  mlpCoeff_.resize(model.mlp.numCoefficients());
  mlpOut_.resize(2 * ne);
  mlpHead_ = model.mlp.basis.cast<float>();
  alpha_ = Eigen::VectorXd::Zero(kModelShapeComponents);
}

namespace {

// How many weights may change for an update to be incremental, and how many incremental updates
// run before a full product again (rounding drift of the running sums stays near 1e-13).
constexpr Eigen::Index kIncrementalMaxChanges = 24;
constexpr int kFullEvery = 256;

/// Indices where a and b differ (sizes equal), or nullopt once more than `limit` do.
std::optional<std::vector<Eigen::Index>> changedEntries(const Eigen::VectorXd& a,
                                                        const Eigen::VectorXd& b,
                                                        Eigen::Index limit) {
  std::vector<Eigen::Index> out;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) {
      if (static_cast<Eigen::Index>(out.size()) == limit) return std::nullopt;
      out.push_back(i);
    }
  return out;
}

}  // namespace

void ModelEvaluator::blendInto(const ModelParams& params) {
  // Blend of means and components: sum_g mean_g + M_g beta_g (Eq. 2). While only a few weights
  // change from the previous call, only their columns are added (a slider drag touches one).
  auto t = Clock::now();
  bool incremental = haveBlend_ && blendUpdates_ < kFullEvery;
  std::vector<Eigen::Index> changed[kModelKinds][kModelGroups];
  Eigen::Index total = 0;
  for (int k = 0; k < kModelKinds && incremental; ++k)
    for (int g = 0; g < kModelGroups && incremental; ++g) {
      auto c =
          changedEntries(params.beta[k][g], blendBeta_.beta[k][g], kIncrementalMaxChanges - total);
      if (!c) {
        incremental = false;
        break;
      }
      total += static_cast<Eigen::Index>(c->size());
      changed[k][g] = std::move(*c);
    }
  for (int k = 0; k < kModelKinds; ++k) {
    Eigen::VectorXd& v = blendSum_[k];
    if (incremental) {
      for (int g = 0; g < kModelGroups; ++g) {
        const Eigen::SparseMatrix<double>& M = model_.components[k][g].comp;
        for (const Eigen::Index j : changed[k][g]) {
          const double d = params.beta[k][g][j] - blendBeta_.beta[k][g][j];
          for (Eigen::SparseMatrix<double>::InnerIterator it(M, j); it; ++it)
            v[it.row()] += it.value() * d;
        }
      }
      continue;
    }
    v = model_.components[k][0].mean;
    for (int g = 1; g < kModelGroups; ++g) v += model_.components[k][g].mean;
    for (int g = 0; g < kModelGroups; ++g)
      v.noalias() += model_.components[k][g].comp * params.beta[k][g];
  }
  blendUpdates_ = incremental ? blendUpdates_ + 1 : 0;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) blendBeta_.beta[k][g] = params.beta[k][g];
  haveBlend_ = true;
  rl_ = blendSum_[kKindRl];
  ra_ = blendSum_[kKindRa];
  timings_.blend_ms = msSince(t);

  // MLP correction.
  t = Clock::now();
  if (model_.mlp.numHidden() > 0) {
    const Eigen::Index nb = model_.numComponents(kKindRl, kGroupBody), ne = model_.numEdges();
    mlpIn_.head(nb) = params.beta[kKindRl][kGroupBody];
    mlpIn_.tail(nb) = params.beta[kKindRa][kGroupBody];
    mlpCoefficientsInto();
    // The head is the largest product of an evaluation (P x 2 #E, 82 MB at the built-in sizes):
    // on two threads when g has them, each its own rows, so the sum does not depend on it.
    mlpOutF_.resize(2 * ne);
    splitLoop(static_cast<int>(2 * ne), [&](int lo, int hi, int) {
      mlpOutF_.segment(lo, hi - lo).noalias() =
          mlpHead_.middleCols(lo, hi - lo).transpose() * mlpCoeffF_;
      mlpOut_.segment(lo, hi - lo) =
          model_.mlp.basisMean.segment(lo, hi - lo) + mlpOutF_.segment(lo, hi - lo).cast<double>();
    });
    rl_ += mlpOut_.head(ne);
    ra_ += mlpOut_.tail(ne);
  }
  timings_.mlp_ms = msSince(t);

  rl_ = rl_.cwiseMax(kModelMinRl);
  if (model_.mlp.numHidden() == 0)
    mlpOut_.setZero(2 * static_cast<Eigen::Index>(model_.numEdges()));
}

/// mlpCoefficients of the current mlpIn_, its first layer updated by the changed inputs' columns
/// only when few changed since the previous call.
void ModelEvaluator::mlpCoefficientsInto() {
  const ModelMlp& mlp = model_.mlp;
  const Eigen::VectorXd x = mlpIn_.cwiseMax(-kMlpInputLimit).cwiseMin(kMlpInputLimit);
  std::optional<std::vector<Eigen::Index>> changed;
  if (haveMlp_ && mlpUpdates_ < kFullEvery)
    changed = changedEntries(x, mlpInPrev_, kIncrementalMaxChanges);
  if (changed) {
    for (const Eigen::Index j : *changed) mlpPre_ += mlp.w1.col(j) * (x[j] - mlpInPrev_[j]);
    ++mlpUpdates_;
  } else {
    mlpPre_ = mlp.b1;
    mlpPre_.noalias() += mlp.w1 * x;
    mlpUpdates_ = 0;
  }
  mlpInPrev_ = x;
  haveMlp_ = true;
  mlpHidden_ = mlpPre_.cwiseMax(0.0);
  mlpCoeff_.resize(mlp.numCoefficients());
  mlpCoeffF_.resize(mlp.numCoefficients());
  splitLoop(mlp.numCoefficients(), [&](int lo, int hi, int) {
    mlpCoeff_.segment(lo, hi - lo) = mlp.b2.segment(lo, hi - lo);
    mlpCoeff_.segment(lo, hi - lo).noalias() += mlp.w2.middleRows(lo, hi - lo) * mlpHidden_;
    mlpCoeffF_.segment(lo, hi - lo) = mlpCoeff_.segment(lo, hi - lo).cast<float>();
  });
}

void ModelEvaluator::splitLoop(int n, const std::function<void(int, int, int)>& body) {
  if (recon_) {
    recon_->forRange(n, body);
  } else {
    body(0, n / 2, 0);
    body(n / 2, n, 1);
  }
}

const Rla& ModelEvaluator::blend(const ModelParams& params) {
  checkParams(model_, params);
  blendInto(params);
  last_.rl = rl_;
  last_.ra = ra_;
  return last_;
}

const Points& ModelEvaluator::evaluate(const ModelParams& params) {
  const auto t0 = Clock::now();
  checkParams(model_, params);
  timings_ = ModelTimings{};

  // Rest shape, only when alpha changed.
  auto t = Clock::now();
  const Eigen::Index na = params.alpha.size();
  const bool same = recon_ && alpha_.head(na) == params.alpha &&
                    alpha_.tail(kModelShapeComponents - na).isZero(0.0);
  if (!same) {
    Eigen::VectorXd alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
    alpha.head(na) = params.alpha;
    rest_ = modelRestShape(model_, alpha);
    if (recon_)
      recon_->setRest(rest_, "model rest shape");
    else
      recon_.emplace(topo_, rest_, options_, "model rest shape");
    alpha_ = alpha;  // only once the Reconstructor accepted the rest shape
    ++restBuilds_;
    timings_.restRebuilt = true;
  }
  timings_.rest_ms = msSince(t);

  blendInto(params);

  // g.
  t = Clock::now();
  out_ = recon_->reconstruct(rl_, ra_);
  timings_.g = recon_->lastTimings();
  timings_.g_ms = msSince(t);
  timings_.total_ms = msSince(t0);
  return out_;
}

ModelInfo describeModel(const PanoManModel& model, const std::string& path) {
  ModelInfo info;
  info.path = path;
  info.formatVersion = model.formatVersion;
  info.vertices = model.numVertices();
  info.faces = model.numFaces();
  info.edges = model.numEdges();
  info.joints = model.numJoints();
  info.shapeComponents = static_cast<int>(model.shapeBasis.rows());
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      info.components[k][g] = model.numComponents(k, g);
      info.nonzeros[k][g] = model.components[k][g].comp.nonZeros();
      info.nonzerosPerGroup[g] += info.nonzeros[k][g];
      info.nonzerosTotal += info.nonzeros[k][g];
    }
  info.nonzerosPerEdge =
      info.edges > 0 ? static_cast<double>(info.nonzerosTotal) / info.edges : 0.0;
  info.mlpInputs = model.mlp.numInputs();
  info.mlpHidden = model.mlp.numHidden();
  info.mlpCoefficients = model.mlp.numCoefficients();
  info.mlpOutputs = static_cast<int>(model.mlp.basisMean.size());
  if (!model.thetaMlp.empty()) {
    const ThetaMlp& t = model.thetaMlp;
    info.thetaMlpInputs = t.numInputs();
    info.thetaMlpHidden = {static_cast<int>(t.w1.rows()), static_cast<int>(t.w2.rows())};
    info.thetaMlpOutputs = t.numOutputs();
    info.thetaMlpExpressions = t.expressions;
  }
  info.posePriorPoses = static_cast<int>(model.posePriorTheta.rows());
  info.hasBetaNeutral = model.betaNeutral.has_value();
  info.trainingData = model.trainingData;
  info.date = model.date;
  return info;
}

nlohmann::json toJson(const ModelInfo& info) {
  nlohmann::json j;
  j["path"] = info.path;
  j["format_version"] = info.formatVersion;
  j["vertices"] = info.vertices;
  j["faces"] = info.faces;
  j["edges"] = info.edges;
  j["joints"] = info.joints;
  j["shape_components"] = info.shapeComponents;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      j["components"][kModelKindNames[k]][kModelGroupNames[g]] = info.components[k][g];
      j["nonzeros"][kModelKindNames[k]][kModelGroupNames[g]] = info.nonzeros[k][g];
    }
  for (int g = 0; g < kModelGroups; ++g)
    j["nonzeros_per_group"][kModelGroupNames[g]] = info.nonzerosPerGroup[g];
  j["nonzeros_total"] = info.nonzerosTotal;
  j["nonzeros_per_edge"] = info.nonzerosPerEdge;
  j["mlp"] = {{"inputs", info.mlpInputs},
              {"hidden", info.mlpHidden},
              {"coefficients", info.mlpCoefficients},
              {"outputs", info.mlpOutputs}};
  j["theta_mlp"] = {{"inputs", info.thetaMlpInputs},
                    {"hidden", info.thetaMlpHidden},
                    {"outputs", info.thetaMlpOutputs},
                    {"expressions", info.thetaMlpExpressions}};
  j["pose_prior_poses"] = info.posePriorPoses;
  j["beta_neutral"] = info.hasBetaNeutral;
  j["training_data"] = info.trainingData;
  j["date"] = info.date;
  return j;
}

}  // namespace panoman
