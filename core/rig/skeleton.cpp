// Skeleton data: joint table, regression, mirror map, JSON file.

#include "core/rig/skeleton.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <system_error>
#include <unordered_map>

#include "core/base/error.h"
#include "core/io/atomic_file.h"

namespace panoman {

const char* const kTemplateJointNames[kTemplateJointCount] = {
    "pelvis",   "spine1",   "spine2",     "spine3",     "neck",       "head",       "jaw",
    "eye_l",    "eye_r",    "clavicle_l", "clavicle_r", "shoulder_l", "shoulder_r", "elbow_l",
    "elbow_r",  "wrist_l",  "wrist_r",    "thumb1_l",   "thumb2_l",   "thumb3_l",   "index1_l",
    "index2_l", "index3_l", "middle1_l",  "middle2_l",  "middle3_l",  "ring1_l",    "ring2_l",
    "ring3_l",  "pinky1_l", "pinky2_l",   "pinky3_l",   "thumb1_r",   "thumb2_r",   "thumb3_r",
    "index1_r", "index2_r", "index3_r",   "middle1_r",  "middle2_r",  "middle3_r",  "ring1_r",
    "ring2_r",  "ring3_r",  "pinky1_r",   "pinky2_r",   "pinky3_r",   "hip_l",      "hip_r",
    "knee_l",   "knee_r",   "ankle_l",    "ankle_r",    "toes_l",     "toes_r"};

// pelvis 0, spine1-3 1-3, neck 4, head 5, clavicles 9/10, shoulders 11/12, elbows 13/14,
// wrists 15/16, left hand 17-31, right hand 32-46, hips 47/48, knees 49/50, ankles 51/52.
const int kTemplateJointParents[kTemplateJointCount] = {
    -1, 0,  1,  2,  3,  4,  5,  5,  5,  3,  3,  9,  10, 11, 12, 13, 14, 15, 17,
    18, 15, 20, 21, 15, 23, 24, 15, 26, 27, 15, 29, 30, 16, 32, 33, 16, 35, 36,
    16, 38, 39, 16, 41, 42, 16, 44, 45, 0,  0,  47, 48, 49, 50, 51, 52};

int Skeleton::index(const std::string& name) const {
  for (size_t j = 0; j < names.size(); ++j)
    if (names[j] == name) return static_cast<int>(j);
  throw Error("skeleton: no joint named '" + name + "'");
}

Points regressJoints(const Skeleton& skeleton, const Points& V) {
  if (V.rows() != skeleton.regressor.cols())
    throw Error("regressJoints: the mesh has " + std::to_string(V.rows()) +
                " vertices, the skeleton's regressor " + std::to_string(skeleton.regressor.cols()));
  Points J = Points::Zero(skeleton.regressor.rows(), 3);
  for (Eigen::Index j = 0; j < skeleton.regressor.outerSize(); ++j)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skeleton.regressor, j); it;
         ++it)
      J.row(j) += it.value() * V.row(it.col());
  return J;
}

std::vector<int> mirrorMap(const Points& V, double tol) {
  const Eigen::Index n = V.rows();
  if (n == 0) return {};
  if (!(tol > 0) || !std::isfinite(tol)) throw Error("mirrorMap: tolerance must be positive");
  // Uniform grid of cell size >= tol: a partner within tol lies in one of the 27 cells around.
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const double cell = std::max(tol, 1e-3 * (hi - lo).norm());
  auto key = [&](const Eigen::RowVector3d& p) {
    std::array<long long, 3> k;
    for (int d = 0; d < 3; ++d) k[d] = static_cast<long long>(std::floor(p[d] / cell));
    return k;
  };
  auto hash = [](const std::array<long long, 3>& k) {
    return static_cast<size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
  };
  std::unordered_map<size_t, std::vector<int>> grid;
  for (Eigen::Index i = 0; i < n; ++i) grid[hash(key(V.row(i)))].push_back(static_cast<int>(i));
  std::vector<int> partner(static_cast<size_t>(n), -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d q(-V(i, 0), V(i, 1), V(i, 2));
    const auto k = key(q);
    double best = std::numeric_limits<double>::infinity();
    int found = -1;
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(hash({k[0] + dx, k[1] + dy, k[2] + dz}));
          if (it == grid.end()) continue;
          for (const int c : it->second) {
            const double d = (V.row(c) - q).norm();
            if (d < best || (d == best && c < found)) {
              best = d;
              found = c;
            }
          }
        }
    if (!(best <= tol)) {
      std::ostringstream s;
      s << "mesh is not mirror-symmetric about x = 0: vertex " << i << " at (" << V(i, 0) << ", "
        << V(i, 1) << ", " << V(i, 2) << ") has no partner within " << tol << " m";
      throw Error(s.str());
    }
    partner[static_cast<size_t>(i)] = found;
  }
  for (size_t i = 0; i < partner.size(); ++i) {
    const int p = partner[i];
    if (partner[static_cast<size_t>(p)] != static_cast<int>(i))
      throw Error("mesh is not mirror-symmetric about x = 0: vertices " + std::to_string(i) +
                  " and " + std::to_string(partner[static_cast<size_t>(p)]) +
                  " have the same mirror partner " + std::to_string(p));
  }
  return partner;
}

namespace {

constexpr double kSumTolerance = 1e-9;

std::string shortest(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

}  // namespace

void validateSkeleton(const Skeleton& s, int numVertices, const std::string& what) {
  const size_t J = s.names.size();
  if (J == 0) throw Error(what + ": the skeleton has no joints");
  if (s.parents.size() != J)
    throw Error(what + ": " + std::to_string(J) + " names but " + std::to_string(s.parents.size()) +
                " parents");
  std::set<std::string> seen;
  for (size_t j = 0; j < J; ++j) {
    if (s.names[j].empty()) throw Error(what + ": joint " + std::to_string(j) + " has no name");
    if (!seen.insert(s.names[j]).second)
      throw Error(what + ": joint name '" + s.names[j] + "' is used twice");
    const int p = s.parents[j];
    if (j == 0 && p != -1) throw Error(what + ": the root '" + s.names[0] + "' has a parent");
    if (j > 0 && (p < 0 || p >= static_cast<int>(j)))
      throw Error(what + ": joint '" + s.names[j] + "' has parent index " + std::to_string(p) +
                  " (must be in [0, " + std::to_string(j) + "))");
  }
  if (s.regressor.rows() != static_cast<Eigen::Index>(J) || s.regressor.cols() != numVertices)
    throw Error(what + ": the regressor is " + std::to_string(s.regressor.rows()) + " x " +
                std::to_string(s.regressor.cols()) + ", expected " + std::to_string(J) + " x " +
                std::to_string(numVertices));
  for (Eigen::Index j = 0; j < s.regressor.outerSize(); ++j) {
    double sum = 0;
    int count = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(s.regressor, j); it; ++it) {
      if (!std::isfinite(it.value()))
        throw Error(what + ": joint '" + s.names[static_cast<size_t>(j)] +
                    "' has a non-finite weight on vertex " + std::to_string(it.col()));
      sum += it.value();
      ++count;
    }
    if (count == 0 || std::abs(sum - 1.0) > kSumTolerance)
      throw Error(what + ": joint '" + s.names[static_cast<size_t>(j)] + "': weights sum to " +
                  shortest(sum) + " (must be 1 within 1e-9)");
  }
}

void writeSkeleton(const std::string& path, const Skeleton& s) {
  validateSkeleton(s, static_cast<int>(s.regressor.cols()), path + ": not written");
  // One line per list keeps the file readable and its diffs small.
  std::string out = "{\n  \"format\": \"panoman-skeleton\",\n  \"version\": 1,\n  \"vertices\": " +
                    std::to_string(s.regressor.cols()) + ",\n  \"joints\": [\n";
  for (int j = 0; j < s.numJoints(); ++j) {
    const int p = s.parents[static_cast<size_t>(j)];
    out += "    {\"name\": " + nlohmann::json(s.names[static_cast<size_t>(j)]).dump() +
           ", \"parent\": " +
           (p < 0 ? std::string("null") : nlohmann::json(s.names[static_cast<size_t>(p)]).dump()) +
           ",\n     \"vertices\": [";
    std::string weights;
    bool first = true;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(s.regressor, j); it; ++it) {
      if (!first) {
        out += ", ";
        weights += ", ";
      }
      first = false;
      out += std::to_string(it.col());
      weights += shortest(it.value());
    }
    out += "],\n     \"weights\": [" + weights + "]}" + (j + 1 < s.numJoints() ? ",\n" : "\n");
  }
  out += "  ]\n}\n";
  writeFileAtomically(path, out);
}

Skeleton readSkeleton(const std::string& path, int numVertices) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the skeleton file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(buffer.str());
  } catch (const nlohmann::json::exception& e) {
    std::string m = e.what();
    std::replace(m.begin(), m.end(), '\n', ' ');
    throw Error(path + ": not valid JSON (" + m + ")");
  }
  auto bad = [&](const std::string& what) { return Error(path + ": " + what); };
  if (!doc.is_object()) throw bad("not a skeleton file (the top level is not an object)");
  if (doc.value("format", std::string()) != "panoman-skeleton")
    throw bad("not a skeleton file (\"format\" is not \"panoman-skeleton\")");
  if (!doc.contains("version") || doc["version"] != 1)
    throw bad("unsupported skeleton file version (expected 1)");
  if (!doc.contains("vertices") || !doc["vertices"].is_number_integer())
    throw bad("\"vertices\" (the mesh's vertex count) is missing or not an integer");
  if (doc["vertices"].get<long long>() != numVertices)
    throw bad("made for a mesh of " + doc["vertices"].dump() + " vertices, this mesh has " +
              std::to_string(numVertices));
  if (!doc.contains("joints") || !doc["joints"].is_array() || doc["joints"].empty())
    throw bad("\"joints\" is missing, empty or not a list");
  const nlohmann::json& joints = doc["joints"];
  const size_t J = joints.size();

  Skeleton s;
  std::vector<std::string> parentNames(J);
  std::vector<bool> hasParent(J, false);
  std::unordered_map<std::string, int> byName;
  std::vector<Eigen::Triplet<double>> triplets;
  for (size_t j = 0; j < J; ++j) {
    const nlohmann::json& e = joints[j];
    const std::string where = "joint " + std::to_string(j);
    if (!e.is_object()) throw bad(where + " is not an object");
    if (!e.contains("name") || !e["name"].is_string() || e["name"].get<std::string>().empty())
      throw bad(where + " has no name");
    const std::string name = e["name"].get<std::string>();
    const std::string jn = "joint '" + name + "'";
    if (!byName.emplace(name, static_cast<int>(j)).second)
      throw bad("joint name '" + name + "' is used twice");
    s.names.push_back(name);
    if (!e.contains("parent")) throw bad(jn + " has no \"parent\" (null for the root)");
    if (e["parent"].is_string()) {
      parentNames[j] = e["parent"].get<std::string>();
      hasParent[j] = true;
    } else if (!e["parent"].is_null()) {
      throw bad(jn + ": \"parent\" must be a joint name or null");
    }
    if (!e.contains("vertices") || !e["vertices"].is_array() || !e.contains("weights") ||
        !e["weights"].is_array())
      throw bad(jn + " needs \"vertices\" and \"weights\" lists");
    const nlohmann::json& vs = e["vertices"];
    const nlohmann::json& ws = e["weights"];
    if (vs.size() != ws.size())
      throw bad(jn + " has " + std::to_string(vs.size()) + " vertices but " +
                std::to_string(ws.size()) + " weights");
    if (vs.empty()) throw bad(jn + " has no vertices");
    std::set<long long> used;
    double sum = 0;
    for (size_t k = 0; k < vs.size(); ++k) {
      if (!vs[k].is_number_integer())
        throw bad(jn + ": vertex " + vs[k].dump() + " is not an index");
      const long long v = vs[k].get<long long>();
      if (v < 0 || v >= numVertices)
        throw bad(jn + ": vertex " + std::to_string(v) + " is outside [0, " +
                  std::to_string(numVertices) + ")");
      if (!used.insert(v).second)
        throw bad(jn + ": vertex " + std::to_string(v) + " is listed twice");
      if (!ws[k].is_number()) throw bad(jn + ": weight " + ws[k].dump() + " is not a number");
      const double w = ws[k].get<double>();
      if (!std::isfinite(w)) throw bad(jn + ": a weight is not finite");
      sum += w;
      triplets.emplace_back(static_cast<int>(j), static_cast<int>(v), w);
    }
    if (std::abs(sum - 1.0) > kSumTolerance)
      throw bad(jn + ": weights sum to " + shortest(sum) + " (must be 1 within 1e-9)");
  }
  // The tree: known parents, no cycle, one root listed first, parents before children.
  std::vector<int> parent(J, -1);
  for (size_t j = 0; j < J; ++j) {
    if (!hasParent[j]) continue;
    const auto it = byName.find(parentNames[j]);
    if (it == byName.end())
      throw bad("joint '" + s.names[j] + "': unknown parent '" + parentNames[j] + "'");
    parent[j] = it->second;
  }
  for (size_t j = 0; j < J; ++j) {
    size_t steps = 0;
    for (int k = static_cast<int>(j); k >= 0; k = parent[static_cast<size_t>(k)]) {
      if (++steps > J) throw bad("joint '" + s.names[j] + "': its parents form a cycle");
    }
  }
  int roots = 0;
  for (size_t j = 0; j < J; ++j) roots += parent[j] < 0;
  if (roots != 1)
    throw bad("the skeleton has " + std::to_string(roots) +
              " roots (joints without a parent); "
              "it needs exactly one");
  if (parent[0] >= 0) throw bad("the root must be the first joint");
  for (size_t j = 1; j < J; ++j)
    if (parent[j] >= static_cast<int>(j))
      throw bad("joint '" + s.names[j] + "': its parent '" + parentNames[j] +
                "' is listed after it (parents must come first)");
  s.parents = parent;
  s.regressor.resize(static_cast<Eigen::Index>(J), numVertices);
  s.regressor.setFromTriplets(triplets.begin(), triplets.end());
  s.regressor.makeCompressed();
  return s;
}

}  // namespace panoman
