#include "core/rig/retarget.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "core/base/error.h"

namespace panoman {
namespace {

RetargetMap cmuMap() {
  RetargetMap m = {{"Hips", "pelvis"},   {"LowerBack", "spine1"}, {"Spine", "spine2"},
                   {"Spine1", "spine3"}, {"Neck", "neck"},        {"Neck1", ""},
                   {"Head", "head"}};
  for (const auto& [side, s] : {std::pair{"Left", "_l"}, std::pair{"Right", "_r"}}) {
    const std::string S = side, L = std::string(side).substr(0, 1);
    for (const auto& e : RetargetMap{{S + "Shoulder", "clavicle"},
                                     {S + "Arm", "shoulder"},
                                     {S + "ForeArm", "elbow"},
                                     {S + "Hand", "wrist"},
                                     {S + "FingerBase", ""},
                                     {L + "Fingers", ""},
                                     {L + "Thumb", ""},
                                     {L + "HipJoint", ""},
                                     {S + "UpLeg", "hip"},
                                     {S + "Leg", "knee"},
                                     {S + "Foot", "ankle"},
                                     {S + "ToeBase", "toes"}})
      m.emplace_back(e.first, e.second.empty() ? "" : e.second + s);
  }
  return m;
}

RetargetMap boxingMap() {
  RetargetMap m = {{"Hips", "pelvis"},
                   {"Ab", "spine1"},
                   {"Chest", "spine3"},
                   {"Neck", "neck"},
                   {"Head", "head"}};
  for (const auto& [side, s] : {std::pair{"Left", "_l"}, std::pair{"Right", "_r"}}) {
    const std::string S = side;
    for (const auto& e : RetargetMap{{S + "Collar", "clavicle"},
                                     {S + "Shoulder", "shoulder"},
                                     {S + "Elbow", "elbow"},
                                     {S + "Wrist", "wrist"},
                                     {S + "Hip", "hip"},
                                     {S + "Knee", "knee"},
                                     {S + "Ankle", "ankle"},
                                     {S + "Toes", "toes"}})
      m.emplace_back(e.first, e.second + s);
  }
  return m;
}

/// The smallest rotation taking unit vector a onto unit vector b.
Eigen::Matrix3d minimalRotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

}  // namespace

RetargetMap retargetMapFor(const BvhMotion& motion, const std::string& source) {
  const RetargetMap map = motion.jointIndex("LowerBack") >= 0 ? cmuMap() : boxingMap();
  for (const BvhJoint& j : motion.joints) {
    const bool known =
        std::any_of(map.begin(), map.end(), [&](const auto& e) { return e.first == j.name; });
    if (!known)
      throw Error(
          source + ": BVH joint '" + j.name +
          "' cannot be mapped to the template skeleton (known: CMU and Boxing_Toes naming)");
  }
  return map;
}

Retargeter::Retargeter(const BvhMotion& motion, const Joints& joints, const RetargetMap& map,
                       const std::string& source)
    : motion_(motion), joints_(joints) {
  const int nj = static_cast<int>(joints.names.size());
  bvhOf_.assign(nj, -1);
  for (const auto& [bvhName, ours] : map) {
    if (ours.empty()) continue;
    const int b = motion.jointIndex(bvhName);
    const auto it = std::find(joints.names.begin(), joints.names.end(), ours);
    if (b < 0 || it == joints.names.end())
      throw Error(source + ": cannot map BVH joint '" + bvhName + "' to template joint '" + ours +
                  "'");
    bvhOf_[it - joints.names.begin()] = b;
  }
  const BvhPose rest = forwardKinematics(motion, -1);
  rotationFrom_.assign(nj, -1);
  correction_.assign(nj, Eigen::Matrix3d::Identity());
  for (int j = 0; j < nj; ++j) {
    const int b = bvhOf_[j];
    const int p = joints.parents[j];
    if (b < 0) continue;
    rotationFrom_[j] = b;
    if (p >= 0) correction_[j] = correction_[p];
    if (p < 0) continue;  // the root's orientation is dropped
    // A mapped child gives a bone to match: ours j -> c against the BVH's b -> b(c).
    for (int c = 0; c < nj; ++c) {
      if (joints.parents[c] != j || bvhOf_[c] < 0) continue;
      const int bc = bvhOf_[c];
      const Eigen::Vector3d d = (rest.positions.row(bc) - rest.positions.row(b)).transpose();
      const Eigen::Vector3d a = (joints.rest.row(c) - joints.rest.row(j)).transpose();
      if (d.norm() < 1e-9 || a.norm() < 1e-9) continue;  // zero-length BVH helper: keep C_parent
      correction_[j] = minimalRotation(a.normalized(), d.normalized());
      rotationFrom_[j] = motion.joints[bc].parent;
      break;
    }
  }
}

SkeletonPose Retargeter::pose(int frame) const {
  const int nj = static_cast<int>(joints_.names.size());
  const BvhPose bvh = forwardKinematics(motion_, frame);
  // Global rotations of the template's joints, relative to its rest pose.
  std::vector<Eigen::Matrix3d> R(nj);
  for (int j = 0; j < nj; ++j) {
    const int p = joints_.parents[j];
    if (rotationFrom_[j] >= 0) {
      // Our rest bone a, turned by C_j onto the BVH rest bone d, then by the BVH's rotation G:
      // R_j a = G d, so R_j = G C_j.
      R[j] = bvh.rotations[rotationFrom_[j]] * correction_[j];
    } else {
      R[j] = p >= 0 ? R[p] : Eigen::Matrix3d::Identity();
    }
  }
  // Drop the root orientation, then express each rotation in its parent's.
  const Eigen::Matrix3d unroot = R[0].transpose();
  SkeletonPose pose;
  pose.local.resize(nj);
  for (int j = 0; j < nj; ++j) R[j] = unroot * R[j];
  for (int j = 0; j < nj; ++j) {
    const int p = joints_.parents[j];
    pose.local[j] = p >= 0 ? Eigen::Matrix3d(R[p].transpose() * R[j]) : Eigen::Matrix3d::Identity();
  }
  return pose;
}

}  // namespace panoman
