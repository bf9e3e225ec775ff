#include "core/io/dataset.h"

#include <cmath>
#include <filesystem>

#include "core/base/error.h"
#include "core/base/parallel.h"
#include "core/io/npz.h"

namespace panoman {

namespace {

namespace fs = std::filesystem;

Points pointsAt(const std::vector<float>& data, int i, int nv) {
  Points P(nv, 3);
  const float* p = data.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(nv) * 3;
  for (Eigen::Index k = 0; k < P.size(); ++k) P.data()[k] = p[k];
  return P;
}

std::string shapeText(const std::vector<std::int64_t>& shape) {
  std::string s = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) s += (k ? ", " : "") + std::to_string(shape[k]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

/// Reads `path` and checks dtype and shape against `want` (-1: any extent).
NpyArray readChecked(const std::string& path, DType dtype, const std::vector<std::int64_t>& want,
                     const std::string& meaning) {
  NpyArray a = readNpy(path);
  if (a.dtype != dtype) {
    throw Error(path + ": expected dtype " + dtypeName(dtype) + " (" + meaning + "), found " +
                dtypeName(a.dtype));
  }
  bool ok = a.shape.size() == want.size();
  for (std::size_t k = 0; ok && k < want.size(); ++k) ok = want[k] < 0 || want[k] == a.shape[k];
  if (!ok) {
    throw Error(path + ": expected shape " + meaning + ", found " + shapeText(a.shape));
  }
  requireFinite(a, path, "data");
  return a;
}

std::vector<float> meshes(const std::string& path, int nv, const std::string& what, int& count) {
  const std::string meaning = "(" + what + ", " + std::to_string(nv) + ", 3)";
  NpyArray a = readNpy(path);
  if (a.dtype != DType::Float32 && a.dtype != DType::Float64) {
    throw Error(path + ": expected float32 or float64 " + meaning + ", found " +
                dtypeName(a.dtype));
  }
  if (a.shape.size() != 3 || a.shape[2] != 3) {
    throw Error(path + ": expected shape " + meaning + ", found " + shapeText(a.shape));
  }
  if (a.shape[1] != nv) {
    throw Error(path + ": meshes have " + std::to_string(a.shape[1]) +
                " vertices but the template has " + std::to_string(nv) +
                " (a dataset must be registered to the template's topology)");
  }
  if (a.shape[0] < 1) throw Error(path + ": holds no meshes");
  requireFinite(a, path, "data");
  count = static_cast<int>(a.shape[0]);
  if (a.dtype == DType::Float32) return a.asFloats();
  const std::vector<double> d = a.asDoubles();
  return std::vector<float>(d.begin(), d.end());
}

std::string requireFile(const std::string& path) {
  if (!fs::exists(path)) throw Error(path + ": missing (the dataset layout is `panoman synth`'s)");
  return path;
}

/// Checks that mesh P is registered to the topology: no edge of length 0 and, against `rest`
/// when given, no edge longer or shorter by more than 10 times.
void checkRegistered(const Topology& topo, const Points& P, const Points* rest,
                     const std::string& file, const std::string& what) {
  const auto& E = topo.edges();
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    const double l = (P.row(E(e, 0)) - P.row(E(e, 1))).norm();
    if (!(l > 0)) {
      throw Error(file + ": " + what + " has an edge of length 0 (vertices " +
                  std::to_string(E(e, 0)) + ", " + std::to_string(E(e, 1)) +
                  "); not a mesh of the template's topology");
    }
    if (rest) {
      const double r = l / (rest->row(E(e, 0)) - rest->row(E(e, 1))).norm();
      if (!(r <= 10.0 && r >= 0.1)) {
        throw Error(file + ": " + what + " stretches edge " + std::to_string(e) + " by " +
                    std::to_string(r) +
                    " against its rest shape; not registered to the template's topology");
      }
    }
  }
}

}  // namespace

Points DatasetSubset::sample(int i, int numVertices) const {
  return pointsAt(vertices, i, numVertices);
}

Points DatasetSubset::restOf(int i, int numVertices) const {
  return pointsAt(rest, identity[static_cast<std::size_t>(i)], numVertices);
}

Points DatasetSubset::identityRest(int id, int numVertices) const {
  return pointsAt(rest, id, numVertices);
}

Points Dataset::identityRest(int i) const { return pointsAt(shapeRest, i, numVertices); }

void checkDatasetRegistered(const Dataset& d, const Topology& topo, int threads,
                            const std::function<void(const std::string&, int, int)>& progress) {
  const int nv = d.numVertices;
  for (const DatasetSubset& s : d.subsets) {
    const std::string vPath = d.dir + "/" + s.name + "/vertices.npy";
    parallelFor(s.samples, threads, "check " + s.name, progress, [&](int i) {
      const Points rest = s.restOf(i, nv);
      checkRegistered(topo, s.sample(i, nv), &rest, vPath, "sample " + std::to_string(i));
    });
  }
}

Dataset loadDataset(const std::string& dir, const Topology& topo, int threads) {
  Dataset d = readDataset(dir, topo);
  checkDatasetRegistered(d, topo, threads, {});
  return d;
}

Dataset readDataset(const std::string& dir, const Topology& topo) {
  if (!fs::is_directory(dir)) throw Error(dir + ": no such dataset folder");
  Dataset d;
  d.dir = dir;
  d.numVertices = topo.numVertices();
  const int nv = d.numVertices;
  const std::string shapePath = requireFile(dir + "/shape/rest.npy");
  d.shapeRest = meshes(shapePath, nv, "identities", d.identities);
  if (d.identities < 2) throw Error(shapePath + ": the shape PCA needs at least 2 identities");
  for (int i = 0; i < d.identities; ++i) {
    checkRegistered(topo, d.identityRest(i), nullptr, shapePath,
                    "identity " + std::to_string(i));
  }
  if (const std::string sPath = dir + "/shape/slider_identities.npy"; fs::exists(sPath)) {
    const NpyArray a = readChecked(sPath, DType::Int32, {-1}, "(identities,)");
    d.sliderIdentities = a.asInt32();
    for (std::size_t k = 0; k < d.sliderIdentities.size(); ++k) {
      const int id = d.sliderIdentities[k];
      if (id < 0 || id >= d.identities || (k > 0 && id <= d.sliderIdentities[k - 1]))
        throw Error(sPath + ": element " + std::to_string(k) + " is " + std::to_string(id) +
                    ", not an increasing identity index below " + std::to_string(d.identities));
    }
  }
  for (int g = 0; g < 3; ++g) {
    DatasetSubset& s = d.subsets[static_cast<std::size_t>(g)];
    s.name = kDatasetSubsets[g];
    const std::string sub = dir + "/" + s.name;
    const std::string vPath = requireFile(sub + "/vertices.npy");
    const std::string rPath = requireFile(sub + "/rest.npy");
    const std::string iPath = requireFile(sub + "/identity.npy");
    s.vertices = meshes(vPath, nv, "samples", s.samples);
    s.rest = meshes(rPath, nv, "identities", s.identities);
    const NpyArray ids =
        readChecked(iPath, DType::Int32, {s.samples}, shapeText({s.samples}));
    s.identity = ids.asInt32();
    for (int i = 0; i < s.samples; ++i) {
      const int id = s.identity[static_cast<std::size_t>(i)];
      if (id < 0 || id >= s.identities) {
        throw Error(iPath + ": element " + std::to_string(i) + " is " + std::to_string(id) +
                    ", outside the " + std::to_string(s.identities) + " rows of rest.npy");
      }
    }
    for (int i = 0; i < s.identities; ++i) {
      checkRegistered(topo, pointsAt(s.rest, i, nv), nullptr, rPath,
                      "identity " + std::to_string(i));
    }

    const std::string tPath = sub + "/theta.npy";
    if (fs::exists(tPath)) {
      std::string meaning = "(";
      meaning += std::to_string(s.samples);
      meaning += ", columns)";
      const NpyArray t = readChecked(tPath, DType::Float32, {s.samples, -1}, meaning);
      s.thetaColumns = static_cast<int>(t.shape[1]);
      s.theta = t.asFloats();
    }
  }
  return d;
}

}  // namespace panoman
