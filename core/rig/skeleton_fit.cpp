// computeTemplateSkeleton: the joints of the template from its own surface.
//
// Tools: Dijkstra geodesic distance on the edge graph; isolines of a per-vertex field (geodesic
// distance or a linear "plane" field), split into closed loops — cross-section rings; a ring's
// length-weighted centroid; lines fitted to ring centroids (limb axes). Each joint position p is
// found on the template, then turned into regressor weights: the least-norm affine weights over
// the vertices of the cross-section band through p that reproduce p exactly (minNormWeights).
//
// Lengths are in units of the body height H where they are not measured, so the construction
// is the same at any scale. Anthropometric constants:
//   - Drillis & Contini (1966) heights as fractions of H: hip joint (greater trochanter) 0.530,
//     knee 0.285, ankle 0.039;
//   - typical adult bone lengths (mm) of the fingers and thumb (proximal, middle, distal
//     phalanx; thumb metacarpal, proximal, distal) and ~4 mm of pulp beyond the distal phalanx,
//     used as ratios along each finger's measured length.

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/geometry/winding.h"
#include "core/rig/skeleton.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;
/// Sparse affine weights: (vertex, weight) pairs.
using Weights = std::map<int, double>;
constexpr double kInf = std::numeric_limits<double>::infinity();

Error fitError(const std::string& what) { return Error("computeTemplateSkeleton: " + what); }

// ------------------------------------------------------------------------------------------
// Mesh context: positions, topology, edge graph, mirror map, height.

struct Mesh {
  const Points& V;
  const Triangles& F;
  Topology topo;
  std::vector<int> adjStart, adjVertex;  // CSR vertex adjacency
  std::vector<double> adjLength;
  std::vector<int> mirror;
  double floorY = 0, H = 0;

  Mesh(const Points& V_, const Triangles& F_)
      : V(V_), F(F_), topo(F_, static_cast<int>(V_.rows()), "template") {
    topo.requireClosedConnected("template");
    mirror = mirrorMap(V);
    const int n = topo.numVertices();
    std::vector<int> degree(static_cast<size_t>(n) + 1, 0);
    const auto& E = topo.edges();
    for (int e = 0; e < topo.numEdges(); ++e) {
      ++degree[static_cast<size_t>(E(e, 0)) + 1];
      ++degree[static_cast<size_t>(E(e, 1)) + 1];
    }
    std::partial_sum(degree.begin(), degree.end(), degree.begin());
    adjStart = degree;
    adjVertex.resize(static_cast<size_t>(adjStart.back()));
    adjLength.resize(adjVertex.size());
    std::vector<int> fill(adjStart.begin(), adjStart.end() - 1);
    for (int e = 0; e < topo.numEdges(); ++e) {
      const int a = E(e, 0), b = E(e, 1);
      const double l = (V.row(a) - V.row(b)).norm();
      adjVertex[static_cast<size_t>(fill[static_cast<size_t>(a)])] = b;
      adjLength[static_cast<size_t>(fill[static_cast<size_t>(a)]++)] = l;
      adjVertex[static_cast<size_t>(fill[static_cast<size_t>(b)])] = a;
      adjLength[static_cast<size_t>(fill[static_cast<size_t>(b)]++)] = l;
    }
    floorY = V.col(1).minCoeff();
    H = V.col(1).maxCoeff() - floorY;
  }
  int n() const { return topo.numVertices(); }
  Vec3 p(int i) const { return V.row(i).transpose(); }
  /// Height above the floor as a fraction of H.
  double rel(double y) const { return (y - floorY) / H; }
  double atRel(double f) const { return floorY + f * H; }
  template <class Fn>
  void forNeighbors(int i, Fn&& fn) const {
    for (int k = adjStart[static_cast<size_t>(i)]; k < adjStart[static_cast<size_t>(i) + 1]; ++k)
      fn(adjVertex[static_cast<size_t>(k)], adjLength[static_cast<size_t>(k)]);
  }
};

/// Dijkstra distance along mesh edges from the source vertices (m).
std::vector<double> geodesic(const Mesh& m, const std::vector<int>& sources) {
  std::vector<double> d(static_cast<size_t>(m.n()), kInf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (const int s : sources) {
    d[static_cast<size_t>(s)] = 0;
    q.push({0.0, s});
  }
  while (!q.empty()) {
    // Not a structured binding: clang 14 (the fuzz build) cannot capture one in a lambda.
    const double dist = q.top().first;
    const int i = q.top().second;
    q.pop();
    if (dist > d[static_cast<size_t>(i)]) continue;
    m.forNeighbors(i, [&](int j, double l) {
      if (dist + l < d[static_cast<size_t>(j)]) {
        d[static_cast<size_t>(j)] = dist + l;
        q.push({dist + l, j});
      }
    });
  }
  return d;
}

/// Per-vertex linear field (v - origin) . normal: its isolines are plane sections.
std::vector<double> planeField(const Mesh& m, const Vec3& origin, const Vec3& normal) {
  std::vector<double> f(static_cast<size_t>(m.n()));
  for (int i = 0; i < m.n(); ++i) f[static_cast<size_t>(i)] = (m.p(i) - origin).dot(normal);
  return f;
}

/// Vertices where f is at least as large as at every vertex within `rings` edge steps (ties go
/// to the lower index).
std::vector<int> localMaxima(const Mesh& m, const std::vector<double>& f, int rings) {
  std::vector<int> out, stamp(static_cast<size_t>(m.n()), -1), frontier, next;
  for (int i = 0; i < m.n(); ++i) {
    bool isMax = true;
    frontier = {i};
    stamp[static_cast<size_t>(i)] = i;
    for (int r = 0; r < rings && isMax; ++r) {
      next.clear();
      for (const int a : frontier)
        m.forNeighbors(a, [&](int b, double) {
          if (stamp[static_cast<size_t>(b)] == i) return;
          stamp[static_cast<size_t>(b)] = i;
          const double fb = f[static_cast<size_t>(b)], fi = f[static_cast<size_t>(i)];
          if (fb > fi || (fb == fi && b < i)) isMax = false;
          next.push_back(b);
        });
      frontier.swap(next);
    }
    if (isMax) out.push_back(i);
  }
  return out;
}

// ------------------------------------------------------------------------------------------
// Isolines.

/// A point where an isoline crosses edge (a, b): (1 - t) V[a] + t V[b].
struct Crossing {
  int a = 0, b = 0;
  double t = 0;
  Vec3 x;
};

/// One closed isoline component: a cross-section ring.
struct Loop {
  std::vector<Crossing> crossings;
  std::vector<std::array<int, 2>> segments;  // pairs of indices into crossings
  double perimeter = 0;                      // m
  Vec3 centroid = Vec3::Zero();              // length-weighted centroid of the polyline
  Weights centroidWeights;                   // affine weights reproducing the centroid

  /// Both ends of every crossed edge, sorted.
  std::vector<int> vertices() const {
    std::vector<int> v;
    for (const auto& c : crossings) {
      v.push_back(c.a);
      v.push_back(c.b);
    }
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  }
  double distanceTo(const Vec3& p) const {
    double d = kInf;
    for (const auto& c : crossings) d = std::min(d, (c.x - p).norm());
    return d;
  }
};

/// The isoline {f = s} of a per-vertex field, linear on each triangle, as closed loops ordered by
/// their lowest crossed edge. A vertex with f == s counts as above the level.
std::vector<Loop> isolines(const Mesh& m, const std::vector<double>& f, double s) {
  const auto& E = m.topo.edges();
  const int nE = m.topo.numEdges();
  std::vector<int> crossingOf(static_cast<size_t>(nE), -1);
  std::vector<Crossing> all;
  for (int e = 0; e < nE; ++e) {
    const int a = E(e, 0), b = E(e, 1);
    const double fa = f[static_cast<size_t>(a)], fb = f[static_cast<size_t>(b)];
    if ((fa < s) == (fb < s)) continue;
    Crossing c;
    c.a = a;
    c.b = b;
    c.t = (s - fa) / (fb - fa);
    c.x = (1 - c.t) * m.p(a) + c.t * m.p(b);
    crossingOf[static_cast<size_t>(e)] = static_cast<int>(all.size());
    all.push_back(c);
  }
  if (all.empty()) return {};
  std::vector<int> parent(all.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) {
      parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      x = parent[static_cast<size_t>(x)];
    }
    return x;
  };
  std::vector<std::array<int, 2>> segs;
  const auto& FE = m.topo.faceEdges();
  for (int t = 0; t < m.topo.numFaces(); ++t) {
    int found[3], k = 0;
    for (int j = 0; j < 3; ++j) {
      const int c = crossingOf[static_cast<size_t>(FE(t, j))];
      if (c >= 0) found[k++] = c;
    }
    if (k != 2) continue;  // k is 0 or 2 on a triangle
    segs.push_back({found[0], found[1]});
    const int r0 = find(found[0]), r1 = find(found[1]);
    if (r0 != r1) parent[static_cast<size_t>(std::max(r0, r1))] = std::min(r0, r1);
  }
  // Roots are the lowest crossing index of their component, so loops come in edge order.
  std::map<int, int> loopOf;
  std::vector<Loop> loops;
  std::vector<int> localIndex(all.size(), -1);
  for (size_t c = 0; c < all.size(); ++c) {
    const int r = find(static_cast<int>(c));
    auto it = loopOf.find(r);
    if (it == loopOf.end()) {
      it = loopOf.emplace(r, static_cast<int>(loops.size())).first;
      loops.emplace_back();
    }
    Loop& L = loops[static_cast<size_t>(it->second)];
    localIndex[c] = static_cast<int>(L.crossings.size());
    L.crossings.push_back(all[c]);
  }
  for (const auto& sg : segs) {
    Loop& L = loops[static_cast<size_t>(loopOf[find(sg[0])])];
    L.segments.push_back(
        {localIndex[static_cast<size_t>(sg[0])], localIndex[static_cast<size_t>(sg[1])]});
  }
  for (Loop& L : loops) {
    std::vector<double> w(L.crossings.size(), 0.0);
    for (const auto& sg : L.segments) {
      const double l =
          (L.crossings[static_cast<size_t>(sg[0])].x - L.crossings[static_cast<size_t>(sg[1])].x)
              .norm();
      L.perimeter += l;
      w[static_cast<size_t>(sg[0])] += l / 2;
      w[static_cast<size_t>(sg[1])] += l / 2;
    }
    if (!(L.perimeter > 0)) std::fill(w.begin(), w.end(), 1.0);
    const double total = std::accumulate(w.begin(), w.end(), 0.0);
    for (size_t c = 0; c < L.crossings.size(); ++c) {
      const Crossing& x = L.crossings[c];
      const double wc = w[c] / total;
      L.centroid += wc * x.x;
      L.centroidWeights[x.a] += wc * (1 - x.t);
      L.centroidWeights[x.b] += wc * x.t;
    }
  }
  return loops;
}

/// The loop whose centroid is nearest to p (loops must not be empty).
const Loop& nearestLoop(const std::vector<Loop>& loops, const Vec3& p) {
  size_t best = 0;
  for (size_t k = 1; k < loops.size(); ++k)
    if ((loops[k].centroid - p).norm() < (loops[best].centroid - p).norm()) best = k;
  return loops[best];
}

/// Among planar loops (plane normal n through p), the nearest one that encloses p: an odd number
/// of its segments cross a ray from p in the plane. Throws if none encloses p.
const Loop& enclosingLoop(const std::vector<Loop>& loops, const Vec3& p, const Vec3& n,
                          const std::string& what) {
  const Vec3 u = n.unitOrthogonal(), w = n.cross(u).normalized();
  const Loop* best = nullptr;
  double bestDistance = kInf;
  for (const Loop& L : loops) {
    int crossings = 0;
    for (const auto& sg : L.segments) {
      const Vec3 a = L.crossings[static_cast<size_t>(sg[0])].x - p;
      const Vec3 b = L.crossings[static_cast<size_t>(sg[1])].x - p;
      const double ua = a.dot(u), wa = a.dot(w), ub = b.dot(u), wb = b.dot(w);
      if ((wa > 0) == (wb > 0)) continue;
      const double uc = ua + (0 - wa) * (ub - ua) / (wb - wa);
      if (uc > 0) ++crossings;
    }
    if (crossings % 2 == 1 && L.distanceTo(p) < bestDistance) {
      bestDistance = L.distanceTo(p);
      best = &L;
    }
  }
  if (best == nullptr) throw fitError("no cross-section encloses the " + what);
  return *best;
}

/// Crossings of a loop's polyline with the plane x = x0, as points.
std::vector<Vec3> crossingsAtX(const Loop& L, double x0) {
  std::vector<Vec3> out;
  for (const auto& sg : L.segments) {
    const Vec3& a = L.crossings[static_cast<size_t>(sg[0])].x;
    const Vec3& b = L.crossings[static_cast<size_t>(sg[1])].x;
    if ((a.x() < x0) == (b.x() < x0)) continue;
    const double t = (x0 - a.x()) / (b.x() - a.x());
    out.push_back(a + t * (b - a));
  }
  return out;
}

// ------------------------------------------------------------------------------------------
// Weights.

/// Vertices of the band |f - s| <= h around a loop, within `radius` of `center`: flood fill from
/// both ends of the loop's crossed edges through band vertices.
std::vector<int> bandSupport(const Mesh& m, const std::vector<double>& f, double s, const Loop& L,
                             double h, const Vec3& center, double radius) {
  std::vector<char> in(static_cast<size_t>(m.n()), 0);
  std::vector<int> queue;
  for (const int v : L.vertices())
    if ((m.p(v) - center).norm() <= radius) {
      in[static_cast<size_t>(v)] = 1;
      queue.push_back(v);
    }
  for (size_t k = 0; k < queue.size(); ++k)
    m.forNeighbors(queue[k], [&](int b, double) {
      if (in[static_cast<size_t>(b)] || std::abs(f[static_cast<size_t>(b)] - s) > h ||
          (m.p(b) - center).norm() > radius)
        return;
      in[static_cast<size_t>(b)] = 1;
      queue.push_back(b);
    });
  std::sort(queue.begin(), queue.end());
  return queue;
}

/// The least-norm affine weights over `support` that reproduce p: minimise sum w_i^2 subject to
/// sum w_i = 1 and sum w_i v_i = p. With mean m and scatter C = sum (v_i - m)(v_i - m)^T,
/// w_i = 1/n + (v_i - m)^T C^{-1} (p - m). Throws if the support is too flat to place p.
Weights minNormWeights(const Mesh& m, const std::vector<int>& support, const Vec3& p,
                       const std::string& joint) {
  if (support.size() < 4) throw fitError(joint + ": too few vertices around the joint");
  Vec3 mean = Vec3::Zero();
  for (const int v : support) mean += m.p(v);
  mean /= static_cast<double>(support.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const int v : support) C += (m.p(v) - mean) * (m.p(v) - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  if (!(eig.eigenvalues()[0] > 1e-10 * eig.eigenvalues()[2]))
    throw fitError(joint + ": the vertices around the joint are flat");
  const Vec3 mu = eig.eigenvectors() * (eig.eigenvalues().cwiseInverse().asDiagonal() *
                                        (eig.eigenvectors().transpose() * (p - mean)));
  Weights w;
  const double base = 1.0 / static_cast<double>(support.size());
  for (const int v : support) w[v] = base + (m.p(v) - mean).dot(mu);
  return w;
}

Vec3 apply(const Mesh& m, const Weights& w) {
  Vec3 p = Vec3::Zero();
  for (const auto& [v, x] : w) p += x * m.p(v);
  return p;
}

Weights mirrored(const Mesh& m, const Weights& w) {
  Weights out;
  for (const auto& [v, x] : w) out[m.mirror[static_cast<size_t>(v)]] += x;
  return out;
}

Weights symmetrized(const Mesh& m, const Weights& w) {
  Weights out;
  for (const auto& [v, x] : w) {
    out[v] += 0.5 * x;
    out[m.mirror[static_cast<size_t>(v)]] += 0.5 * x;
  }
  return out;
}

// ------------------------------------------------------------------------------------------
// Lines and spheres.

struct Line {
  Vec3 point, dir;  // dir is a unit vector
  double at(const Vec3& x) const { return (x - point).dot(dir); }
  Vec3 point_at(double t) const { return point + t * dir; }
  double distance(const Vec3& x) const { return (x - point_at(at(x))).norm(); }
};

/// Principal line through points; dir oriented from the first point towards the last.
Line fitLine(const std::vector<Vec3>& pts) {
  Vec3 mean = Vec3::Zero();
  for (const auto& x : pts) mean += x;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& x : pts) C += (x - mean) * (x - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  Vec3 dir = eig.eigenvectors().col(2);
  if ((pts.back() - pts.front()).dot(dir) < 0) dir = -dir;
  return {mean, dir};
}

/// Midpoint of the shortest segment between two lines.
Vec3 closestApproach(const Line& a, const Line& b) {
  const Vec3 r = a.point - b.point;
  const double c = a.dir.dot(b.dir), d = a.dir.dot(r), e = b.dir.dot(r);
  const double den = 1 - c * c;
  if (den < 1e-12) return 0.5 * (a.point + b.point);
  const double s = (c * e - d) / den, t = (e - c * d) / den;
  return 0.5 * (a.point_at(s) + b.point_at(t));
}

/// Least-squares sphere (algebraic fit: |x|^2 = 2 c.x + k), refined by Gauss-Newton on the
/// geometric distances.
std::pair<Vec3, double> fitSphere(const Mesh& m, const std::vector<int>& vs) {
  Eigen::MatrixXd A(static_cast<Eigen::Index>(vs.size()), 4);
  Eigen::VectorXd b(static_cast<Eigen::Index>(vs.size()));
  for (size_t i = 0; i < vs.size(); ++i) {
    const Vec3 x = m.p(vs[i]);
    A.row(static_cast<Eigen::Index>(i)) << 2 * x.x(), 2 * x.y(), 2 * x.z(), 1;
    b[static_cast<Eigen::Index>(i)] = x.squaredNorm();
  }
  const Eigen::Vector4d s = A.colPivHouseholderQr().solve(b);
  Vec3 c = s.head<3>();
  double r = std::sqrt(s[3] + c.squaredNorm());
  for (int it = 0; it < 20; ++it) {
    Eigen::MatrixXd J(static_cast<Eigen::Index>(vs.size()), 4);
    Eigen::VectorXd res(static_cast<Eigen::Index>(vs.size()));
    for (size_t i = 0; i < vs.size(); ++i) {
      const Vec3 d = m.p(vs[i]) - c;
      const double l = d.norm();
      res[static_cast<Eigen::Index>(i)] = l - r;
      J.row(static_cast<Eigen::Index>(i)) << -d.transpose() / l, -1;
    }
    const Eigen::Vector4d step = J.colPivHouseholderQr().solve(-res);
    c += step.head<3>();
    r += step[3];
    if (step.norm() < 1e-12) break;
  }
  return {c, r};
}

// ------------------------------------------------------------------------------------------
// Rings traced along a limb.

/// One tracked ring per level of a field: at each level the loop nearest to the previous ring.
struct Track {
  std::vector<double> levels;
  std::vector<Loop> rings;
};

Track trackRings(const Mesh& m, const std::vector<double>& f, double s0, double s1, double step,
                 Vec3 start) {
  Track tr;
  for (int k = 0;; ++k) {
    const double s = s0 + k * step;
    if (s > s1 + 1e-12) break;
    const std::vector<Loop> loops = isolines(m, f, s);
    if (loops.empty()) break;
    const Loop& L = nearestLoop(loops, start);
    start = L.centroid;
    tr.levels.push_back(s);
    tr.rings.push_back(L);
  }
  return tr;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// ------------------------------------------------------------------------------------------
// The construction.

/// Typical adult bone lengths (mm): phalanges proximal, middle, distal (thumb: metacarpal,
/// proximal, distal), and soft tissue beyond the distal phalanx.
struct DigitBones {
  double a, b, c;
};
constexpr double kPulp = 4.0;
constexpr DigitBones kThumb{46.2, 31.6, 21.7};
constexpr DigitBones kFingers[4] = {
    {39.8, 22.4, 15.8},  // index
    {44.6, 26.3, 17.4},  // middle
    {41.4, 25.7, 17.3},  // ring
    {32.7, 18.1, 15.6},  // pinky
};
/// The MCP joint lies this fraction of the tip-to-web length beyond the web, inside the palm.
constexpr double kMcpBeyondWeb = 0.2;

struct Finger {
  int tip = -1;
  std::vector<double> field;
  Track track;
  size_t clean = 0;  // last level whose ring is still a section of the finger alone
  Line axis;
  double tTip = 0, length = 0;  // axial coordinate of the tip, tip-to-web length (m)
  Vec3 mcp = Vec3::Zero();
  /// Axial coordinate of a point `fromTip` metres from the tip towards the palm.
  double axial(double fromTip) const { return tTip + fromTip; }
};

class Fitter {
 public:
  explicit Fitter(const Mesh& mesh) : m(mesh) {}

  Skeleton run();

 private:
  const Mesh& m;
  std::map<std::string, Vec3> position;  // joint positions found on the template
  std::map<std::string, Weights> weights;

  void place(const std::string& name, const Vec3& p, const std::vector<int>& support) {
    Weights w = minNormWeights(m, support, p, name);
    position[name] = p;
    weights[name] = std::move(w);
  }
  /// A joint at p on a plane section with normal n: band of the enclosing loop.
  void placeOnPlane(const std::string& name, const Vec3& p, const Vec3& n, double h,
                    double radius) {
    const std::vector<double> f = planeField(m, p, n);
    const std::vector<Loop> loops = isolines(m, f, 0.0);
    const Loop& L = enclosingLoop(loops, p, n, name);
    place(name, p, bandSupport(m, f, 0.0, L, h, p, radius));
  }

  void placeOnFinger(const Finger& fg, double t, const std::string& name);

  // Shared landmarks.
  std::vector<double> dHead;
  std::vector<int> handTips, toeTips;
  int eyeDeep = -1;
  Finger fingers[5];  // thumb, index, middle, ring, pinky
  Line forearm, upperArm;
  Loop elbowRing;
  double yNotch = 0, yNeck = 0, yHip = 0;

  void extremities();
  void analyseFinger(Finger& fg);
  void hand();
  void arm();
  void fingerJoints();
  void trunk();
  void shoulder();
  void head();
  void eyes();
  void leg();
  const Loop& torsoLoop(double y, const std::vector<Loop>& loops) const;
};

void Fitter::extremities() {
  int top = -1;
  for (int i = 0; i < m.n(); ++i)
    if (m.mirror[static_cast<size_t>(i)] == i && (top < 0 || m.V(i, 1) > m.V(top, 1))) top = i;
  if (top < 0) throw fitError("the template has no vertex on the plane x = 0");
  dHead = geodesic(m, {top});
  for (const int i : localMaxima(m, dHead, 3)) {
    if (!(m.V(i, 0) > 0) || m.mirror[static_cast<size_t>(i)] == i) continue;
    const double r = m.rel(m.V(i, 1));
    if (r > 0.3 && r < 0.75) handTips.push_back(i);
    if (r < 0.1) toeTips.push_back(i);
    if (r > 0.85) {
      if (eyeDeep >= 0) throw fitError("more than one eye socket found on the left of the head");
      eyeDeep = i;
    }
  }
  if (handTips.size() != 5)
    throw fitError("found " + std::to_string(handTips.size()) +
                   " fingertips on the left hand (geodesic extremities from the top of the head), "
                   "expected 5");
  if (toeTips.empty()) throw fitError("found no toe tips on the left foot");
  if (eyeDeep < 0) throw fitError("found no eye socket on the left of the head");
}

void Fitter::analyseFinger(Finger& fg) {
  fg.field = geodesic(m, {fg.tip});
  const double step = 0.001 * m.H;
  fg.track = trackRings(m, fg.field, step, 0.09 * m.H, step, m.p(fg.tip));
  const auto& rings = fg.track.rings;
  const auto& lv = fg.track.levels;
  // The web: the first level where the ring grows well beyond the finger's own sections.
  size_t web = 0;
  for (size_t k = 0; k < rings.size() && web == 0; ++k) {
    if (lv[k] < 0.012 * m.H) continue;
    std::vector<double> before;
    for (size_t j = 0; j < k; ++j)
      if (lv[j] >= 0.006 * m.H) before.push_back(rings[j].perimeter);
    if (rings[k].perimeter > 1.25 * median(before)) web = k;
  }
  if (web < 2) throw fitError("a finger of the left hand does not end in a web");
  fg.clean = web - 1;
  std::vector<Vec3> centres;
  for (size_t k = 0; k <= fg.clean; ++k)
    if (lv[k] >= 0.3 * lv[fg.clean]) centres.push_back(rings[k].centroid);
  fg.axis = fitLine(centres);
  fg.tTip = fg.axis.at(m.p(fg.tip));
  fg.length = fg.axis.at(rings[fg.clean].centroid) - fg.tTip;
  fg.mcp = fg.axis.point_at(fg.axial((1 + kMcpBeyondWeb) * fg.length));
}

void Fitter::hand() {
  Finger all[5];
  for (int k = 0; k < 5; ++k) {
    all[k].tip = handTips[static_cast<size_t>(k)];
    analyseFinger(all[k]);
  }
  // The thumb ends nearest to the body (geodesically from the head); the other fingers follow
  // in order of their knuckles' distance from the thumb's.
  int thumb = 0;
  for (int k = 1; k < 5; ++k)
    if (dHead[static_cast<size_t>(all[k].tip)] < dHead[static_cast<size_t>(all[thumb].tip)])
      thumb = k;
  std::vector<int> order;
  for (int k = 0; k < 5; ++k)
    if (k != thumb) order.push_back(k);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return (all[a].mcp - all[thumb].mcp).norm() < (all[b].mcp - all[thumb].mcp).norm();
  });
  fingers[0] = std::move(all[thumb]);
  for (int k = 0; k < 4; ++k) fingers[k + 1] = std::move(all[order[static_cast<size_t>(k)]]);
}

/// A joint at the centroid of the finger's ring at axial coordinate t (the level interpolated
/// between two traced rings), for IP / PIP / DIP.
void Fitter::placeOnFinger(const Finger& fg, double t, const std::string& name) {
  const auto& rings = fg.track.rings;
  const auto& lv = fg.track.levels;
  for (size_t k = 0; k + 1 <= fg.clean; ++k) {
    const double t0 = fg.axis.at(rings[k].centroid), t1 = fg.axis.at(rings[k + 1].centroid);
    if (!(t >= t0 && t <= t1)) continue;
    const double a = (t - t0) / (t1 - t0);
    const double s = lv[k] + a * (lv[k + 1] - lv[k]);
    const Vec3 guess = (1 - a) * rings[k].centroid + a * rings[k + 1].centroid;
    const std::vector<Loop> loops = isolines(m, fg.field, s);
    const Loop& L = nearestLoop(loops, guess);
    const std::vector<int> support =
        bandSupport(m, fg.field, s, L, 0.002 * m.H, L.centroid, 0.02 * m.H);
    place(name, L.centroid, support);
    return;
  }
  throw fitError(name + ": the joint falls outside the finger's clean rings");
}

void Fitter::arm() {
  const Finger& mid = fingers[2];
  const std::vector<double> f = geodesic(m, {mid.tip});
  const double step = 0.003 * m.H;
  const double s0 = mid.track.levels[mid.clean];
  const Track tr = trackRings(m, f, s0, s0 + 0.5 * m.H, step, mid.track.rings[mid.clean].centroid);
  const auto& lv = tr.levels;
  const auto& rings = tr.rings;
  // The top of the arm: the ring grows fast once it spills from the arm onto the torso.
  const size_t back = static_cast<size_t>(std::lround(0.03 * m.H / step));
  size_t top = 0;
  for (size_t k = back; k < rings.size() && top == 0; ++k)
    if (lv[k] >= s0 + 0.15 * m.H && rings[k].perimeter > 1.3 * rings[k - back].perimeter) top = k;
  if (top == 0) throw fitError("the left arm has no armpit (its rings never reach the torso)");
  // The wrist: the narrowest ring between the hand and the armpit.
  size_t wrist = 0;
  double narrowest = kInf;
  for (size_t k = 0; k < top; ++k)
    if (lv[k] >= s0 + 0.02 * m.H && rings[k].perimeter < narrowest) {
      narrowest = rings[k].perimeter;
      wrist = k;
    }
  // Forearm and upper arm: two lines through the ring centroids, split where they fit best.
  std::vector<Vec3> c;
  for (size_t k = wrist; k < top; ++k)
    if (lv[k] >= lv[wrist] + 0.02 * m.H && lv[k] <= lv[top] - 0.025 * m.H)
      c.push_back(rings[k].centroid);
  if (c.size() < 12) throw fitError("the left arm is too short to find the elbow");
  double bestCost = kInf;
  size_t split = 0;
  for (size_t b = 5; b + 5 <= c.size(); ++b) {
    const std::vector<Vec3> lo(c.begin(), c.begin() + static_cast<long>(b)),
        hi(c.begin() + static_cast<long>(b), c.end());
    const Line l0 = fitLine(lo), l1 = fitLine(hi);
    double cost = 0;
    for (const auto& x : lo) cost += std::pow(l0.distance(x), 2);
    for (const auto& x : hi) cost += std::pow(l1.distance(x), 2);
    if (cost < bestCost) {
      bestCost = cost;
      split = b;
    }
  }
  forearm = fitLine(std::vector<Vec3>(c.begin(), c.begin() + static_cast<long>(split)));
  upperArm = fitLine(std::vector<Vec3>(c.begin() + static_cast<long>(split), c.end()));
  const Vec3 elbow = closestApproach(forearm, upperArm);
  // Elbow: the bend of the axis; its band is the ring whose centroid is nearest.
  size_t ek = 0;
  for (size_t k = 0; k < rings.size(); ++k)
    if ((rings[k].centroid - elbow).norm() < (rings[ek].centroid - elbow).norm()) ek = k;
  elbowRing = rings[ek];
  place("elbow_l", elbow, bandSupport(m, f, lv[ek], rings[ek], 0.006 * m.H, elbow, 0.06 * m.H));
  // Wrist: ~1 cm (0.006 H) distal of the narrowest section, on the forearm axis.
  const Vec3 wristPoint = rings[wrist].centroid - 0.006 * m.H * forearm.dir;
  place("wrist_l", wristPoint,
        bandSupport(m, f, lv[wrist], rings[wrist], 0.008 * m.H, wristPoint, 0.05 * m.H));
}

const Loop& Fitter::torsoLoop(double y, const std::vector<Loop>& loops) const {
  const Loop* best = nullptr;
  for (const Loop& L : loops) {
    if (crossingsAtX(L, 0.0).size() < 2) continue;
    if (best == nullptr || L.perimeter > best->perimeter) best = &L;
  }
  if (best == nullptr)
    throw fitError("no horizontal section of the trunk at height " + std::to_string(y));
  return *best;
}

void Fitter::trunk() {
  const std::vector<double> fy = planeField(m, Vec3::Zero(), Vec3::UnitY());
  auto frontBack = [&](double y) {
    const auto xs = crossingsAtX(torsoLoop(y, isolines(m, fy, y)), 0.0);
    double front = -kInf, back = kInf;
    for (const auto& x : xs) {
      front = std::max(front, x.z());
      back = std::min(back, x.z());
    }
    return std::pair{front, back};
  };
  // The jugular notch: the most posterior point of the front midline between chest and chin.
  double bestZ = kInf;
  for (int k = 0; k <= 50; ++k) {
    const double y = m.atRel(0.78 + 0.002 * k);
    const double z = frontBack(y).first;
    if (z < bestZ) {
      bestZ = z;
      yNotch = y;
    }
  }
  yNeck = yNotch + 0.012 * m.H;
  yHip = m.atRel(0.530);
  auto midline = [&](const std::string& name, double y, double depth, double radius) {
    const auto [front, back] = frontBack(y);
    const Vec3 p(0, y, back + depth * (front - back));
    const std::vector<Loop> loops = isolines(m, fy, y);
    place(name, p, bandSupport(m, fy, y, torsoLoop(y, loops), 0.006 * m.H, p, radius));
  };
  const double span = yNeck - yHip;
  midline("pelvis", yHip + 0.10 * span, 0.40, 0.09 * m.H);
  midline("spine1", yHip + 0.28 * span, 0.40, 0.09 * m.H);
  midline("spine2", yHip + 0.50 * span, 0.40, 0.09 * m.H);
  midline("spine3", yHip + 0.72 * span, 0.40, 0.09 * m.H);
  midline("neck", yNeck, 0.45, 0.06 * m.H);
  // Sternoclavicular joint: at the notch, 0.015 H from the midline, 0.009 H behind the skin.
  const double xSc = 0.015 * m.H;
  const std::vector<Loop> loops = isolines(m, fy, yNotch);
  double skin = -kInf;
  for (const auto& x : crossingsAtX(torsoLoop(yNotch, loops), xSc)) skin = std::max(skin, x.z());
  const Vec3 sc(xSc, yNotch, skin - 0.009 * m.H);
  place("clavicle_l", sc,
        bandSupport(m, fy, yNotch, enclosingLoop(loops, sc, Vec3::UnitY(), "clavicle_l"),
                    0.006 * m.H, sc, 0.06 * m.H));
}

void Fitter::shoulder() {
  // The acromion: the point of the shoulder outline (seen from the front) farthest above the
  // chord from the side of the neck to the top of the elbow.
  const std::vector<double> fy = planeField(m, Vec3::Zero(), Vec3::UnitY());
  double neckSide = -kInf;
  const std::vector<Loop> neckLoops = isolines(m, fy, yNeck);
  for (const auto& c : torsoLoop(yNeck, neckLoops).crossings)
    neckSide = std::max(neckSide, c.x.x());
  const Eigen::Vector2d N(neckSide, yNeck);
  Eigen::Vector2d E(0, -kInf);
  for (const auto& c : elbowRing.crossings)
    if (c.x.y() > E.y()) E = {c.x.x(), c.x.y()};
  const Eigen::Vector2d chord = (E - N).normalized();
  Eigen::Vector2d up(-chord.y(), chord.x());
  if (up.y() < 0) up = -up;
  int acromion = -1;
  double best = -kInf;
  for (int i = 0; i < m.n(); ++i) {
    const double x = m.V(i, 0), y = m.V(i, 1);
    if (!(x > N.x() && x < E.x() && y < yNeck)) continue;
    const double d = (Eigen::Vector2d(x, y) - N).dot(up);
    if (d > best) {
      best = d;
      acromion = i;
    }
  }
  if (acromion < 0) throw fitError("found no shoulder outline between the neck and the elbow");
  const Vec3 acromionPoint = m.p(acromion);
  // The glenohumeral centre: the point of the upper-arm axis nearest to the acromion.
  const Vec3 gh = upperArm.point_at(upperArm.at(acromionPoint));
  placeOnPlane("shoulder_l", gh, upperArm.dir, 0.006 * m.H, 0.05 * m.H);
}

void Fitter::head() {
  // The ear's tip: the most lateral vertex above the neck.
  const double yHead = yNeck + 0.03 * m.H;
  int tip = -1;
  for (int i = 0; i < m.n(); ++i)
    if (m.V(i, 1) > yHead && (tip < 0 || m.V(i, 0) > m.V(tip, 0))) tip = i;
  const Vec3 tipPoint = m.p(tip);
  const std::vector<double> fx = planeField(m, Vec3::Zero(), Vec3::UnitX());
  // Sections x = c from just inside the ear's tip to 0.02 H further in; the ear's root is the
  // last section before the largest jump in the sections' length, where they merge with the
  // side of the head.
  std::vector<double> total;
  std::vector<Loop> largest;
  for (int k = 1; k <= 20; ++k) {
    const double c = tipPoint.x() - k * 0.001 * m.H;
    double sum = 0;
    const Loop* big = nullptr;
    const std::vector<Loop> loops = isolines(m, fx, c);
    for (const Loop& L : loops) {
      bool inHead = true;
      for (const auto& x : L.crossings) inHead = inHead && x.x.y() > yHead;
      if (!inHead || L.distanceTo(tipPoint) > 0.03 * m.H) continue;
      sum += L.perimeter;
      if (big == nullptr || L.perimeter > big->perimeter) big = &L;
    }
    if (big == nullptr) break;  // the section reaches below the head: far past the ear
    total.push_back(sum);
    largest.push_back(*big);
  }
  if (total.size() < 3) throw fitError("found no ear on the left of the head");
  size_t jump = 1;
  for (size_t k = 1; k < total.size(); ++k)
    if (total[k] - total[k - 1] > total[jump] - total[jump - 1]) jump = k;
  const Loop root = largest[jump - 1];
  double front = -kInf;
  for (const auto& x : root.crossings) front = std::max(front, x.x.z());
  const Vec3 ear = root.centroid;
  // Jaw: the midpoint of the two temporomandibular hinges (condyles), each 0.007 H in front of
  // the ear's front root, 0.003 H below the root's centre and 0.010 H inside the root's plane.
  // Head: the atlanto-occipital joint, 0.012 H below the midpoint of the two ear roots.
  const Vec3 hingeLeft(ear.x() - 0.010 * m.H, ear.y() - 0.003 * m.H, front + 0.007 * m.H);
  const Vec3 hingeRight(-hingeLeft.x(), hingeLeft.y(), hingeLeft.z());
  const Vec3 jaw = 0.5 * (hingeLeft + hingeRight);
  const Vec3 headJoint(0, ear.y() - 0.012 * m.H, ear.z());
  placeOnPlane("jaw", jaw, Vec3::UnitY(), 0.004 * m.H, kInf);
  placeOnPlane("head", headJoint, Vec3::UnitY(), 0.004 * m.H, kInf);
}

void Fitter::eyes() {
  // The socket: geodesic rings from its deepest point grow over the sphere, shrink towards the
  // eyelid slit (the rim: the narrowest ring) and grow again over the eyelids.
  const std::vector<double> f = geodesic(m, {eyeDeep});
  const double step = 0.0005 * m.H;
  const Track tr = trackRings(m, f, step, 0.04 * m.H, step, m.p(eyeDeep));
  // The first widest ring (the socket's equator), then the first narrowest after it (the rim):
  // each is confirmed once the perimeter has moved 10% away from it.
  const auto& rings = tr.rings;
  size_t widest = 0, rim = 0;
  bool shrinking = false, found = false;
  for (size_t k = 0; k < rings.size() && !found; ++k) {
    if (!shrinking) {
      if (rings[k].perimeter > rings[widest].perimeter) widest = k;
      if (rings[k].perimeter < 0.9 * rings[widest].perimeter) {
        shrinking = true;
        rim = k;
      }
    } else {
      if (rings[k].perimeter < rings[rim].perimeter) rim = k;
      if (rings[k].perimeter > 1.1 * rings[rim].perimeter) found = true;
    }
  }
  if (!found) throw fitError("the left eye socket has no eyelid rim");
  std::vector<int> socket;
  for (int i = 0; i < m.n(); ++i)
    if (f[static_cast<size_t>(i)] < 0.85 * tr.levels[rim]) socket.push_back(i);
  const Vec3 centre = fitSphere(m, socket).first;
  place("eye_l", centre, socket);
}

void Fitter::leg() {
  const std::vector<double> fy = planeField(m, Vec3::Zero(), Vec3::UnitY());
  Vec3 start = Vec3::Zero();
  for (const int t : toeTips) start += m.p(t);
  start /= static_cast<double>(toeTips.size());
  const double step = 0.005 * m.H;
  Track tr;
  double yCrotch = 0;
  for (int k = 0;; ++k) {
    const double y = m.atRel(0.01) + k * step;
    if (y > m.atRel(0.6)) throw fitError("the legs do not meet at a crotch");
    std::vector<Loop> loops = isolines(m, fy, y);
    std::erase_if(loops, [](const Loop& L) { return !(L.centroid.x() > 0); });
    if (loops.empty()) throw fitError("lost the left leg's sections");
    const Loop& L = nearestLoop(loops, start);
    if (!crossingsAtX(L, 0.0).empty()) {
      yCrotch = y;
      break;
    }
    start = L.centroid;
    tr.levels.push_back(y);
    tr.rings.push_back(L);
  }
  // Ankle region: the narrowest section between 0.03 H and 0.15 H above the floor.
  size_t narrow = tr.rings.size();
  for (size_t k = 0; k < tr.rings.size(); ++k)
    if (tr.levels[k] >= m.atRel(0.03) && tr.levels[k] <= m.atRel(0.15) &&
        (narrow == tr.rings.size() || tr.rings[k].perimeter < tr.rings[narrow].perimeter))
      narrow = k;
  if (narrow == tr.rings.size() || yCrotch < m.atRel(0.4))
    throw fitError("the left leg is too short");
  // The knee shows no clear narrowing or bend on this surface (its sections are nearly equal from
  // 0.26 H to 0.29 H, and the axis only steps forward between the shank's and the thigh's
  // lines), so it sits at the Drillis-Contini knee height, at the centroid of that section.
  const double yKnee = m.atRel(0.285);
  size_t below = 0;
  while (below + 1 < tr.levels.size() && tr.levels[below + 1] <= yKnee) ++below;
  const std::vector<Loop> kneeLoops = isolines(m, fy, yKnee);
  const Loop& kneeRing = nearestLoop(kneeLoops, tr.rings[below].centroid);
  const Vec3 cKnee = kneeRing.centroid, cNarrow = tr.rings[narrow].centroid;
  place("knee_l", cKnee, bandSupport(m, fy, yKnee, kneeRing, 0.006 * m.H, cKnee, kInf));
  // The ankle joint at the Drillis-Contini height, on the line from the knee through the
  // narrowest section.
  const double yAnkle = m.atRel(0.039);
  const Vec3 ankle =
      cNarrow + (cNarrow - cKnee) * (yAnkle - cNarrow.y()) / (cNarrow.y() - cKnee.y());
  placeOnPlane("ankle_l", ankle, Vec3::UnitY(), 0.006 * m.H, 0.06 * m.H);
  // Hip: the thigh's axis, extrapolated up to the Drillis-Contini hip height.
  std::vector<Vec3> thigh;
  for (size_t k = 0; k < tr.rings.size(); ++k)
    if (tr.levels[k] >= yKnee + 0.05 * m.H && tr.levels[k] <= yCrotch - 0.01 * m.H)
      thigh.push_back(tr.rings[k].centroid);
  if (thigh.size() < 4) throw fitError("the left thigh is too short");
  const Line thighAxis = fitLine(thigh);
  const Vec3 hip = thighAxis.point_at((yHip - thighAxis.point.y()) / thighAxis.dir.y());
  placeOnPlane("hip_l", hip, Vec3::UnitY(), 0.006 * m.H, 0.07 * m.H);
  // Toes: the section of the foot across the ball (MTP line), 0.70 of the foot's length from
  // the heel; the joint is its centroid.
  int heel = -1, toe = -1;
  for (int i = 0; i < m.n(); ++i) {
    if (!(m.V(i, 0) > 0) || m.V(i, 1) >= tr.levels[narrow]) continue;
    if (heel < 0 || m.V(i, 2) < m.V(heel, 2)) heel = i;
    if (toe < 0 || m.V(i, 2) > m.V(toe, 2)) toe = i;
  }
  Vec3 axis = m.p(toe) - m.p(heel);
  axis.y() = 0;
  const double footLength = axis.norm();
  axis /= footLength;
  Vec3 ball = m.p(heel) + 0.70 * footLength * axis;
  ball.y() = m.atRel(0.01);
  const std::vector<double> ff = planeField(m, ball, axis);
  const std::vector<Loop> loops = isolines(m, ff, 0.0);
  const Loop& L = enclosingLoop(loops, ball, axis, "ball of the left foot");
  place("toes_l", L.centroid, bandSupport(m, ff, 0.0, L, 0.004 * m.H, L.centroid, 0.06 * m.H));
}

void Fitter::fingerJoints() {
  const double h = 0.003 * m.H, radius = 0.015 * m.H;
  // Thumb: MCP beyond the web, IP on the thumb's rings, CMC one metacarpal length from the MCP
  // towards the wrist.
  const Finger& t = fingers[0];
  const double thumbLength = (1 + kMcpBeyondWeb) * t.length;  // MCP to tip
  const double thumbChain = kThumb.b + kThumb.c + kPulp;
  placeOnPlane("thumb2_l", t.mcp, t.axis.dir, h, radius);
  placeOnFinger(t, t.axial(thumbLength * (kThumb.c + kPulp) / thumbChain), "thumb3_l");
  const Vec3 toWrist = (position.at("wrist_l") - t.mcp).normalized();
  const Vec3 cmc = t.mcp + thumbLength * kThumb.a / thumbChain * toWrist;
  placeOnPlane("thumb1_l", cmc, toWrist, 0.004 * m.H, 0.025 * m.H);
  // Fingers: MCP beyond the web, PIP and DIP on the finger's rings at the bone-length ratios.
  const char* names[4] = {"index", "middle", "ring", "pinky"};
  for (int k = 0; k < 4; ++k) {
    const Finger& fg = fingers[k + 1];
    const DigitBones& b = kFingers[k];
    const double length = (1 + kMcpBeyondWeb) * fg.length;
    const double chain = b.a + b.b + b.c + kPulp;
    const std::string base = names[k];
    placeOnPlane(base + "1_l", fg.mcp, fg.axis.dir, h, radius);
    placeOnFinger(fg, fg.axial(length * (b.b + b.c + kPulp) / chain), base + "2_l");
    placeOnFinger(fg, fg.axial(length * (b.c + kPulp) / chain), base + "3_l");
  }
}

Skeleton Fitter::run() {
  extremities();
  hand();
  arm();
  fingerJoints();
  trunk();
  shoulder();
  head();
  eyes();
  leg();

  Skeleton s;
  std::vector<Eigen::Triplet<double>> triplets;
  for (int j = 0; j < kTemplateJointCount; ++j) {
    const std::string name = kTemplateJointNames[j];
    const bool right = name.ends_with("_r"), left = name.ends_with("_l");
    const std::string source = right ? name.substr(0, name.size() - 2) + "_l" : name;
    const auto it = weights.find(source);
    if (it == weights.end()) throw fitError("joint " + source + " was not placed");
    const Weights w = right  ? mirrored(m, it->second)
                      : left ? it->second
                             : symmetrized(m, it->second);
    Vec3 expected = position.at(source);
    if (right) expected.x() = -expected.x();
    const Vec3 p = apply(m, w);
    if ((p - expected).norm() > 1e-9)
      throw fitError(name + ": the weights do not reproduce the joint");
    if (!name.starts_with("eye_") && !(windingNumber(m.V, m.F, p) > 0.5))
      throw fitError(name + " lies outside the surface");
    for (const auto& [v, x] : w) triplets.emplace_back(j, v, x);
    s.names.push_back(name);
    s.parents.push_back(kTemplateJointParents[j]);
  }
  s.regressor.resize(kTemplateJointCount, m.n());
  s.regressor.setFromTriplets(triplets.begin(), triplets.end());
  s.regressor.makeCompressed();
  validateSkeleton(s, m.n(), "computeTemplateSkeleton");
  return s;
}

}  // namespace

Skeleton computeTemplateSkeleton(const Points& V, const Triangles& F) {
  const Mesh mesh(V, F);
  return Fitter(mesh).run();
}

}  // namespace panoman
