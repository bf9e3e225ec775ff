#include "core/rig/pose_sampler.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/base/error.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

bool startsWith(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Mat3 rot(double angle, const Vec3& axis) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

struct Index {
  const Joints& joints;
  int operator()(const std::string& name) const {
    for (size_t j = 0; j < joints.names.size(); ++j)
      if (joints.names[j] == name) return static_cast<int>(j);
    return -1;
  }
  Vec3 at(const std::string& name) const {
    const int j = (*this)(name);
    if (j < 0) throw Error("skeleton: joint '" + name + "' is missing");
    return joints.rest.row(j).transpose();
  }
};

const char* kFingers[] = {"thumb", "index", "middle", "ring", "pinky"};

}  // namespace

std::vector<JointFrame> anatomicalFrames(const Joints& joints) {
  const int nj = static_cast<int>(joints.names.size());
  const Index idx{joints};
  std::vector<JointFrame> frames(nj);
  const Vec3 lateral = (idx.at("hip_l") - idx.at("hip_r")).normalized();  // to the left
  auto mainChild = [&](int j) {
    const std::string& n = joints.names[j];
    std::string want;
    if (n == "pelvis") want = "spine1";
    if (n == "spine3") want = "neck";
    if (startsWith(n, "wrist")) want = "middle1" + n.substr(5);
    int first = -1;
    for (int c = 0; c < nj; ++c)
      if (joints.parents[c] == j) {
        if (joints.names[c] == want) return c;
        if (first < 0) first = c;
      }
    return first;
  };
  for (int j = 0; j < nj; ++j) {
    const std::string& n = joints.names[j];
    const int c = mainChild(j);
    JointFrame& f = frames[j];
    if (c >= 0) {
      f.twist = (joints.rest.row(c) - joints.rest.row(j)).transpose().normalized();
    } else if (joints.parents[j] >= 0) {
      f.twist = frames[joints.parents[j]].twist;
    } else {
      f.twist = Vec3::UnitY();
    }
    const std::string side = endsWith(n, "_l") ? "_l" : (endsWith(n, "_r") ? "_r" : "");
    const bool arm = startsWith(n, "shoulder") || startsWith(n, "elbow") ||
                     startsWith(n, "wrist") || startsWith(n, "clavicle");
    bool finger = false;
    for (const char* k : kFingers) finger |= startsWith(n, k);
    if (arm && !side.empty()) {
      // The elbow's hinge: rotating the forearm about it increases flexion.
      const Vec3 upper = idx.at("elbow" + side) - idx.at("shoulder" + side);
      const Vec3 fore = idx.at("wrist" + side) - idx.at("elbow" + side);
      f.flex = upper.cross(fore).normalized();
    } else if (finger && !side.empty()) {
      // Palm normal (out of the palm); a finger flexes by turning towards it.
      const double s = side == "_l" ? 1.0 : -1.0;
      const Vec3 palm = s * (idx.at("index1" + side) - idx.at("pinky1" + side))
                                .cross(idx.at("middle1" + side) - idx.at("wrist" + side))
                                .normalized();
      f.flex = f.twist.cross(palm).normalized();
    } else {
      f.flex = lateral;  // forward bending of the trunk, knee flexion (about +x)
    }
    // Make flex orthogonal to twist.
    f.flex = (f.flex - f.flex.dot(f.twist) * f.twist).normalized();
    f.side = f.twist.cross(f.flex);
  }
  return frames;
}

Eigen::MatrixXd poseToAxisAngle(const SkeletonPose& pose) {
  Eigen::MatrixXd theta(pose.local.size(), 3);
  for (size_t j = 0; j < pose.local.size(); ++j) {
    const Eigen::AngleAxisd aa(pose.local[j]);
    theta.row(static_cast<Eigen::Index>(j)) = (aa.angle() * aa.axis()).transpose();
  }
  return theta;
}

SkeletonPose axisAngleToPose(const Eigen::MatrixXd& theta) {
  SkeletonPose pose;
  pose.local.resize(theta.rows());
  for (Eigen::Index j = 0; j < theta.rows(); ++j) {
    const Vec3 w = theta.row(j).transpose();
    const double a = w.norm();
    pose.local[j] = a > 0 ? rot(a, w / a) : Mat3::Identity();
  }
  return pose;
}

SkeletonPose sampleBodyPose(const Joints& joints, const std::vector<JointFrame>& frames,
                            std::mt19937_64& rng, double amount) {
  const int nj = static_cast<int>(joints.names.size());
  SkeletonPose pose;
  pose.local.assign(nj, Mat3::Identity());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto u = [&](double lo, double hi) { return amount * (lo + (hi - lo) * unit(rng)); };
  const Vec3 up = Vec3::UnitY(), front = Vec3::UnitZ(), left = Vec3::UnitX();
  for (int j = 0; j < nj; ++j) {
    const std::string& n = joints.names[j];
    const JointFrame& f = frames[j];
    const double s = endsWith(n, "_r") ? -1.0 : 1.0;  // mirror for the right side
    Mat3& R = pose.local[j];
    if (startsWith(n, "spine")) {
      R = rot(u(-0.12, 0.18), left) * rot(u(-0.1, 0.1), front) * rot(u(-0.15, 0.15), up);
    } else if (n == "neck" || n == "head") {
      R = rot(u(-0.3, 0.35), left) * rot(u(-0.25, 0.25), front) * rot(u(-0.45, 0.45), up);
    } else if (startsWith(n, "clavicle")) {
      R = rot(s * u(-0.1, 0.25), front) * rot(u(-0.15, 0.15), up);
    } else if (startsWith(n, "shoulder")) {
      // Abduction (raise sideways), flexion (raise forwards), and a large upper-arm twist.
      R = rot(s * u(-0.45, 1.7), front) * rot(-u(-0.7, 1.6), left) * rot(u(-1.4, 1.4), f.twist);
    } else if (startsWith(n, "elbow")) {
      // The rest elbow is bent about 38 degrees: -0.6 straightens it.
      R = rot(u(-0.6, 1.9), f.flex) * rot(u(-1.57, 1.57), f.twist);
    } else if (startsWith(n, "wrist")) {
      R = rot(u(-0.9, 0.9), f.flex) * rot(u(-0.3, 0.3), f.side) * rot(u(-0.2, 0.2), f.twist);
    } else if (startsWith(n, "hip")) {
      R = rot(s * u(-0.15, 0.6), front) * rot(-u(-0.4, 1.5), left) * rot(s * u(-0.5, 0.5), up);
    } else if (startsWith(n, "knee")) {
      R = rot(u(0.0, 2.0), left) * rot(u(-0.15, 0.15), up);
    } else if (startsWith(n, "ankle")) {
      R = rot(u(-0.5, 0.5), left) * rot(s * u(-0.25, 0.25), front);
    } else if (startsWith(n, "toes")) {
      R = rot(u(-0.4, 0.3), left);
    }
  }
  return pose;
}

const std::vector<std::string>& handGestureNames() {
  static const std::vector<std::string> names = {"relaxed", "fist",   "point", "pinch",
                                                 "ok",      "spread", "claw"};
  return names;
}

namespace {

/// Flexion of the three joints of each finger (thumb, index, middle, ring, pinky) and spread.
struct Gesture {
  double flex[5][3];
  double spread;
};

Gesture gesture(const std::string& name) {
  const Gesture relaxed{
      {{0.15, 0.2, 0.2}, {0.3, 0.4, 0.3}, {0.35, 0.45, 0.3}, {0.4, 0.5, 0.35}, {0.45, 0.55, 0.4}},
      0.05};
  if (name == "fist")
    return {{{0.5, 0.7, 0.7}, {1.45, 1.6, 1.0}, {1.5, 1.6, 1.0}, {1.5, 1.6, 1.0}, {1.5, 1.6, 1.0}},
            0.0};
  if (name == "point")
    return {
        {{0.5, 0.6, 0.5}, {0.05, 0.05, 0.05}, {1.5, 1.6, 1.0}, {1.5, 1.6, 1.0}, {1.5, 1.6, 1.0}},
        0.0};
  if (name == "pinch")
    return {{{0.55, 0.45, 0.45},
             {0.65, 0.75, 0.4},
             {0.45, 0.5, 0.3},
             {0.45, 0.55, 0.35},
             {0.5, 0.6, 0.4}},
            0.05};
  if (name == "ok")
    return {
        {{0.5, 0.55, 0.6}, {0.75, 1.0, 0.6}, {0.1, 0.1, 0.05}, {0.15, 0.1, 0.05}, {0.2, 0.15, 0.1}},
        0.15};
  if (name == "spread")
    return {{{-0.1, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}},
            0.3};
  if (name == "claw")
    return {
        {{0.3, 0.6, 0.6}, {0.1, 1.2, 1.0}, {0.1, 1.25, 1.0}, {0.1, 1.25, 1.0}, {0.1, 1.25, 1.0}},
        0.15};
  return relaxed;
}

}  // namespace

SkeletonPose handGesture(const Joints& joints, const std::vector<JointFrame>& frames,
                         const std::string& name, const std::string& side) {
  const auto& names = handGestureNames();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw Error("hand gesture: unknown gesture '" + name + "'");
  if (side != "_l" && side != "_r") throw Error("hand gesture: side must be _l or _r");
  const int nj = static_cast<int>(joints.names.size());
  const Index idx{joints};
  SkeletonPose pose;
  pose.local.assign(nj, Mat3::Identity());
  // As sampleHandPose with no noise.
  const Gesture g = gesture(name);
  const Vec3 middle = idx.at("middle1" + side);
  for (int k = 0; k < 5; ++k) {
    const Vec3 base = idx.at(std::string(kFingers[k]) + "1" + side);
    for (int level = 0; level < 3; ++level) {
      const int j = idx(std::string(kFingers[k]) + std::to_string(level + 1) + side);
      if (j < 0) continue;
      const JointFrame& f = frames[j];
      Mat3 R = rot(g.flex[k][level], f.flex);
      if (level == 0 && k != 2) {
        const Vec3 palm = f.flex.cross(f.twist);
        const double sign = palm.cross(f.twist).dot(base - middle) > 0 ? 1.0 : -1.0;
        R = rot(sign * g.spread, palm) * R;
      }
      pose.local[j] = R;
    }
  }
  return pose;
}

SkeletonPose sampleHandPose(const Joints& joints, const std::vector<JointFrame>& frames,
                            std::mt19937_64& rng, double noise_rad) {
  const int nj = static_cast<int>(joints.names.size());
  const Index idx{joints};
  SkeletonPose pose;
  pose.local.assign(nj, Mat3::Identity());
  std::normal_distribution<double> noise(0.0, noise_rad);
  std::uniform_int_distribution<size_t> pick(0, handGestureNames().size() - 1);
  for (const std::string side : {"_l", "_r"}) {
    const Gesture g = gesture(handGestureNames()[pick(rng)]);
    const Vec3 middle = idx.at("middle1" + side);
    for (int k = 0; k < 5; ++k) {
      const Vec3 base = idx.at(std::string(kFingers[k]) + "1" + side);
      for (int level = 0; level < 3; ++level) {
        const int j = idx(std::string(kFingers[k]) + std::to_string(level + 1) + side);
        if (j < 0) continue;
        const JointFrame& f = frames[j];
        const double flex = std::clamp(g.flex[k][level] + noise(rng), -0.25, 1.85);
        Mat3 R = rot(flex, f.flex);
        if (level == 0) {
          // Spread about the palm normal (f.side for a finger frame), away from the middle finger.
          const Vec3 palm = f.flex.cross(f.twist);
          const Vec3 away = (base - middle);
          const double sign = palm.cross(f.twist).dot(away) > 0 ? 1.0 : -1.0;
          const double spread = k == 2 ? noise(rng) * 0.5 : sign * (g.spread + noise(rng) * 0.5);
          R = rot(spread, palm) * R;
        }
        pose.local[j] = R;
      }
    }
  }
  return pose;
}

}  // namespace panoman
