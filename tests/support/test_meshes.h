#pragma once
// Small closed meshes and smooth deformations for unit tests. Built in code, never read from disk.

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <random>
#include <utility>

#include "core/geometry/mesh.h"

namespace panoman::testmesh {

/// Unit icosphere after `levels` 1-to-4 subdivisions (outward, counter-clockwise triangles).
inline TriMesh icosphere(int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> g;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f = std::move(g);
  }
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i].transpose();
  return m;
}

/// A "limb": the icosphere stretched to an ellipsoid of half-length `halfLength` along x.
inline TriMesh limb(int levels, double halfLength = 3.0) {
  TriMesh m = icosphere(levels);
  m.V.col(0) *= halfLength;
  return m;
}

inline double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

/// Bends the part x > 0 about the z axis through the origin by `angle` (rad), blended over
/// |x| < blend, and twists it about x by up to `twist` (rad) growing along x.
inline Points bendAndTwist(const Points& V, double angle, double twist, double blend = 0.8) {
  Points out(V.rows(), 3);
  const double xmax = V.col(0).maxCoeff();
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    Eigen::Vector3d p = V.row(i).transpose();
    const double tw = twist * smoothstep(0.0, xmax, p.x());
    p = Eigen::AngleAxisd(tw, Eigen::Vector3d::UnitX()) * p;
    const double w = smoothstep(-blend, blend, p.x());
    p = Eigen::AngleAxisd(angle * w, Eigen::Vector3d::UnitZ()) * p;
    out.row(i) = p.transpose();
  }
  return out;
}

/// A random rigid motion.
inline Eigen::Isometry3d randomRigidMotion(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 10.0;
  return T;
}

inline Points transformed(const Points& V, const Eigen::Isometry3d& T) {
  Points out(V.rows(), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    out.row(i) = (T * Eigen::Vector3d(V.row(i))).transpose();
  return out;
}

/// Smooth random displacement: a sum of a few sinusoids of amplitude `amp`.
inline Points smoothNoise(const Points& V, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Points out = V;
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d dir(u(rng), u(rng), u(rng)), freq(u(rng) * 3, u(rng) * 3, u(rng) * 3);
    const double phase = u(rng) * 3;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      out.row(i) += amp * std::sin(freq.dot(V.row(i).transpose()) + phase) * dir.transpose();
  }
  return out;
}

}  // namespace panoman::testmesh
