#include "core/rig/joint_angles.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>

#include "core/base/error.h"
#include "core/rig/pose_sampler.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kDeg = std::numbers::pi / 180.0;

bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }
bool endsWith(const std::string& s, const char* suffix) {
  const std::size_t n = std::char_traits<char>::length(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

struct Limits {
  const char* prefix;
  double lo[3], hi[3];  // x (flex), y (twist), z (side), degrees
};

// Anatomical ranges (degrees) in the joint frames of joint_angles.h, wide enough for the body
// poses the pose sampler draws (core/rig/pose_sampler.cpp) and the library's poses. Signs: a
// positive x bends the trunk, neck and head forwards, flexes elbows, knees and fingers, moves a
// hip backwards (so raising a thigh forwards is negative) and points the toes down.
const Limits kLimits[] = {
    {"spine", {-30, -35, -30}, {50, 35, 30}},
    {"neck", {-45, -60, -40}, {50, 60, 40}},
    {"head", {-45, -60, -40}, {50, 60, 40}},
    {"jaw", {-5, -10, -10}, {30, 10, 10}},
    {"eye", {-30, -5, -35}, {30, 5, 35}},
    {"clavicle", {-25, -20, -30}, {25, 20, 30}},
    {"shoulder", {-135, -100, -90}, {135, 100, 90}},
    {"elbow", {-40, -95, -10}, {145, 95, 10}},
    {"wrist", {-80, -30, -40}, {80, 30, 40}},
    {"thumb", {-30, -30, -45}, {90, 30, 45}},
    {"index", {-20, -15, -30}, {110, 15, 30}},
    {"middle", {-20, -15, -30}, {110, 15, 30}},
    {"ring", {-20, -15, -30}, {110, 15, 30}},
    {"pinky", {-20, -15, -35}, {110, 15, 35}},
    {"hip", {-125, -50, -45}, {40, 50, 45}},
    {"knee", {-5, -15, -5}, {150, 15, 5}},
    {"ankle", {-35, -25, -30}, {55, 25, 30}},
    {"toes", {-45, -5, -5}, {35, 5, 5}},
};

Mat3 rx(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rz(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

}  // namespace

std::vector<JointAxes> jointAxes(const Joints& joints) {
  const std::vector<JointFrame> frames = anatomicalFrames(joints);
  std::vector<JointAxes> out(frames.size());
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const std::string& n = joints.names[j];
    const Vec3 x = frames[j].flex, y = frames[j].twist;
    // Right side: y and z negated, a proper rotation still (det +1), the mirror image of the
    // left frame (header).
    const double s = endsWith(n, "_r") ? -1.0 : 1.0;
    out[j].axes.col(0) = x;
    out[j].axes.col(1) = s * y;
    out[j].axes.col(2) = s * x.cross(y);
    if (j == 0) continue;  // the root: the body's orientation, unlimited
    for (const Limits& l : kLimits)
      if (startsWith(n, l.prefix)) {
        out[j].lower_deg = Vec3(l.lo[0], l.lo[1], l.lo[2]);
        out[j].upper_deg = Vec3(l.hi[0], l.hi[1], l.hi[2]);
        break;
      }
  }
  return out;
}

Mat3 rotationFromAngles(const JointAxes& a, const Vec3& d) {
  return a.axes * rx(d.x() * kDeg) * rz(d.z() * kDeg) * ry(d.y() * kDeg) * a.axes.transpose();
}

Vec3 anglesFromRotation(const JointAxes& a, const Mat3& R) {
  // L = Rx(x) Rz(z) Ry(y): L(0,1) = -sin z, L(2,1) / L(1,1) = tan x, L(0,2) / L(0,0) = tan y.
  const Mat3 L = a.axes.transpose() * R * a.axes;
  const double sz = std::clamp(-L(0, 1), -1.0, 1.0);
  const double z = std::asin(sz);
  double x, y;
  if (std::abs(sz) < 1.0 - 1e-12) {
    x = std::atan2(L(2, 1), L(1, 1));
    y = std::atan2(L(0, 2), L(0, 0));
  } else {
    // cos z = 0: only x + y (or x - y) is defined; give it all to x.
    y = 0;
    x = std::atan2(-L(1, 2), L(2, 2));
  }
  return Vec3(x, y, z) / kDeg;
}

Vec3 clampToLimits(const JointAxes& a, const Vec3& d) {
  return d.cwiseMax(a.lower_deg).cwiseMin(a.upper_deg);
}

std::vector<int> jointMirrorMap(const std::vector<std::string>& names) {
  std::vector<int> map(names.size());
  for (std::size_t j = 0; j < names.size(); ++j) {
    map[j] = static_cast<int>(j);
    const std::string& n = names[j];
    std::string other;
    if (endsWith(n, "_l")) other = n.substr(0, n.size() - 2) + "_r";
    if (endsWith(n, "_r")) other = n.substr(0, n.size() - 2) + "_l";
    if (other.empty()) continue;
    const auto it = std::find(names.begin(), names.end(), other);
    if (it != names.end()) map[j] = static_cast<int>(it - names.begin());
  }
  return map;
}

Mat3 mirrorRotation(const Mat3& R) {
  const Eigen::DiagonalMatrix<double, 3> M(-1.0, 1.0, 1.0);
  return M * R * M;
}

SkeletonPose mirrorSkeletonPose(const SkeletonPose& pose, const std::vector<std::string>& names) {
  if (pose.local.size() != names.size())
    throw Error("mirror: the pose has " + std::to_string(pose.local.size()) +
                " joint rotations, the skeleton " + std::to_string(names.size()) + " joints");
  const std::vector<int> map = jointMirrorMap(names);
  SkeletonPose out;
  out.local.resize(pose.local.size());
  for (std::size_t j = 0; j < map.size(); ++j)
    out.local[j] = mirrorRotation(pose.local[static_cast<std::size_t>(map[j])]);
  out.rootTranslation = pose.rootTranslation;
  out.rootTranslation.x() = -out.rootTranslation.x();
  return out;
}

SkeletonPose poseFromAngles(const Joints& joints, const std::vector<JointAxes>& axes,
                            const std::map<std::string, Vec3>& degrees, const SkeletonPose& base) {
  SkeletonPose pose = base;
  if (pose.local.empty()) pose.local.assign(joints.names.size(), Mat3::Identity());
  if (pose.local.size() != joints.names.size() || axes.size() != joints.names.size())
    throw Error("joint angles: the pose, the frames and the skeleton differ in size");
  for (const auto& [name, d] : degrees) {
    const auto it = std::find(joints.names.begin(), joints.names.end(), name);
    if (it == joints.names.end()) throw Error("joint angles: unknown joint '" + name + "'");
    if (!d.allFinite()) throw Error("joint angles: " + name + ": angles must be finite");
    const auto j = static_cast<std::size_t>(it - joints.names.begin());
    pose.local[j] = rotationFromAngles(axes[j], clampToLimits(axes[j], d));
  }
  return pose;
}

std::pair<std::string, Vec3> parseJointAngles(const std::string& item, const std::string& where) {
  const auto eq = item.find('=');
  const std::string hint =
      where + " '" + item + "': expected NAME=x,y,z in degrees, e.g. " + "elbow_l=90,0,0";
  if (eq == std::string::npos || eq == 0) throw Error(hint);
  const std::string name = item.substr(0, eq);
  Vec3 d;
  const char* p = item.data() + eq + 1;
  const char* end = item.data() + item.size();
  for (int k = 0; k < 3; ++k) {
    double v = 0;
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc() || !std::isfinite(v)) throw Error(hint);
    d[k] = v;
    p = r.ptr;
    if (k < 2) {
      if (p == end || *p != ',') throw Error(hint);
      ++p;
    }
  }
  if (p != end) throw Error(hint);
  return {name, d};
}

}  // namespace panoman
