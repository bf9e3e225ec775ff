#include "core/rig/face_rig.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <unordered_map>

#include "core/base/error.h"
#include "core/geometry/topology.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

Vec3 at(const Points& V, int i) { return V.row(i).transpose(); }

double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// ---------------------------------------------------------------------------------------------
// Expression names.

const std::vector<std::string> kExpressionNames = {"jaw_open",
                                                   "jaw_left",
                                                   "jaw_right",
                                                   "jaw_forward",
                                                   "smile_L",
                                                   "smile_R",
                                                   "frown_L",
                                                   "frown_R",
                                                   "lip_stretch_L",
                                                   "lip_stretch_R",
                                                   "dimple_L",
                                                   "dimple_R",
                                                   "pucker",
                                                   "funnel",
                                                   "lip_press",
                                                   "upper_lip_raise_L",
                                                   "upper_lip_raise_R",
                                                   "lower_lip_depress_L",
                                                   "lower_lip_depress_R",
                                                   "mouth_left",
                                                   "mouth_right",
                                                   "chin_raise",
                                                   "cheek_puff_L",
                                                   "cheek_puff_R",
                                                   "cheek_squint_L",
                                                   "cheek_squint_R",
                                                   "sneer_L",
                                                   "sneer_R",
                                                   "nose_wrinkle",
                                                   "nose_flare",
                                                   "brow_raise_inner_L",
                                                   "brow_raise_inner_R",
                                                   "brow_raise_outer_L",
                                                   "brow_raise_outer_R",
                                                   "brow_lower_L",
                                                   "brow_lower_R",
                                                   "brow_furrow",
                                                   "blink_L",
                                                   "blink_R",
                                                   "squint_L",
                                                   "squint_R",
                                                   "eye_wide_L",
                                                   "eye_wide_R"};

std::string mirrorName(const std::string& n) {
  if (n == "jaw_left") return "jaw_right";
  if (n == "jaw_right") return "jaw_left";
  if (n == "mouth_left") return "mouth_right";
  if (n == "mouth_right") return "mouth_left";
  if (n.ends_with("_L")) return n.substr(0, n.size() - 2) + "_R";
  if (n.ends_with("_R")) return n.substr(0, n.size() - 2) + "_L";
  return n;
}

// ---------------------------------------------------------------------------------------------
// Mesh helpers.


/// Vertices on the far side of the closed loop `loop` from `outside` (a genus-0 surface: the
/// loop cuts it in two). The loop itself is not included.
std::vector<int> insideOfLoop(const std::vector<std::vector<int>>& adj,
                              const std::vector<int>& loop, int outside) {
  std::vector<char> state(adj.size(), 0);  // 1 reached, 2 on the loop
  for (int v : loop) state[v] = 2;
  std::vector<int> queue = {outside};
  state[outside] = 1;
  for (size_t k = 0; k < queue.size(); ++k)
    for (int w : adj[queue[k]])
      if (state[w] == 0) {
        state[w] = 1;
        queue.push_back(w);
      }
  std::vector<int> inside;
  for (size_t v = 0; v < adj.size(); ++v)
    if (state[v] == 0 && !adj[v].empty()) inside.push_back(static_cast<int>(v));
  return inside;
}

/// Robust least-squares sphere: iteratively reweighted, each point weighted by
/// 1 / (1 + (residual / (2 median residual))^2), so that the lid margin next to the socket counts
/// little. Every step is continuous in the positions, so mirror-image inputs give mirror-image
/// spheres to rounding.
void fitSocket(const Points& V, const std::vector<int>& ids, EyeSocket& eye) {
  if (ids.size() < 10) throw Error("buildFaceRig: too few eye socket vertices to fit a sphere");
  Eigen::VectorXd w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(ids.size()));
  for (int round = 0; round < 12; ++round) {
    Eigen::MatrixXd A(ids.size(), 4);
    Eigen::VectorXd b(ids.size());
    for (size_t k = 0; k < ids.size(); ++k) {
      const Eigen::Index r = static_cast<Eigen::Index>(k);
      const Vec3 p = at(V, ids[k]);
      A.row(r) << 2 * p.x(), 2 * p.y(), 2 * p.z(), 1.0;
      A.row(r) *= w[r];
      b[r] = w[r] * p.squaredNorm();
    }
    const Eigen::Vector4d x = A.colPivHouseholderQr().solve(b);
    eye.centre = x.head<3>();
    eye.radius_m = std::sqrt(std::max(0.0, x[3] + eye.centre.squaredNorm()));
    std::vector<double> res;
    for (int i : ids) res.push_back(std::abs((at(V, i) - eye.centre).norm() - eye.radius_m));
    std::vector<double> sorted = res;
    std::sort(sorted.begin(), sorted.end());
    const double scale = 2 * sorted[sorted.size() / 2] + 1e-9 * eye.radius_m;
    for (size_t k = 0; k < ids.size(); ++k) {
      const double t = res[k] / scale;
      w[static_cast<Eigen::Index>(k)] = 1 / (1 + t * t);
    }
  }
}

double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-30), 0.0, 1.0);
  return (p - a - t * ab).norm();
}

double polylineDistance(const Points& V, const std::vector<int>& line, const Vec3& p) {
  double d = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k + 1 < line.size(); ++k)
    d = std::min(d, segmentDistance(p, at(V, line[k]), at(V, line[k + 1])));
  return d;
}

/// Smooth interpolation: values[i] is kept where fixed[i]; the free vertices minimise
///   sum over edges (value_i - value_j)^2 / length^2  +  sum over vertices pull_i (value_i -
///   target_i)^2,
/// the squared change of the value per metre along each edge plus a soft pull towards a target
/// (pull 0: none). A field that scales a rotation or a translation then
/// stretches each edge as little as the fixed values allow, short edges included (the mouth
/// corners are meshed far more finely than the cheeks).
Eigen::VectorXd harmonic(const Points& V, const Triangles& F, const std::vector<char>& fixed,
                         Eigen::VectorXd values, const Eigen::VectorXd& target,
                         const Eigen::VectorXd& pull) {
  const int nv = static_cast<int>(V.rows());
  std::unordered_map<std::uint64_t, double> weight;
  auto key = [](int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, k), j = F(f, (k + 1) % 3);
      weight[key(i, j)] = 1 / std::max((at(V, i) - at(V, j)).squaredNorm(), 1e-18);
    }
  std::vector<int> index(nv, -1);
  int nf = 0;
  for (int i = 0; i < nv; ++i)
    if (!fixed[i]) index[i] = nf++;
  if (nf == 0) return values;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nf);
  for (const auto& [k, wRaw] : weight) {
    const int a = static_cast<int>(k >> 32), b = static_cast<int>(k & 0xffffffffu);
    const double w = wRaw;
    for (const auto& [i, j] : {std::pair{a, b}, std::pair{b, a}}) {
      if (index[i] < 0) continue;
      triplets.emplace_back(index[i], index[i], w);
      if (index[j] >= 0)
        triplets.emplace_back(index[i], index[j], -w);
      else
        rhs[index[i]] += w * values[j];
    }
  }
  for (int i = 0; i < nv; ++i)
    if (index[i] >= 0 && pull[i] > 0) {
      triplets.emplace_back(index[i], index[i], pull[i]);
      rhs[index[i]] += pull[i] * target[i];
    }
  Eigen::SparseMatrix<double> L(nf, nf);
  L.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
  if (solver.info() != Eigen::Success) throw Error("buildFaceRig: the jaw weight solve failed");
  const Eigen::VectorXd x = solver.solve(rhs);
  for (int i = 0; i < nv; ++i)
    if (index[i] >= 0) values[i] = std::clamp(x[index[i]], 0.0, 1.0);
  return values;
}

/// A piecewise-linear function of one variable through (x, y) samples. Call finish() once the
/// samples are in: it sorts them and merges samples at the same x into their mean, so that the
/// function does not depend on the order of the samples (nor does its mirror image).
struct Profile {
  std::vector<std::pair<double, double>> samples;
  void finish() {
    std::sort(samples.begin(), samples.end());
    std::vector<std::pair<double, double>> merged;
    for (size_t i = 0; i < samples.size();) {
      size_t j = i;
      double sum = 0;
      for (; j < samples.size() && samples[j].first - samples[i].first < 1e-9; ++j)
        sum += samples[j].second;
      merged.emplace_back(samples[i].first, sum / static_cast<double>(j - i));
      i = j;
    }
    samples = std::move(merged);
  }
  double operator()(double x) const {
    if (x <= samples.front().first) return samples.front().second;
    if (x >= samples.back().first) return samples.back().second;
    const auto it = std::lower_bound(samples.begin(), samples.end(), std::pair{x, -1e300});
    const auto& [x1, y1] = *it;
    const auto& [x0, y0] = *(it - 1);
    return x1 > x0 ? y0 + (y1 - y0) * (x - x0) / (x1 - x0) : y1;
  }
};

// ---------------------------------------------------------------------------------------------
// The builder: the rest shape, the face frame, and the weight fields the expressions share.

/// An ellipsoidal kernel (1 - q)^3, q = sum (offset / radius)^2, with a radius of its own on each
/// side of the centre along each frame axis: `out` / `in` along +side*x / -side*x (side +1 on
/// the left, -1 on the right, so that left and right kernels are mirror images), up / down
/// along y, front / back along z. Radii are fractions of the face scale.
struct Kernel {
  Vec3 centre;
  double out, in, up, down, front, back;
};

struct Builder {
  Builder(const Points& rest, const Triangles& triangles, const FaceLandmarks& landmarks)
      : P(rest), F(triangles), lm(landmarks), nv(static_cast<int>(rest.rows())) {}

  const Points& P;
  const Triangles& F;
  const FaceLandmarks& lm;
  int nv = 0;
  double s = 0;
  Vec3 X, Y, Z;
  std::vector<std::vector<int>> adj;
  std::vector<int> headList;
  Eigen::VectorXd J;                      // jaw weight per vertex (lower lip side = 1)
  std::array<Eigen::VectorXd, 2> lidUp;   // per eye, per vertex: gap * upper-lid weight (rad)
  std::array<Eigen::VectorXd, 2> lidLow;  // per eye, per vertex: gap * lower-lid weight (rad)
  std::array<Eigen::VectorXd, 2> lowLid;  // per eye, per vertex: lower-lid weight in [0, 1]

  Vec3 pos(std::string_view name) const { return at(P, lm.vertex(name)); }
  Vec3 pos(const std::string& base, int side) const { return pos(base + (side > 0 ? "_L" : "_R")); }

  double kernel(const Kernel& k, int side, const Vec3& p) const {
    const Vec3 d = p - k.centre;
    const double u = d.dot(X) * (side < 0 ? -1.0 : 1.0), v = d.dot(Y), w = d.dot(Z);
    const double ru = (u > 0 ? k.out : k.in) * s, rv = (v > 0 ? k.up : k.down) * s,
                 rw = (w > 0 ? k.front : k.back) * s;
    const double q = (u / ru) * (u / ru) + (v / rv) * (v / rv) + (w / rw) * (w / rw);
    return q >= 1 ? 0.0 : (1 - q) * (1 - q) * (1 - q);
  }
  /// A frame vector: components along x (times side), y and z, in face-scale units.
  Vec3 dir(double x, double y, double z, int side = 1) const {
    return s * (x * side * X + y * Y + z * Z);
  }
};

/// Fields of one eye: the lid weights and the gap of the slit as functions on the vertices.
void buildEye(Builder& b, int eyeIndex, EyeSocket& eye) {
  const int side = eyeIndex == 0 ? 1 : -1;
  const std::string sfx = side > 0 ? "_L" : "_R";
  const std::vector<int>& loop = side > 0 ? b.lm.eyelidLoopL : b.lm.eyelidLoopR;
  const int outer = b.lm.vertex("eye_outer" + sfx);
  const auto iOut = std::find(loop.begin(), loop.end(), outer) - loop.begin();
  if (loop.empty() || loop[0] != b.lm.vertex("eye_inner" + sfx) ||
      iOut == static_cast<long>(loop.size()))
    throw Error("buildFaceRig: eyelid loop" + sfx + " does not start at eye_inner" + sfx +
                " and pass through eye_outer" + sfx);
  // Both halves from the inner corner to the outer corner.
  const std::vector<int> upper(loop.begin(), loop.begin() + iOut + 1);
  std::vector<int> lower = {loop[0]};
  for (long k = static_cast<long>(loop.size()) - 1; k >= iOut; --k) lower.push_back(loop[k]);

  fitSocket(b.P, insideOfLoop(b.adj, loop, b.lm.vertex("nose_tip")), eye);
  const Vec3 c = eye.centre;
  auto phi = [&](const Vec3& p) { return std::atan2((p - c).dot(b.Y), (p - c).dot(b.Z)); };

  const double plateau = 0.06 * b.s, reach = 0.36 * b.s, margin = 0.08 * b.s;
  // Each rim vertex has its own closing angle: the elevation difference between it and the
  // point of the other rim at the same fraction of arc length from the inner corner (both halves
  // run from the inner to the outer corner), so 0 at the corners and smooth along the rim even
  // where the slit ends bluntly. Off the rim, a vertex takes the angle of its nearest rim point,
  // averaged along the rim over a window that widens with its distance from the rim (half-width
  // = distance beyond the plateau), so that the lid skin rolls down as one sheet instead of
  // following the arch of the rim; the average fades out towards the corners over the same
  // half-width, so nothing turns at the corners.
  struct Rim {
    std::vector<Vec3> points;
    std::vector<double> arc, angle;  // arc length (m) and closing angle (rad) per point
    std::vector<double> integral;    // running integral of the angle over arc length
    Profile elevation;               // elevation (rad) against the fraction of arc length
  };
  auto makeRim = [&](const std::vector<int>& half) {
    Rim r;
    for (size_t k = 0; k < half.size(); ++k) {
      const Vec3 p = at(b.P, half[k]);
      r.points.push_back(p);
      r.arc.push_back(k == 0 ? 0.0 : r.arc.back() + (p - r.points[k - 1]).norm());
    }
    for (size_t k = 0; k < half.size(); ++k)
      r.elevation.samples.emplace_back(r.arc[k] / r.arc.back(), phi(r.points[k]));
    r.elevation.finish();
    return r;
  };
  Rim rimUp = makeRim(upper), rimLow = makeRim(lower);
  const double cornerEase = 0.08 * b.s;
  for (Rim* r : {&rimUp, &rimLow}) {
    const Rim& other = r == &rimUp ? rimLow : rimUp;
    const double sign = r == &rimUp ? 1.0 : -1.0;
    for (size_t k = 0; k < r->points.size(); ++k) {
      const double f = r->arc[k] / r->arc.back();
      const bool corner = k == 0 || k + 1 == r->points.size();
      // Halved at the corners and eased back to full over `cornerEase` of arc, so that the
      // blunt ends of the slit close most of the way without being crushed.
      const double ease =
          0.5 + 0.5 * smoothstep(0, cornerEase, std::min(r->arc[k], r->arc.back() - r->arc[k]));
      r->angle.push_back(
          corner ? 0.0 : ease * std::max(0.0, sign * (phi(r->points[k]) - other.elevation(f))));
      r->integral.push_back(k == 0 ? 0.0
                                   : r->integral.back() + 0.5 * (r->angle[k] + r->angle[k - 1]) *
                                                              (r->arc[k] - r->arc[k - 1]));
    }
  }
  // Nearest point of the rim to p: (distance, arc length).
  auto nearest = [](const Rim& r, const Vec3& p) {
    double best = std::numeric_limits<double>::infinity(), s = 0;
    for (size_t k = 0; k + 1 < r.points.size(); ++k) {
      const Vec3 ab = r.points[k + 1] - r.points[k];
      const double t =
          std::clamp((p - r.points[k]).dot(ab) / std::max(ab.squaredNorm(), 1e-30), 0.0, 1.0);
      const double d = (p - r.points[k] - t * ab).norm();
      if (d < best) {
        best = d;
        s = r.arc[k] + t * (r.arc[k + 1] - r.arc[k]);
      }
    }
    return std::pair{best, s};
  };
  auto integralAt = [](const Rim& r, double s) {  // 0 before the start, constant after the end
    if (s <= 0) return 0.0;
    if (s >= r.arc.back()) return r.integral.back();
    const size_t k =
        static_cast<size_t>(std::upper_bound(r.arc.begin(), r.arc.end(), s) - r.arc.begin() - 1);
    const double t = (s - r.arc[k]) / std::max(r.arc[k + 1] - r.arc[k], 1e-30);
    const double a = r.angle[k] + t * (r.angle[k + 1] - r.angle[k]);
    return r.integral[k] + 0.5 * (r.angle[k] + a) * (s - r.arc[k]);
  };
  auto closing = [&](const Rim& r, double s, double halfWidth) {
    const double len = r.arc.back();
    if (halfWidth < 1e-6 * len) {
      return (integralAt(r, s + 1e-9 * len) - integralAt(r, s - 1e-9 * len)) / (2e-9 * len);
    }
    const double inside = std::clamp(std::min(s, len - s) / halfWidth, 0.0, 1.0);
    return inside * (integralAt(r, s + halfWidth) - integralAt(r, s - halfWidth)) / (2 * halfWidth);
  };

  b.lidUp[eyeIndex] = Eigen::VectorXd::Zero(b.nv);
  b.lidLow[eyeIndex] = Eigen::VectorXd::Zero(b.nv);
  b.lowLid[eyeIndex] = Eigen::VectorXd::Zero(b.nv);
  for (int v : b.headList) {
    const Vec3 p = at(b.P, v);
    if ((p - c).norm() > 2.5 * eye.radius_m + reach) continue;
    // Upper or lower lid: by which rim is nearer, blended over `margin`, so that between the
    // rims near the corners each vertex moves as a blend of the two rims' motions.
    const auto [dUp, sUp] = nearest(rimUp, p);
    const auto [dLow, sLow] = nearest(rimLow, p);
    const double upperSide = smoothstep(-margin, margin, dLow - dUp);
    const double wUp = upperSide * (1 - smoothstep(plateau, reach, dUp));
    const double wLow = (1 - upperSide) * (1 - smoothstep(plateau, reach, dLow));
    const double gUp = wUp > 0 ? closing(rimUp, sUp, std::max(0.0, dUp - plateau)) : 0.0;
    const double gLow = wLow > 0 ? closing(rimLow, sLow, std::max(0.0, dLow - plateau)) : 0.0;
    b.lidUp[eyeIndex][v] = gUp * wUp;
    b.lidLow[eyeIndex][v] = gLow * wLow;
    b.lowLid[eyeIndex][v] = wLow;
    if (gUp * wUp + gLow * wLow > 0) eye.vertices.push_back(v);
  }
  std::vector<double> minRadius;
  for (int v : b.headList) {
    const double r = (at(b.P, v) - c).norm();
    if (r > 1.6 * eye.radius_m) continue;
    eye.guarded.push_back(v);
    minRadius.push_back(std::min(r, eye.radius_m));
  }
  eye.minRadius = Eigen::Map<const Eigen::VectorXd>(minRadius.data(),
                                                    static_cast<Eigen::Index>(minRadius.size()));
}

/// The jaw weight: harmonic between the lower half of the lip loop and the mandible (1) and the
/// upper half, the upper face, the neck and the back of the head (0).
void buildJaw(Builder& b, FaceRig& rig) {
  const std::vector<int>& loop = b.lm.lipLoop;
  const int cornerR = b.lm.vertex("mouth_corner_R");
  const auto iR = std::find(loop.begin(), loop.end(), cornerR) - loop.begin();
  if (loop.empty() || loop[0] != b.lm.vertex("mouth_corner_L") ||
      iR == static_cast<long>(loop.size()))
    throw Error(
        "buildFaceRig: the lip loop does not start at mouth_corner_L and pass through "
        "mouth_corner_R");
  rig.mouthBag = insideOfLoop(b.adj, loop, b.lm.vertex("nose_tip"));

  // The jaw joints: a quarter scale inside the ear, a fifth in front of it. As the jaw opens the
  // condyles glide forward; turning about the joints plus that glide is the same as turning about
  // an axis lower down, through the middle of the jaw's ramus, which is the axis used here.
  const Vec3 jointL = b.pos("ear_L") + b.dir(-0.25, -0.30, 0.2, 1);
  const Vec3 jointR = b.pos("ear_R") + b.dir(-0.25, -0.30, 0.2, -1);
  rig.jawHinge = 0.5 * (jointL + jointR);
  rig.jawAxis = (jointL - jointR).normalized();
  const Vec3 mouth = 0.5 * (b.pos("mouth_corner_L") + b.pos("mouth_corner_R"));
  Vec3 planeNormal = rig.jawAxis.cross(mouth - rig.jawHinge).normalized();
  if (planeNormal.dot(b.Y) < 0) planeNormal = -planeNormal;
  const Vec3 chinBottom = b.pos("chin_bottom");

  std::vector<char> fixed(b.nv, 1);
  Eigen::VectorXd value = Eigen::VectorXd::Zero(b.nv);
  std::vector<char> inBag(b.nv, 0);
  for (int v : rig.mouthBag) inBag[v] = 1;
  // Away from the lips (farther than 0.4 scale from the lip loop) the weight is pulled towards
  // where a vertex is: 0 above the plane through the hinge axis and the mouth corners, 1 on the
  // mandible (below that plane, above the chin bottom, in front of the ramus) and on the mouth
  // bag's floor (0.15 scale from the loop suffices there). The pull is soft (it acts over about
  // 0.12 scale), so the weight has no kinks where the regions begin. It is held at 0 on the neck
  // and behind the jaw joints, and more than two bands above the plane, and interpolated in
  // between.
  const double band = 0.22 * b.s, reach = 0.12 * b.s;
  Eigen::VectorXd target = Eigen::VectorXd::Zero(b.nv), pull = Eigen::VectorXd::Zero(b.nv);
  std::vector<int> closedLoop = loop;
  closedLoop.push_back(loop[0]);
  for (int v : b.headList) {
    const Vec3 p = at(b.P, v);
    const double abovePlane = (p - rig.jawHinge).dot(planeNormal);
    const double height = (p - chinBottom).dot(b.Y);
    const double depth = (p - rig.jawHinge).dot(b.Z);
    if (!inBag[v] && (height < -0.4 * b.s || depth < -0.35 * b.s)) continue;  // held at 0
    if (abovePlane > 2 * band) continue;                                      // held at 0
    fixed[v] = 0;
    const bool nearLips = polylineDistance(b.P, closedLoop, p) < (inBag[v] ? 0.15 : 0.4) * b.s;
    if (nearLips) continue;
    if (abovePlane > band) {
      pull[v] = 2 / (reach * reach);
    } else if (abovePlane < -band && (inBag[v] || (height > 0.1 * b.s && depth > 0.6 * b.s))) {
      pull[v] = 2 / (reach * reach);
      target[v] = 1;
    }
  }
  // On the lip loop: 1 (lower lip) and 0 (upper lip) at the middle, both 1/2 at the corners,
  // with a lens between that closes flat at the corners, so that the mouth opens as a lens and
  // the tightly meshed corners stretch little: lower 1/2 + h/2, upper 1/2 - h/2 with
  // h = (1 - t^2)^2, t = lateral offset / half width of the mouth.
  const double halfWidth = 0.5 * (b.pos("mouth_corner_L") - b.pos("mouth_corner_R")).dot(b.X);
  for (long k = 0; k < static_cast<long>(loop.size()); ++k) {
    const double t = std::min(1.0, std::abs((at(b.P, loop[k]) - mouth).dot(b.X)) / halfWidth);
    const double h = k == 0 || k == iR ? 0.0 : (1 - t * t) * (1 - t * t);
    fixed[loop[k]] = 1;
    value[loop[k]] = k > iR ? 0.5 + 0.5 * h : 0.5 - 0.5 * h;
  }
  b.J = harmonic(b.P, b.F, fixed, value, target, pull);
  // Cut the faint tail the soft pull leaves on the upper face, continuously: J -> (J - e) / (1 -
  // e).
  const double e = 1e-3;
  for (int v = 0; v < b.nv; ++v) b.J[v] = std::max(0.0, (b.J[v] - e) / (1 - e));
  for (int v : b.headList)
    if (b.J[v] > 0) rig.jawVertices.push_back(v);
  rig.jawWeight.resize(static_cast<Eigen::Index>(rig.jawVertices.size()));
  for (size_t k = 0; k < rig.jawVertices.size(); ++k)
    rig.jawWeight[static_cast<Eigen::Index>(k)] = b.J[rig.jawVertices[k]];
}

/// The displacement (m at weight 1) of vertex v at rest position p for expression `name`.
using Field = std::function<Vec3(int v, const Vec3& p)>;

/// Displacement fields and lid coefficients of every expression.
struct Recipe {
  Field field;                  // stage 1 (may be empty)
  int eye = -1;                 // stage 2: which eye (0 left, 1 right), -1 none
  double upper = 0, lower = 0;  // stage 2: elevation change of the upper / lower lid, in gaps
  double jaw = 0;               // stage 3 angle (rad)
};

std::vector<Recipe> recipes(const Builder& b) {
  // The front of the lips, where upper and lower lip meet on the midline.
  const Vec3 mouth = 0.5 * (b.pos("stomion_upper") + b.pos("stomion_lower"));
  auto upperSide = [&b](int v) { return 1 - b.J[v]; };
  auto lowerSide = [&b](int v) { return b.J[v]; };
  std::vector<Recipe> out(kExpressionNames.size());
  auto set = [&](const std::string& name, Recipe r) {
    out[static_cast<size_t>(expressionIndex(name))] = std::move(r);
  };
  auto sided = [&](const std::string& base, const std::function<Recipe(int side)>& make) {
    set(base + "_L", make(1));
    set(base + "_R", make(-1));
  };

  // --- Jaw.
  set("jaw_open", {{}, -1, 0, 0, 0.30});
  set("jaw_left", {[&b](int v, const Vec3&) -> Vec3 { return b.J[v] * b.dir(0.10, 0, 0); }});
  set("jaw_right", {[&b](int v, const Vec3&) -> Vec3 { return b.J[v] * b.dir(-0.10, 0, 0); }});
  set("jaw_forward", {[&b](int v, const Vec3&) -> Vec3 { return b.J[v] * b.dir(0, 0, 0.08); }});

  // --- Mouth corners.
  sided("smile", [&](int side) {
    const Kernel corner{b.pos("mouth_corner", side), 0.55, 0.45, 0.55, 0.4, 0.45, 0.45};
    const Kernel cheek{b.pos("cheekbone", side), 0.35, 0.35, 0.35, 0.35, 0.35, 0.35};
    return Recipe{[&b, corner, cheek, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(corner, side, p) * b.dir(0.09, 0.12, -0.06, side) +
             b.kernel(cheek, side, p) * b.dir(0.0, 0.05, 0.03, side);
    }};
  });
  sided("frown", [&](int side) {
    const Kernel corner{b.pos("mouth_corner", side), 0.45, 0.45, 0.35, 0.55, 0.45, 0.45};
    return Recipe{[&b, corner, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(corner, side, p) * b.dir(0.03, -0.12, -0.01, side);
    }};
  });
  sided("lip_stretch", [&](int side) {
    const Kernel corner{b.pos("mouth_corner", side), 0.5, 0.5, 0.4, 0.45, 0.45, 0.45};
    return Recipe{[&b, corner, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(corner, side, p) * b.dir(0.14, -0.02, -0.05, side);
    }};
  });
  sided("dimple", [&](int side) {
    const Kernel corner{b.pos("mouth_corner", side), 0.3, 0.3, 0.3, 0.3, 0.3, 0.3};
    return Recipe{[&b, corner, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(corner, side, p) * b.dir(-0.02, 0, -0.09, side);
    }};
  });

  // --- Whole mouth.
  set("pucker", {[&b, mouth](int, const Vec3& p) -> Vec3 {
        const double k = b.kernel({mouth, 0.9, 0.9, 0.6, 0.6, 0.5, 0.5}, 1, p);
        return k * (b.dir(0, 0, 0.14) - 0.4 * (p - mouth).dot(b.X) * b.X);
      }});
  set("funnel", {[&b, mouth, upperSide, lowerSide](int v, const Vec3& p) -> Vec3 {
        const double k = b.kernel({mouth, 0.9, 0.9, 0.6, 0.6, 0.5, 0.5}, 1, p);
        const double open = b.kernel({mouth, 0.5, 0.5, 0.45, 0.45, 0.45, 0.45}, 1, p);
        return k * (b.dir(0, 0, 0.09) - 0.25 * (p - mouth).dot(b.X) * b.X) +
               open * (upperSide(v) - lowerSide(v)) * b.dir(0, 0.07, 0);
      }});
  set("lip_press", {[&b, mouth](int, const Vec3& p) -> Vec3 {
        const double k = b.kernel({mouth, 0.6, 0.6, 0.35, 0.35, 0.4, 0.4}, 1, p);
        return k * (b.dir(0, 0, -0.08) - 0.4 * (p - mouth).dot(b.Y) * b.Y);
      }});
  sided("upper_lip_raise", [&](int side) {
    const Kernel k{
        0.5 * (b.pos("upper_lip") + b.pos("mouth_corner", side)), 0.35, 0.35, 0.45, 0.3, 0.4, 0.4};
    return Recipe{[&b, k, side, upperSide](int v, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * upperSide(v) * b.dir(0.02, 0.11, 0.02, side);
    }};
  });
  sided("lower_lip_depress", [&](int side) {
    const Kernel k{
        0.5 * (b.pos("lower_lip") + b.pos("mouth_corner", side)), 0.35, 0.35, 0.3, 0.45, 0.4, 0.4};
    return Recipe{[&b, k, side, lowerSide](int v, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * lowerSide(v) * b.dir(0.02, -0.11, 0.02, side);
    }};
  });
  set("mouth_left", {[&b, mouth](int, const Vec3& p) -> Vec3 {
        return b.kernel({mouth, 1.0, 1.0, 0.6, 0.6, 0.6, 0.6}, 1, p) * b.dir(0.12, 0, 0);
      }});
  set("mouth_right", {[&b, mouth](int, const Vec3& p) -> Vec3 {
        return b.kernel({mouth, 1.0, 1.0, 0.6, 0.6, 0.6, 0.6}, 1, p) * b.dir(-0.12, 0, 0);
      }});
  set("chin_raise", {[&b, lowerSide](int v, const Vec3& p) -> Vec3 {
        const double chin = b.kernel({b.pos("chin"), 0.45, 0.45, 0.4, 0.35, 0.4, 0.4}, 1, p);
        const double lip = b.kernel({b.pos("lower_lip"), 0.4, 0.4, 0.25, 0.25, 0.3, 0.3}, 1, p);
        return lowerSide(v) * (chin * b.dir(0, 0.07, 0.02) + lip * b.dir(0, 0, 0.04));
      }});

  // --- Cheeks and nose.
  sided("cheek_puff", [&](int side) {
    const int cv = b.lm.vertex(side > 0 ? "cheek_L" : "cheek_R");
    // Outward normal at the cheek point: area-weighted over its triangles.
    Vec3 n = Vec3::Zero();
    for (Eigen::Index f = 0; f < b.F.rows(); ++f)
      if (b.F(f, 0) == cv || b.F(f, 1) == cv || b.F(f, 2) == cv)
        n += (at(b.P, b.F(f, 1)) - at(b.P, b.F(f, 0)))
                 .cross(at(b.P, b.F(f, 2)) - at(b.P, b.F(f, 0)));
    n.normalize();
    const Kernel k{at(b.P, cv), 0.5, 0.5, 0.55, 0.55, 0.5, 0.5};
    return Recipe{[&b, k, side, n](int, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * 0.13 * b.s * n;
    }};
  });
  sided("cheek_squint", [&](int side) {
    const Kernel k{b.pos("cheekbone", side), 0.4, 0.4, 0.3, 0.45, 0.4, 0.4};
    const int eye = side > 0 ? 0 : 1;
    return Recipe{[&b, k, side, eye](int v, const Vec3& p) -> Vec3 {
                    return b.kernel(k, side, p) * (1 - b.lowLid[eye][v]) * b.dir(0, 0.09, 0.03);
                  },
                  eye, 0.0, 0.25};
  });
  sided("sneer", [&](int side) {
    const Kernel k{b.pos("alar", side), 0.3, 0.3, 0.35, 0.3, 0.35, 0.35};
    return Recipe{[&b, k, side, upperSide](int v, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * upperSide(v) * b.dir(0.02, 0.08, 0.01, side);
    }};
  });
  set("nose_wrinkle", {[&b, upperSide](int v, const Vec3& p) -> Vec3 {
        const double wings = b.kernel({b.pos("alar_L"), 0.3, 0.3, 0.3, 0.3, 0.3, 0.3}, 1, p) +
                             b.kernel({b.pos("alar_R"), 0.3, 0.3, 0.3, 0.3, 0.3, 0.3}, -1, p);
        const Vec3 bridge = 0.5 * (b.pos("nasion") + b.pos("nose_tip"));
        const double dorsum = b.kernel({bridge, 0.3, 0.3, 0.35, 0.35, 0.3, 0.3}, 1, p);
        const double brows = b.kernel({b.pos("glabella"), 0.3, 0.3, 0.25, 0.25, 0.3, 0.3}, 1, p);
        return upperSide(v) * (wings * b.dir(0, 0.06, 0) + dorsum * b.dir(0, 0.04, 0) +
                               brows * b.dir(0, -0.03, 0));
      }});
  set("nose_flare", {[&b](int, const Vec3& p) -> Vec3 {
        return b.kernel({b.pos("alar_L"), 0.22, 0.22, 0.22, 0.22, 0.22, 0.22}, 1, p) *
                   b.dir(0.06, 0, 0, 1) +
               b.kernel({b.pos("alar_R"), 0.22, 0.22, 0.22, 0.22, 0.22, 0.22}, -1, p) *
                   b.dir(0.06, 0, 0, -1);
      }});

  // --- Brows.
  sided("brow_raise_inner", [&](int side) {
    const Kernel k{b.pos("brow_inner", side), 0.35, 0.35, 0.6, 0.25, 0.4, 0.4};
    return Recipe{[&b, k, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * b.dir(-0.01, 0.10, 0.01, side);
    }};
  });
  sided("brow_raise_outer", [&](int side) {
    const Kernel k{b.pos("brow_outer", side), 0.35, 0.35, 0.55, 0.25, 0.4, 0.4};
    return Recipe{[&b, k, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * b.dir(0.01, 0.09, 0.0, side);
    }};
  });
  sided("brow_lower", [&](int side) {
    const Kernel k{b.pos("brow_mid", side), 0.55, 0.45, 0.45, 0.28, 0.45, 0.45};
    return Recipe{[&b, k, side](int, const Vec3& p) -> Vec3 {
      return b.kernel(k, side, p) * b.dir(-0.02, -0.07, 0.02, side);
    }};
  });
  set("brow_furrow", {[&b](int, const Vec3& p) -> Vec3 {
        Vec3 d = Vec3::Zero();
        for (int side : {1, -1}) {
          const Kernel k{b.pos("brow_inner", side), 0.3, 0.3, 0.35, 0.25, 0.35, 0.35};
          d += b.kernel(k, side, p) * b.dir(-0.06, -0.03, 0.01, side);
        }
        return d;
      }});

  // --- Eyelids (stage 2).
  for (int side : {1, -1}) {
    const std::string sfx = side > 0 ? "_L" : "_R";
    const int eye = side > 0 ? 0 : 1;
    set("blink" + sfx, {{}, eye, -0.8, 0.2});
    set("squint" + sfx, {[&b, side, eye](int v, const Vec3& p) -> Vec3 {
                           const Kernel k{b.pos("cheekbone", side), 0.4, 0.4, 0.3, 0.4, 0.4, 0.4};
                           return b.kernel(k, side, p) * (1 - b.lowLid[eye][v]) *
                                  b.dir(0, 0.03, 0.01);
                         },
                         eye, -0.2, 0.4});
    set("eye_wide" + sfx, {{}, eye, 0.45, -0.1});
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const std::vector<std::string>& expressionNames() { return kExpressionNames; }

int expressionIndex(std::string_view name) {
  for (size_t k = 0; k < kExpressionNames.size(); ++k)
    if (kExpressionNames[k] == name) return static_cast<int>(k);
  throw Error("face rig: no expression called '" + std::string(name) + "'");
}

int mirrorExpression(int k) {
  if (k < 0 || k >= static_cast<int>(kExpressionNames.size()))
    throw Error("face rig: expression index " + std::to_string(k) + " out of range");
  return expressionIndex(mirrorName(kExpressionNames[static_cast<size_t>(k)]));
}

FaceRig buildFaceRig(const Points& rest, const Triangles& F, const FaceLandmarks& landmarks) {
  const int nv = static_cast<int>(rest.rows());
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= nv))
    throw Error("buildFaceRig: a triangle indexes a vertex outside the " + std::to_string(nv) +
                " rest positions");
  for (const FaceLandmark& p : landmarks.points)
    if (p.vertex < 0 || p.vertex >= nv)
      throw Error("buildFaceRig: landmark " + p.name + " has vertex " + std::to_string(p.vertex) +
                  ", outside the " + std::to_string(nv) + " rest positions");
  for (const auto* loop : {&landmarks.lipLoop, &landmarks.eyelidLoopL, &landmarks.eyelidLoopR})
    for (int v : *loop)
      if (v < 0 || v >= nv)
        throw Error("buildFaceRig: a landmark loop has vertex " + std::to_string(v) +
                    ", outside the " + std::to_string(nv) + " rest positions");

  Builder b(rest, F, landmarks);
  b.adj = vertexNeighbors(F, nv);
  FaceRig rig;
  rig.numVertices = nv;

  // Eye sockets first: they give the frame and the scale.
  b.X = Vec3::UnitX();
  b.Y = Vec3::UnitY();
  b.Z = Vec3::UnitZ();
  {
    EyeSocket probeL, probeR;
    fitSocket(rest, insideOfLoop(b.adj, landmarks.eyelidLoopL, landmarks.vertex("nose_tip")),
              probeL);
    fitSocket(rest, insideOfLoop(b.adj, landmarks.eyelidLoopR, landmarks.vertex("nose_tip")),
              probeR);
    b.s = (probeL.centre - probeR.centre).norm();
    if (!(b.s > 0)) throw Error("buildFaceRig: the two eye sockets coincide");
    b.X = (probeL.centre - probeR.centre) / b.s;
    const Vec3 up = b.pos("nasion") - b.pos("chin");
    b.Y = (up - up.dot(b.X) * b.X).normalized();
    b.Z = b.X.cross(b.Y);
  }
  rig.scale_m = b.s;
  rig.axisX = b.X;
  rig.axisY = b.Y;
  rig.axisZ = b.Z;

  // The head: above the upper neck, within the width and depth of a head.
  rig.head.assign(nv, 0);
  const Vec3 chinBottom = b.pos("chin_bottom"), nasion = b.pos("nasion");
  for (int v = 0; v < nv; ++v) {
    const Vec3 p = at(rest, v);
    if ((p - chinBottom).dot(b.Y) > -0.55 * b.s && std::abs((p - nasion).dot(b.X)) < 1.7 * b.s &&
        (p - nasion).dot(b.Z) > -4.0 * b.s) {
      rig.head[v] = 1;
      b.headList.push_back(v);
    }
  }

  for (int e = 0; e < 2; ++e) buildEye(b, e, rig.eyes[e]);
  buildJaw(b, rig);

  const std::vector<Recipe> rs = recipes(b);
  rig.expressions.resize(rs.size());
  for (size_t k = 0; k < rs.size(); ++k) {
    const Recipe& r = rs[k];
    ExpressionFields& ex = rig.expressions[k];
    if (r.field) {
      std::vector<Vec3> rows;
      for (int v : b.headList) {
        const Vec3 d = r.field(v, at(rest, v));
        if (d.squaredNorm() == 0) continue;
        ex.vertices.push_back(v);
        rows.push_back(d);
      }
      ex.displacement.resize(static_cast<Eigen::Index>(rows.size()), 3);
      for (size_t i = 0; i < rows.size(); ++i)
        ex.displacement.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
    }
    if (r.eye >= 0) {
      const EyeSocket& eye = rig.eyes[r.eye];
      Eigen::VectorXd& a = ex.lidAngle[r.eye];
      a.resize(static_cast<Eigen::Index>(eye.vertices.size()));
      for (size_t i = 0; i < eye.vertices.size(); ++i) {
        const int v = eye.vertices[i];
        // Turning by +angle about x lowers the front: the angle is minus the elevation change.
        a[static_cast<Eigen::Index>(i)] =
            -(r.upper * b.lidUp[r.eye][v] + r.lower * b.lidLow[r.eye][v]);
      }
    }
    ex.jawAngle_rad = r.jaw;
  }
  return rig;
}

Points applyExpressions(const FaceRig& rig, const Points& rest,
                        const std::vector<double>& weights) {
  if (rest.rows() != rig.numVertices)
    throw Error("applyExpressions: the rest shape has " + std::to_string(rest.rows()) +
                " vertices, the rig was built for " + std::to_string(rig.numVertices));
  if (weights.size() != rig.expressions.size())
    throw Error("applyExpressions: " + std::to_string(weights.size()) +
                " weights given, the rig has " + std::to_string(rig.expressions.size()) +
                " expressions");
  Points out = rest;

  // 1. Displacements.
  for (size_t k = 0; k < weights.size(); ++k) {
    const double w = weights[k];
    const ExpressionFields& ex = rig.expressions[k];
    if (w == 0) continue;
    for (size_t i = 0; i < ex.vertices.size(); ++i)
      out.row(ex.vertices[i]) += w * ex.displacement.row(static_cast<Eigen::Index>(i));
  }

  // 2. Eyelids: turn about each socket's horizontal axis, then keep the lids off the sphere.
  for (int e = 0; e < 2; ++e) {
    const EyeSocket& eye = rig.eyes[e];
    Eigen::VectorXd angle = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(eye.vertices.size()));
    bool any = false;
    for (size_t k = 0; k < weights.size(); ++k) {
      const Eigen::VectorXd& a = rig.expressions[k].lidAngle[e];
      if (weights[k] == 0 || a.size() == 0) continue;
      angle += weights[k] * a;
      any = true;
    }
    if (any)
      for (size_t i = 0; i < eye.vertices.size(); ++i) {
        const double t = angle[static_cast<Eigen::Index>(i)];
        if (t == 0) continue;
        const int v = eye.vertices[i];
        const Vec3 p = out.row(v).transpose();
        out.row(v) = (eye.centre + Eigen::AngleAxisd(t, rig.axisX) * (p - eye.centre)).transpose();
      }
    for (size_t i = 0; i < eye.guarded.size(); ++i) {
      const int v = eye.guarded[i];
      const Vec3 d = out.row(v).transpose() - eye.centre;
      const double r = d.norm(), rMin = eye.minRadius[static_cast<Eigen::Index>(i)];
      if (r < rMin && r > 0) out.row(v) = (eye.centre + d * (rMin / r)).transpose();
    }
  }

  // 3. Jaw.
  double jaw = 0;
  for (size_t k = 0; k < weights.size(); ++k) jaw += weights[k] * rig.expressions[k].jawAngle_rad;
  if (jaw != 0)
    for (size_t i = 0; i < rig.jawVertices.size(); ++i) {
      const int v = rig.jawVertices[i];
      const Vec3 p = out.row(v).transpose();
      const double t = jaw * rig.jawWeight[static_cast<Eigen::Index>(i)];
      out.row(v) =
          (rig.jawHinge + Eigen::AngleAxisd(t, rig.jawAxis) * (p - rig.jawHinge)).transpose();
    }
  return out;
}

}  // namespace panoman
