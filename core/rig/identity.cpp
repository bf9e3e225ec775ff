#include "core/rig/identity.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/base/error.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

/// Area-weighted vertex normals.
Points vertexNormals(const Points& V, const Triangles& F) {
  Points N = Points::Zero(V.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
  }
  N.rowwise().normalize();
  return N;
}

}  // namespace

const std::vector<std::string>& IdentityParams::names() {
  static const std::vector<std::string> n = {
      "height",    "upper_arm",   "forearm",        "thigh",      "shank",
      "torso",     "neck",        "shoulder_width", "hip_width",  "arm_girth",
      "leg_girth", "chest_girth", "waist_girth",    "neck_girth", "muscle",
      "belly_m",   "fat_m",       "head",           "hand",       "foot"};
  return n;
}

Eigen::VectorXd IdentityParams::toVector() const {
  Eigen::VectorXd v(20);
  v << height, upperArm, forearm, thigh, shank, torso, neck, shoulderWidth, hipWidth, armGirth,
      legGirth, chestGirth, waistGirth, neckGirth, muscle, belly_m, fat_m, head, hand, foot;
  return v;
}

IdentityParams IdentityParams::scaled(double s) const {
  IdentityParams p = *this;
  for (double* v : {&p.height,   &p.upperArm,   &p.forearm,       &p.thigh,     &p.shank,
                    &p.torso,    &p.neck,       &p.shoulderWidth, &p.hipWidth,  &p.armGirth,
                    &p.legGirth, &p.chestGirth, &p.waistGirth,    &p.neckGirth, &p.muscle,
                    &p.belly_m,  &p.fat_m,      &p.head,          &p.hand,      &p.foot})
    *v *= s;
  return p;
}

IdentityParams sampleIdentity(std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  auto g = [&] { return std::clamp(n01(rng), -2.5, 2.5); };
  const double size = g(), build = g(), sex = g();  // latent factors
  IdentityParams p;
  p.height = 0.035 * size + 0.01 * g();
  p.upperArm = 0.01 * size + 0.03 * g();
  p.forearm = 0.01 * size + 0.03 * g();
  p.thigh = 0.01 * size + 0.03 * g();
  p.shank = 0.01 * size + 0.03 * g();
  p.torso = 0.03 * g();
  p.neck = 0.05 * g();
  p.shoulderWidth = 0.07 * sex + 0.04 * g();
  p.hipWidth = -0.06 * sex + 0.04 * g();
  p.armGirth = 0.12 * build + 0.04 * sex + 0.04 * g();
  p.legGirth = 0.09 * build + 0.04 * g();
  p.chestGirth = 0.08 * build + 0.04 * sex + 0.03 * g();
  p.waistGirth = 0.12 * build + 0.04 * g();
  p.neckGirth = 0.05 * build + 0.03 * sex + 0.02 * g();
  p.muscle = 0.05 * sex + 0.06 * g();
  p.belly_m = std::max(0.0, 0.02 * build + 0.015 * g());
  p.fat_m = 0.004 * build + 0.002 * g();
  p.head = -0.01 * size + 0.03 * g();
  p.hand = 0.02 * size + 0.01 * sex + 0.03 * g();
  p.foot = 0.02 * size + 0.01 * sex + 0.03 * g();
  return p;
}

IdentityGenerator::IdentityGenerator(const Points& V, const Triangles& F, const Joints& joints,
                                     const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights)
    : V_(V), F_(F), joints_(joints), weights_(weights) {
  const int nj = static_cast<int>(joints.names.size());
  if (weights.rows() != V.rows() || weights.cols() != nj)
    throw Error("identities: skinning weights do not match the mesh and skeleton");
  auto child = [&](int j, const char* prefix) {
    for (int c = 0; c < nj; ++c)
      if (joints.parents[c] == j && startsWith(joints.names[c], prefix)) return c;
    return -1;
  };
  auto inHand = [&](int j) {
    for (int a = j; a >= 0; a = joints.parents[a])
      if (startsWith(joints.names[a], "wrist")) return true;
    return false;
  };
  roles_.resize(nj);
  using P = IdentityParams;
  for (int j = 0; j < nj; ++j) {
    const std::string& n = joints.names[j];
    JointRole& r = roles_[j];
    if (startsWith(n, "spine") || n == "neck") r.boneScale = &P::torso;
    if (n == "head") r.boneScale = &P::neck;
    if (startsWith(n, "clavicle") || startsWith(n, "shoulder")) r.boneScale = &P::shoulderWidth;
    if (startsWith(n, "hip")) r.boneScale = &P::hipWidth;
    if (startsWith(n, "elbow")) r.boneScale = &P::upperArm;
    if (startsWith(n, "wrist")) r.boneScale = &P::forearm;
    if (startsWith(n, "knee")) r.boneScale = &P::thigh;
    if (startsWith(n, "ankle")) r.boneScale = &P::shank;
    if (startsWith(n, "toes")) r.boneScale = &P::foot;
    if (inHand(j) && !startsWith(n, "wrist")) r.boneScale = &P::hand;
    if (n == "jaw" || startsWith(n, "eye")) r.boneScale = &P::head;

    if (startsWith(n, "shoulder")) {
      r.axisChild = child(j, "elbow");
      r.alongScale = &P::upperArm;
      r.girth = &P::armGirth;
      r.muscle = true;
    } else if (startsWith(n, "elbow")) {
      r.axisChild = child(j, "wrist");
      r.alongScale = &P::forearm;
      r.girth = &P::armGirth;
      r.muscle = true;
    } else if (startsWith(n, "hip")) {
      r.axisChild = child(j, "knee");
      r.alongScale = &P::thigh;
      r.girth = &P::legGirth;
      r.muscle = true;
    } else if (startsWith(n, "knee")) {
      r.axisChild = child(j, "ankle");
      r.alongScale = &P::shank;
      r.girth = &P::legGirth;
      r.muscle = true;
    } else if (n == "spine1" || n == "spine2" || n == "pelvis") {
      r.axisChild = child(j, "spine");
      r.alongScale = &P::torso;
      r.girth = &P::waistGirth;
    } else if (n == "spine3") {
      r.axisChild = child(j, "neck");
      r.alongScale = &P::torso;
      r.girth = &P::chestGirth;
    } else if (n == "neck") {
      r.axisChild = child(j, "head");
      r.alongScale = &P::neck;
      r.girth = &P::neckGirth;
    } else if (startsWith(n, "clavicle")) {
      r.girth = &P::chestGirth;
    } else if (inHand(j)) {
      r.uniform = &P::hand;
    } else if (n == "head" || n == "jaw" || startsWith(n, "eye")) {
      r.uniform = &P::head;
    } else if (startsWith(n, "ankle") || startsWith(n, "toes")) {
      r.uniform = &P::foot;
    }
  }

  // Masks for the belly and for fat, from the template: the belly is a soft patch on the front of
  // the abdomen around the spine1 height; fat spreads over everything but hands, head and feet.
  const int n = static_cast<int>(V.rows());
  bellyMask_ = Eigen::VectorXd::Zero(n);
  fatMask_ = Eigen::VectorXd::Zero(n);
  int spine1 = -1;
  for (int j = 0; j < nj; ++j)
    if (joints.names[j] == "spine1") spine1 = j;
  Vec3 belly = Vec3::Zero();
  if (spine1 >= 0) {
    const double y = joints.rest(spine1, 1);
    double best = -1e9;
    for (int v = 0; v < n; ++v)
      if (std::abs(V(v, 0)) < 0.02 && std::abs(V(v, 1) - y) < 0.04 && V(v, 2) > best) {
        best = V(v, 2);
        belly = V.row(v).transpose();
      }
  }
  belly.x() = 0;  // on the midline, so the mask is mirror-symmetric
  for (int v = 0; v < n; ++v) {
    double torso = 0, limbsAndTrunk = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(weights, v); it; ++it) {
      const std::string& jn = joints.names[it.col()];
      if (jn == "pelvis" || startsWith(jn, "spine")) torso += it.value();
      if (!roles_[it.col()].uniform) limbsAndTrunk += it.value();
    }
    fatMask_[v] = limbsAndTrunk;
    if (spine1 < 0) continue;
    const Vec3 d = V.row(v).transpose() - belly;
    const double front = std::clamp((V(v, 2) - (belly.z() - 0.12)) / 0.08, 0.0, 1.0);
    bellyMask_[v] =
        torso * front *
        std::exp(-0.5 * (d.x() * d.x() / (0.12 * 0.12) + d.y() * d.y() / (0.11 * 0.11)));
  }
  floor_ = V.col(1).minCoeff();
}

Points IdentityGenerator::scaledJoints(const IdentityParams& p, double scale) const {
  const int nj = static_cast<int>(joints_.names.size());
  Points J(nj, 3);
  for (int j = 0; j < nj; ++j) {
    const int parent = joints_.parents[j];
    if (parent < 0) {
      J.row(j) = scale * joints_.rest.row(j);
      continue;
    }
    const double s = roles_[j].boneScale ? 1.0 + p.*(roles_[j].boneScale) : 1.0;
    J.row(j) = J.row(parent) + scale * s * (joints_.rest.row(j) - joints_.rest.row(parent));
  }
  return J;
}

IdentityGenerator::Identity IdentityGenerator::make(const IdentityParams& p) const {
  const double scale = std::exp(p.height);
  const Points J = scaledJoints(p, scale);
  const int nj = static_cast<int>(joints_.names.size());
  // Per joint: the region's linear map about its rest joint, x -> J'_j + scale * S_j (x - J_j).
  std::vector<Vec3> axis(nj, Vec3::Zero());
  std::vector<double> length(nj, 0.0);
  for (int j = 0; j < nj; ++j)
    if (roles_[j].axisChild >= 0) {
      const Vec3 d = (joints_.rest.row(roles_[j].axisChild) - joints_.rest.row(j)).transpose();
      length[j] = d.norm();
      axis[j] = d / length[j];
    }
  Points out(V_.rows(), 3);
  for (int v = 0; v < weights_.outerSize(); ++v) {
    const Vec3 x = V_.row(v).transpose();
    Vec3 y = Vec3::Zero();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(weights_, v); it; ++it) {
      const int j = static_cast<int>(it.col());
      const JointRole& r = roles_[j];
      const Vec3 c = joints_.rest.row(j).transpose();
      const Vec3 d = x - c;
      Vec3 mapped = d;
      if (r.uniform) {
        mapped = (1.0 + p.*(r.uniform)) * d;
      } else if (r.axisChild >= 0) {
        const double along = d.dot(axis[j]);
        double girth = r.girth ? 1.0 + p.*(r.girth) : 1.0;
        if (r.muscle) {
          const double t = std::clamp(along / length[j], 0.0, 1.0);
          const double bump = std::sin(std::numbers::pi * t);
          girth += p.muscle * bump * bump;
        }
        const double a = r.alongScale ? 1.0 + p.*(r.alongScale) : 1.0;
        mapped = a * along * axis[j] + girth * (d - along * axis[j]);
      } else if (r.girth) {
        mapped = (1.0 + p.*(r.girth)) * d;
      }
      y += it.value() * (J.row(j).transpose() + scale * mapped);
    }
    out.row(v) = y.transpose();
  }
  const Points N = vertexNormals(out, F_);
  for (Eigen::Index v = 0; v < out.rows(); ++v)
    out.row(v) += (p.belly_m * bellyMask_[v] + p.fat_m * fatMask_[v]) * N.row(v);
  const double lift = floor_ - out.col(1).minCoeff();
  out.col(1).array() += lift;
  Identity id{std::move(out), J};
  id.joints.col(1).array() += lift;
  return id;
}

}  // namespace panoman
