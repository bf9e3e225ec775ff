#include "core/rig/face_landmarks.h"

#include "core/io/atomic_file.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/rig/skeleton.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

[[noreturn]] void fail(const std::string& message) {
  throw Error("computeFaceLandmarks: " + message);
}

Vec3 at(const Points& V, int i) { return V.row(i).transpose(); }

// ---------------------------------------------------------------------------------------------
// Quads: the template's triangles come in pairs (rows 2k, 2k+1) that split quad k.

struct QuadMesh {
  std::vector<std::vector<int>> neighbors;                      // quad-edge neighbours per vertex
  std::unordered_map<std::uint64_t, std::array<int, 2>> edges;  // quad edge -> its quads (-1: none)
  std::vector<std::array<int, 4>> quads;

  static std::uint64_t key(int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  }
};

QuadMesh buildQuads(const Triangles& F, int numVertices) {
  if (F.rows() % 2 != 0) fail("an odd number of triangles; expected quads split into pairs");
  QuadMesh q;
  q.neighbors.resize(numVertices);
  for (Eigen::Index k = 0; k < F.rows(); k += 2) {
    const Eigen::Vector3i t1 = F.row(k).transpose(), t2 = F.row(k + 1).transpose();
    int u1 = -1;
    for (int i = 0; i < 3; ++i)
      if (t1[i] != t2[0] && t1[i] != t2[1] && t1[i] != t2[2]) u1 = i;
    int u2 = -1;
    for (int i = 0; i < 3; ++i)
      if (t2[i] != t1[0] && t2[i] != t1[1] && t2[i] != t1[2]) u2 = t2[i];
    if (u1 < 0 || u2 < 0)
      fail("triangles " + std::to_string(k) + " and " + std::to_string(k + 1) +
           " do not form a quad; expected the template's triangulation");
    const std::array<int, 4> quad = {t1[u1], t1[(u1 + 1) % 3], u2, t1[(u1 + 2) % 3]};
    const int qi = static_cast<int>(q.quads.size());
    q.quads.push_back(quad);
    for (int c = 0; c < 4; ++c) {
      const int a = quad[c], b = quad[(c + 1) % 4];
      auto [it, fresh] = q.edges.try_emplace(QuadMesh::key(a, b), std::array<int, 2>{-1, -1});
      if (fresh) {
        it->second[0] = qi;
        q.neighbors[a].push_back(b);
        q.neighbors[b].push_back(a);
      } else {
        it->second[1] = qi;
      }
    }
  }
  return q;
}

/// The vertex after `cur` on the quad edge loop ... prev, cur: straight across a valence-4 vertex,
/// i.e. the neighbour of cur that shares no quad with the edge (prev, cur). -1 if there is none.
int nextOnLoop(const QuadMesh& q, int prev, int cur) {
  if (q.neighbors[cur].size() != 4) return -1;
  const auto it = q.edges.find(QuadMesh::key(prev, cur));
  if (it == q.edges.end()) return -1;
  int found = -1;
  for (int w : q.neighbors[cur]) {
    bool inQuad = false;
    for (int qi : it->second)
      if (qi >= 0)
        for (int v : q.quads[qi]) inQuad = inQuad || v == w;
    if (inQuad) continue;
    if (found >= 0) return -1;
    found = w;
  }
  return found;
}

/// The closed quad edge loop that starts with the edge a -> b, or {} if it is open, runs into an
/// irregular vertex or is longer than maxLength.
std::vector<int> traceLoop(const QuadMesh& q, int a, int b, int maxLength) {
  std::vector<int> loop = {a, b};
  while (static_cast<int>(loop.size()) <= maxLength) {
    const int n = nextOnLoop(q, loop[loop.size() - 2], loop.back());
    if (n < 0) return {};
    if (n == a) return nextOnLoop(q, loop.back(), a) == b ? loop : std::vector<int>{};
    if (std::find(loop.begin(), loop.end(), n) != loop.end()) return {};
    loop.push_back(n);
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers.


/// Signed mean curvature per vertex (1/m): H = -(Delta p . n) / 2 with the cotangent Laplacian
/// Delta p and the area-weighted normal n; positive where the surface is convex (1/r on a sphere
/// seen from outside), negative in cavities.
Eigen::VectorXd meanCurvature(const Points& V, const Triangles& F) {
  const Eigen::Index nv = V.rows();
  Points lap = Points::Zero(nv, 3), normal = Points::Zero(nv, 3);
  Eigen::VectorXd area = Eigen::VectorXd::Zero(nv);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 p0 = at(V, F(f, 0)), p1 = at(V, F(f, 1)), p2 = at(V, F(f, 2));
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    const double a = n.norm();
    if (a == 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, k), j = F(f, (k + 1) % 3), l = F(f, (k + 2) % 3);
      const Vec3 u = at(V, i) - at(V, l), w = at(V, j) - at(V, l);
      const double cot = u.dot(w) / a;
      const Vec3 d = 0.5 * cot * (at(V, j) - at(V, i));
      lap.row(i) += d.transpose();
      lap.row(j) -= d.transpose();
      normal.row(i) += n.transpose();
      area[i] += a / 6;
    }
  }
  Eigen::VectorXd H = Eigen::VectorXd::Zero(nv);
  for (Eigen::Index i = 0; i < nv; ++i) {
    const double len = normal.row(i).norm();
    if (area[i] > 0 && len > 0) H[i] = -0.5 * lap.row(i).dot(normal.row(i)) / (len * area[i]);
  }
  return H;
}

/// Connected pieces (over triangle edges) of the vertices with mask[i]; largest first.
std::vector<std::vector<int>> components(const std::vector<std::vector<int>>& adj,
                                         const std::vector<char>& mask) {
  std::vector<std::vector<int>> out;
  std::vector<char> seen(mask.size(), 0);
  for (size_t s = 0; s < mask.size(); ++s) {
    if (!mask[s] || seen[s]) continue;
    std::vector<int> comp = {static_cast<int>(s)};
    seen[s] = 1;
    for (size_t k = 0; k < comp.size(); ++k)
      for (int w : adj[comp[k]])
        if (mask[w] && !seen[w]) {
          seen[w] = 1;
          comp.push_back(w);
        }
    out.push_back(std::move(comp));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return out;
}

struct Sphere {
  Vec3 centre;
  double radius = 0;
};

/// Algebraic least-squares sphere through the points `ids` of V.
Sphere fitSphere(const Points& V, const std::vector<int>& ids) {
  if (ids.size() < 10) fail("too few points (" + std::to_string(ids.size()) + ") to fit a sphere");
  Eigen::MatrixXd A(ids.size(), 4);
  Eigen::VectorXd b(ids.size());
  for (size_t k = 0; k < ids.size(); ++k) {
    const Vec3 p = at(V, ids[k]);
    A.row(static_cast<Eigen::Index>(k)) << 2 * p.x(), 2 * p.y(), 2 * p.z(), 1.0;
    b[static_cast<Eigen::Index>(k)] = p.squaredNorm();
  }
  const Eigen::Vector4d x = A.colPivHouseholderQr().solve(b);
  Sphere s;
  s.centre = x.head<3>();
  s.radius = std::sqrt(std::max(0.0, x[3] + s.centre.squaredNorm()));
  return s;
}

/// The surface point first hit by a ray travelling along -axis through the point whose other
/// two coordinates are (u, v) (axis 2: ray along -z at (x, y) = (u, v); axis 0: along -x at
/// (y, z) = (u, v)); returns the corner of the hit triangle nearest the hit point. Hits beyond
/// maxHit along the axis are ignored (the arms, for a ray from the side).
int rayHitVertex(const Points& V, const Triangles& F, int axis, double u, double v,
                 const std::string& what, double maxHit = std::numeric_limits<double>::infinity()) {
  const int a0 = axis == 2 ? 0 : 1, a1 = axis == 2 ? 1 : 2;
  double best = -std::numeric_limits<double>::infinity();
  int bestVertex = -1;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 p[3] = {at(V, F(f, 0)), at(V, F(f, 1)), at(V, F(f, 2))};
    const double x0 = p[0][a0], y0 = p[0][a1];
    const double d = (p[1][a0] - x0) * (p[2][a1] - y0) - (p[2][a0] - x0) * (p[1][a1] - y0);
    if (d == 0) continue;
    const double w1 = ((u - x0) * (p[2][a1] - y0) - (p[2][a0] - x0) * (v - y0)) / d;
    const double w2 = ((p[1][a0] - x0) * (v - y0) - (u - x0) * (p[1][a1] - y0)) / d;
    const double w0 = 1 - w1 - w2;
    if (w0 < 0 || w1 < 0 || w2 < 0) continue;
    const Vec3 hit = w0 * p[0] + w1 * p[1] + w2 * p[2];
    if (hit[axis] <= best || hit[axis] > maxHit) continue;
    best = hit[axis];
    int nearest = 0;
    for (int k = 1; k < 3; ++k)
      if ((p[k] - hit).squaredNorm() < (p[nearest] - hit).squaredNorm()) nearest = k;
    bestVertex = F(f, nearest);
  }
  if (bestVertex < 0) fail("no skin found for " + what);
  return bestVertex;
}

/// Winding number about the z axis through c, and the area enclosed, of a loop projected onto
/// the xy plane.
std::pair<int, double> windingAndArea(const Points& V, const std::vector<int>& loop,
                                      const Vec3& c) {
  double turn = 0, area = 0;
  for (size_t k = 0; k < loop.size(); ++k) {
    const Vec3 a = at(V, loop[k]) - c, b = at(V, loop[(k + 1) % loop.size()]) - c;
    turn += std::atan2(a.x() * b.y() - a.y() * b.x(), a.x() * b.x() + a.y() * b.y());
    area += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  return {static_cast<int>(std::lround(turn / (2 * std::numbers::pi))), std::abs(area)};
}

/// The two halves of a closed loop between positions i and j: from i to j forwards and from i
/// to j backwards, both including i and j.
std::pair<std::vector<int>, std::vector<int>> halves(const std::vector<int>& loop, size_t i,
                                                     size_t j) {
  const size_t n = loop.size();
  std::vector<int> fwd, bwd;
  for (size_t k = i;; k = (k + 1) % n) {
    fwd.push_back(loop[k]);
    if (k == j) break;
  }
  for (size_t k = i;; k = (k + n - 1) % n) {
    bwd.push_back(loop[k]);
    if (k == j) break;
  }
  return {fwd, bwd};
}

/// Loop made of `first` (from its start to its end) then `second` reversed without its ends.
std::vector<int> joinHalves(const std::vector<int>& first, const std::vector<int>& second) {
  std::vector<int> loop = first;
  for (size_t k = second.size() - 2; k >= 1; --k) loop.push_back(second[k]);
  return loop;
}

double meanY(const Points& V, const std::vector<int>& ids) {
  double s = 0;
  for (int i : ids) s += V(i, 1);
  return s / static_cast<double>(ids.size());
}

/// The vertex of `half` (ends excluded) nearest the plane bisecting the segment a-b.
int bisectorVertex(const Points& V, const std::vector<int>& half, const Vec3& a, const Vec3& b) {
  const Vec3 mid = 0.5 * (a + b), u = (b - a).normalized();
  int best = -1;
  double bestD = std::numeric_limits<double>::infinity();
  for (size_t k = 1; k + 1 < half.size(); ++k) {
    const double d = std::abs((at(V, half[k]) - mid).dot(u));
    if (d < bestD) {
      bestD = d;
      best = half[k];
    }
  }
  if (best < 0) fail("a loop half has no inner vertex");
  return best;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const std::vector<std::string>& faceLandmarkNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {
        "head_top",         "forehead",  "glabella",      "nasion",        "nose_tip",
        "nasal_base",       "upper_lip", "stomion_upper", "stomion_lower", "lower_lip",
        "labiomental_fold", "chin",      "chin_bottom",   "throat"};
    for (const char* pair :
         {"mouth_corner", "alar", "eye_inner", "eye_outer", "upper_lid", "lower_lid", "brow_inner",
          "brow_mid", "brow_outer", "cheekbone", "cheek", "ear", "jaw_angle"}) {
      n.push_back(std::string(pair) + "_L");
      n.push_back(std::string(pair) + "_R");
    }
    return n;
  }();
  return names;
}

int FaceLandmarks::vertex(std::string_view name) const {
  for (const FaceLandmark& p : points)
    if (p.name == name) return p.vertex;
  throw Error("face landmarks: no landmark called '" + std::string(name) + "'");
}

FaceLandmarks computeFaceLandmarks(const Points& V, const Triangles& F) {
  const int nv = static_cast<int>(V.rows());
  const std::vector<int> mirror = mirrorMap(V, 1e-6);
  const QuadMesh quads = buildQuads(F, nv);
  const std::vector<std::vector<int>> adj = vertexNeighbors(F, nv);
  std::map<std::string, int> lm;

  // --- The midline loop: vertices that are their own mirror image.
  std::vector<int> mid;
  {
    int start = -1;
    for (int i = 0; i < nv; ++i)
      if (mirror[i] == i && (start < 0 || V(i, 1) > V(start, 1))) start = i;
    if (start < 0) fail("no vertex on the plane x = 0");
    auto midNeighbors = [&](int v) {
      std::vector<int> out;
      for (int w : adj[v])
        if (mirror[w] == w) out.push_back(w);
      return out;
    };
    int prev = -1, cur = start;
    do {
      const std::vector<int> nb = midNeighbors(cur);
      if (nb.size() != 2) fail("the midline is not a simple loop at vertex " + std::to_string(cur));
      mid.push_back(cur);
      const int next = nb[0] != prev ? nb[0] : nb[1];
      prev = cur;
      cur = next;
      if (static_cast<int>(mid.size()) > nv) fail("the midline does not close");
    } while (cur != start);
  }
  const int nm = static_cast<int>(mid.size());
  std::vector<int> midPos(nv, -1);
  for (int k = 0; k < nm; ++k) midPos[mid[k]] = k;
  auto m = [&](int k) { return mid[((k % nm) + nm) % nm]; };
  auto y = [&](int k) { return V(m(k), 1); };
  auto z = [&](int k) { return V(m(k), 2); };

  // --- Profile above the mouth.
  const double yMax = V.col(1).maxCoeff(), yMin = V.col(1).minCoeff();
  int kNose = -1;
  for (int k = 0; k < nm; ++k) {
    if (y(k) < yMax - 0.15 * (yMax - yMin)) continue;
    if (kNose < 0 || z(k) > z(kNose) || (z(k) == z(kNose) && y(k) > y(kNose))) kNose = k;
  }
  if (kNose < 0) fail("no midline vertex in the top of the body");
  const int down = y(kNose + 1) < y(kNose - 1) ? 1 : -1, up = -down;
  auto walk = [&](int k, int dir, const std::function<bool(int, int)>& goOn) {
    for (int steps = 0; steps < nm && goOn(k, k + dir); ++steps) k += dir;
    return k;
  };
  const int kStomionUp = walk(kNose, down, [&](int a, int b) { return y(b) < y(a); });
  const int kDip = walk(kNose, down, [&](int a, int b) { return z(b) <= z(a); });
  if ((kStomionUp - kDip) * down <= 0) fail("no upper lip between the nose tip and the mouth");
  int kUpperLip = kDip + down;
  for (int k = kDip + down; k != kStomionUp + down; k += down)
    if (z(k) > z(kUpperLip)) kUpperLip = k;
  int kNasalBase = -1;
  {
    const Eigen::Vector2d a(y(kNose), z(kNose)), b(y(kUpperLip), z(kUpperLip));
    Eigen::Vector2d n(b.y() - a.y(), a.x() - b.x());  // perpendicular to the chord
    if (n.y() > 0) n = -n;                            // pointing backwards (-z)
    n.normalize();
    double best = -1;
    for (int k = kNose + down; k != kUpperLip; k += down) {
      const double depth = (Eigen::Vector2d(y(k), z(k)) - a).dot(n);
      if (depth > best) {
        best = depth;
        kNasalBase = k;
      }
    }
    if (kNasalBase < 0) fail("no nasal base between the nose tip and the upper lip");
  }
  const int kNasion = walk(kNose, up, [&](int a, int b) { return z(b) < z(a); });
  const int kGlabella = walk(kNasion, up, [&](int a, int b) { return z(b) > z(a); });
  int kTop = 0;
  for (int k = 0; k < nm; ++k)
    if (y(k) > y(kTop)) kTop = k;
  int kForehead = kGlabella;
  {
    const double target = 0.5 * (y(kGlabella) + y(kTop));
    for (int k = kGlabella; m(k) != m(kTop); k += up)
      if (std::abs(y(k) - target) < std::abs(y(kForehead) - target)) kForehead = k;
  }
  lm["head_top"] = m(kTop);
  lm["forehead"] = m(kForehead);
  lm["glabella"] = m(kGlabella);
  lm["nasion"] = m(kNasion);
  lm["nose_tip"] = m(kNose);
  lm["nasal_base"] = m(kNasalBase);
  lm["upper_lip"] = m(kUpperLip);
  const int stomionUp = m(kStomionUp);
  lm["stomion_upper"] = stomionUp;

  // --- The lip contact loop: the quad loop through stomion_upper, across the midline.
  std::vector<int> lipLoop;
  int stomionLow = -1;
  {
    int side = -1;
    for (int w : quads.neighbors[stomionUp])
      if (V(w, 0) > 0 && mirror[w] != w) side = w;
    if (side < 0) fail("stomion_upper has no quad edge towards +x");
    lipLoop = traceLoop(quads, stomionUp, side, 400);
    if (lipLoop.empty()) fail("the edge loop through stomion_upper is not closed");
    for (int v : lipLoop)
      if (mirror[v] == v && v != stomionUp) {
        if (stomionLow >= 0) fail("the lip loop crosses the midline more than twice");
        stomionLow = v;
      }
    if (stomionLow < 0) fail("the lip loop does not cross the midline again");
  }
  const int kStomionLow = midPos[stomionLow];
  {
    // stomion_lower must come after the mouth bag walking on from stomion_upper.
    const int steps = ((kStomionLow - kStomionUp) * down % nm + nm) % nm;
    if (steps < 3 || steps > nm / 2) fail("stomion_lower is not across the mouth bag");
  }
  lm["stomion_lower"] = stomionLow;
  int cornerL = -1;
  {
    const double yMid = 0.5 * (V(stomionUp, 1) + V(stomionLow, 1));
    for (int v : lipLoop) {
      if (V(v, 0) <= 0) continue;
      if (cornerL < 0 || V(v, 0) > V(cornerL, 0) ||
          (V(v, 0) == V(cornerL, 0) && std::abs(V(v, 1) - yMid) < std::abs(V(cornerL, 1) - yMid)))
        cornerL = v;
    }
    const int cornerR = mirror[cornerL];
    const auto iL = std::find(lipLoop.begin(), lipLoop.end(), cornerL) - lipLoop.begin();
    const auto iR = std::find(lipLoop.begin(), lipLoop.end(), cornerR) - lipLoop.begin();
    if (iR == static_cast<long>(lipLoop.size())) fail("the lip loop is not mirror-symmetric");
    auto [a, b] = halves(lipLoop, static_cast<size_t>(iL), static_cast<size_t>(iR));
    const bool aUpper = std::find(a.begin(), a.end(), stomionUp) != a.end();
    lipLoop = aUpper ? joinHalves(a, b) : joinHalves(b, a);
    lm["mouth_corner_L"] = cornerL;
  }

  // --- Profile below the mouth.
  const int kLowerLip = walk(kStomionLow, down, [&](int a, int b) { return z(b) > z(a); });
  const int kFold = walk(kLowerLip, down, [&](int a, int b) { return z(b) < z(a); });
  const int kChin = walk(kFold, down, [&](int a, int b) { return z(b) > z(a); });
  const int kChinBottom =
      walk(kChin, down,
           [&](int a, int b) {
             return !(z(b) < z(a) &&
                      z(a) - z(b) > y(a) - y(b));  // stop once going back more than down
           }) +
      down;
  const int kThroat = walk(kChinBottom, down, [&](int a, int b) {
    return !(y(a) - y(b) > std::abs(z(a) - z(b)));  // stop before going down more than back
  });
  lm["lower_lip"] = m(kLowerLip);
  lm["labiomental_fold"] = m(kFold);
  lm["chin"] = m(kChin);
  lm["chin_bottom"] = m(kChinBottom);
  lm["throat"] = m(kThroat);

  // --- Left eye socket: the largest concave patch of the left upper face, and its sphere.
  const Eigen::VectorXd H = meanCurvature(V, F);
  const double yNose = V(m(kNose), 1);
  const double concave = -5.0 / (yMax - yNose);
  std::vector<char> mask(nv, 0);
  for (int i = 0; i < nv; ++i) mask[i] = V(i, 0) > 0 && V(i, 1) > yNose && H[i] < concave;
  const auto eyePatches = components(adj, mask);
  if (eyePatches.empty()) fail("no concave eye socket above the nose");
  Sphere eye = fitSphere(V, eyePatches[0]);
  for (int it = 0; it < 12; ++it) {
    const double tol = eye.radius * std::max(0.2 * std::pow(0.6, it), 0.015);
    std::vector<int> inliers;
    for (int i = 0; i < nv; ++i)
      if (V(i, 1) > yNose && std::abs((at(V, i) - eye.centre).norm() - eye.radius) < tol)
        inliers.push_back(i);
    eye = fitSphere(V, inliers);
  }

  // --- Left eyelid rim: the closed quad loop around the socket's forward axis that encloses the
  // --- least area seen from the front.
  std::vector<int> rim;
  {
    std::set<std::vector<int>> seen;
    double bestArea = std::numeric_limits<double>::infinity();
    for (int v = 0; v < nv; ++v) {
      if ((at(V, v) - eye.centre).norm() > 1.3 * eye.radius) continue;
      for (int w : quads.neighbors[v]) {
        std::vector<int> loop = traceLoop(quads, v, w, 200);
        if (loop.empty()) continue;
        std::vector<int> key = loop;
        std::sort(key.begin(), key.end());
        if (!seen.insert(key).second) continue;
        bool near = true;
        for (int u : loop) near = near && (at(V, u) - eye.centre).norm() < 1.6 * eye.radius;
        if (!near) continue;
        const auto [winding, area] = windingAndArea(V, loop, eye.centre);
        if (std::abs(winding) == 1 && area < bestArea) {
          bestArea = area;
          rim = loop;
        }
      }
    }
    if (rim.empty()) fail("no closed edge loop around the left eye socket");
  }
  size_t ia = 0, ib = 1;
  for (size_t i = 0; i < rim.size(); ++i)
    for (size_t j = i + 1; j < rim.size(); ++j)
      if ((at(V, rim[i]) - at(V, rim[j])).squaredNorm() >
          (at(V, rim[ia]) - at(V, rim[ib])).squaredNorm()) {
        ia = i;
        ib = j;
      }
  if (V(rim[ia], 0) > V(rim[ib], 0)) std::swap(ia, ib);  // ia: inner corner (nearer the midline)
  const int eyeInner = rim[ia], eyeOuter = rim[ib];
  {
    auto [a, b] = halves(rim, ia, ib);
    if (meanY(V, a) < meanY(V, b)) std::swap(a, b);  // a: the upper lid
    lm["upper_lid_L"] = bisectorVertex(V, a, at(V, eyeInner), at(V, eyeOuter));
    lm["lower_lid_L"] = bisectorVertex(V, b, at(V, eyeInner), at(V, eyeOuter));
    rim = joinHalves(a, b);
  }
  lm["eye_inner_L"] = eyeInner;
  lm["eye_outer_L"] = eyeOuter;

  // --- Points set by the eyes and the mouth, found by rays onto the skin.
  const double iod = 2 * eye.centre.x();  // distance between the two socket centres
  const Vec3 c = eye.centre, pIn = at(V, eyeInner), pOut = at(V, eyeOuter);
  const Vec3 pCorner = at(V, cornerL);
  auto front = [&](double x, double yy, const char* what) {
    return rayHitVertex(V, F, 2, x, yy, what);
  };
  lm["brow_inner_L"] = front(pIn.x(), c.y() + 0.28 * iod, "brow_inner_L");
  lm["brow_mid_L"] = front(0.5 * (pIn.x() + pOut.x()), c.y() + 0.30 * iod, "brow_mid_L");
  lm["brow_outer_L"] =
      front(pOut.x() + 0.15 * (pOut.x() - pIn.x()), c.y() + 0.26 * iod, "brow_outer_L");
  lm["cheekbone_L"] = front(c.x() + 0.12 * iod, c.y() - 0.40 * iod, "cheekbone_L");
  lm["cheek_L"] = front(pCorner.x() + 0.35 * iod, pCorner.y() + 0.12 * iod, "cheek_L");
  lm["alar_L"] =
      front(0.8 * pCorner.x(), V(m(kNasalBase), 1) + 0.35 * (V(m(kNose), 1) - V(m(kNasalBase), 1)),
            "alar_L");

  // --- Ear: the deepest point of the largest concave patch on the side of the head.
  for (int i = 0; i < nv; ++i)
    mask[i] = V(i, 0) > c.x() + 0.35 * iod && V(i, 1) > V(stomionUp, 1) &&
              V(i, 1) < c.y() + eye.radius && H[i] < concave;
  const auto earPatches = components(adj, mask);
  if (earPatches.empty()) fail("no concave ear on the side of the head");
  int ear = earPatches[0][0];
  for (int v : earPatches[0])
    if (V(v, 0) < V(ear, 0)) ear = v;
  lm["ear_L"] = ear;
  lm["jaw_angle_L"] = rayHitVertex(V, F, 0, pCorner.y() - 0.25 * iod, V(ear, 2) + 0.2 * iod,
                                   "jaw_angle_L", V(ear, 0) + 0.2 * iod);

  // --- Assemble; right landmarks are mirror images.
  FaceLandmarks out;
  for (const std::string& name : faceLandmarkNames()) {
    int v = -1;
    if (name.ends_with("_R")) {
      v = mirror[lm.at(name.substr(0, name.size() - 2) + "_L")];
    } else {
      v = lm.at(name);
    }
    out.points.push_back({name, v});
  }
  out.lipLoop = lipLoop;
  out.eyelidLoopL = rim;
  for (int v : rim) out.eyelidLoopR.push_back(mirror[v]);
  return out;
}

// ---------------------------------------------------------------------------------------------

namespace {

std::string number(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

std::string intList(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + std::to_string(v[k]);
  return s + "]";
}

}  // namespace

void writeFaceLandmarks(const std::string& path, const FaceLandmarks& landmarks, const Points& V) {
  std::ostringstream s;
  s << "{\n  \"landmarks\": [\n";
  for (size_t k = 0; k < landmarks.points.size(); ++k) {
    const FaceLandmark& p = landmarks.points[k];
    if (p.vertex < 0 || p.vertex >= V.rows())
      throw Error(path + ": landmark " + p.name + " has vertex " + std::to_string(p.vertex) +
                  " outside the " + std::to_string(V.rows()) + " positions given");
    s << "    {\"name\": \"" << p.name << "\", \"vertex\": " << p.vertex << ", \"position\": ["
      << number(V(p.vertex, 0)) << ", " << number(V(p.vertex, 1)) << ", " << number(V(p.vertex, 2))
      << "]}" << (k + 1 < landmarks.points.size() ? ",\n" : "\n");
  }
  s << "  ],\n  \"lip_loop\": " << intList(landmarks.lipLoop)
    << ",\n  \"eyelid_loop_L\": " << intList(landmarks.eyelidLoopL)
    << ",\n  \"eyelid_loop_R\": " << intList(landmarks.eyelidLoopR) << "\n}\n";
  writeFileAtomically(path, s.str());
}

FaceLandmarks readFaceLandmarks(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the face landmarks file");
  FaceLandmarks out;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    std::map<std::string, int> byName;
    for (const auto& p : j.at("landmarks"))
      byName[p.at("name").get<std::string>()] = p.at("vertex").get<int>();
    for (const std::string& name : faceLandmarkNames()) {
      const auto it = byName.find(name);
      if (it == byName.end()) throw Error(path + ": no landmark called " + name);
      out.points.push_back({name, it->second});
    }
    out.lipLoop = j.at("lip_loop").get<std::vector<int>>();
    out.eyelidLoopL = j.at("eyelid_loop_L").get<std::vector<int>>();
    out.eyelidLoopR = j.at("eyelid_loop_R").get<std::vector<int>>();
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw Error(path + ": not a face landmarks file (" + what + ")");
  }
  return out;
}

}  // namespace panoman
