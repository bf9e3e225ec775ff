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

/// MakeHuman's default skeleton: a bone's head is the joint it turns about, so each bone maps to
/// the template joint at its head (as core/rig/mh_body.cpp's anatomy, pelvis at the root).
RetargetMap makeHumanMap(const BvhMotion& motion) {
  RetargetMap m = {{"root", "pelvis"},    {"spine03", "spine1"}, {"spine02", "spine2"},
                   {"spine01", "spine3"}, {"neck01", "neck"},    {"head", "head"}};
  for (const auto& [side, s] : {std::pair{".L", "_l"}, std::pair{".R", "_r"}}) {
    const std::string S = side;
    for (const auto& e : RetargetMap{{"clavicle", "clavicle"},
                                     {"upperarm01", "shoulder"},
                                     {"lowerarm01", "elbow"},
                                     {"wrist", "wrist"},
                                     {"upperleg01", "hip"},
                                     {"lowerleg01", "knee"},
                                     {"foot", "ankle"},
                                     {"toe3-1", "toes"}})
      m.emplace_back(e.first + S, e.second + s);
    static const char* const fingers[5] = {"thumb", "index", "middle", "ring", "pinky"};
    for (int f = 0; f < 5; ++f)
      for (int k = 1; k <= 3; ++k)
        m.emplace_back("finger" + std::to_string(f + 1) + "-" + std::to_string(k) + S,
                       fingers[f] + std::to_string(k) + s);
  }
  // Every other bone (twist, metacarpal, toe, face and tongue bones) is ignored.
  for (const BvhJoint& j : motion.joints)
    if (std::none_of(m.begin(), m.end(), [&](const auto& e) { return e.first == j.name; }))
      m.emplace_back(j.name, "");
  // The mapped bones the file lacks (tpose.bvh and benchmark.bvh have them all) are left out.
  std::erase_if(m, [&](const auto& e) { return motion.jointIndex(e.first) < 0; });
  return m;
}

bool isMakeHuman(const BvhMotion& motion) {
  return motion.jointIndex("spine05") >= 0 && motion.jointIndex("root") >= 0;
}

/// Length of the chain of template joints from `from` up to `to` (an ancestor of from), -1 when
/// a joint is missing or `to` is not an ancestor.
double chainLength(const Points& P, const std::vector<int>& parents, int from, int to) {
  double length = 0;
  for (int j = from; j != to; j = parents[static_cast<std::size_t>(j)]) {
    if (j < 0 || parents[static_cast<std::size_t>(j)] < 0) return -1;
    length += (P.row(j) - P.row(parents[static_cast<std::size_t>(j)])).norm();
  }
  return length;
}

/// The smallest rotation taking unit vector a onto unit vector b.
Eigen::Matrix3d minimalRotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

}  // namespace

Eigen::Matrix3d bvhAxesFor(const BvhMotion& motion) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  if (isMakeHuman(motion)) A << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return A;
}

RetargetMap retargetMapFor(const BvhMotion& motion, const std::string& source) {
  const RetargetMap map = isMakeHuman(motion)                   ? makeHumanMap(motion)
                          : motion.jointIndex("LowerBack") >= 0 ? cmuMap()
                                                                : boxingMap();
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
                       const std::string& source, const Eigen::Matrix3d& axes)
    : motion_(motion), joints_(joints), axes_(axes) {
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
  BvhPose rest = forwardKinematics(motion, -1);
  rest.positions = rest.positions * axes_.transpose();  // rows: p' = A p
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
  // The scale of the root's travel: our legs against the clip's (hip to ankle).
  double ours = 0, theirs = 0;
  for (const char* side : {"_l", "_r"}) {
    const auto find = [&](const std::string& name) {
      const auto it = std::find(joints.names.begin(), joints.names.end(), name + side);
      return it == joints.names.end() ? -1 : static_cast<int>(it - joints.names.begin());
    };
    const int ankle = find("ankle"), hip = find("hip");
    if (ankle < 0 || hip < 0 || bvhOf_[ankle] < 0 || bvhOf_[hip] < 0) continue;
    const double a = chainLength(joints.rest, joints.parents, ankle, hip);
    // The BVH's chain from its ankle up to its hip joint, through its own parents.
    double b = 0;
    for (int k = bvhOf_[ankle]; k != bvhOf_[hip] && k >= 0;
         k = motion.joints[static_cast<std::size_t>(k)].parent)
      b += motion.joints[static_cast<std::size_t>(k)].offset.norm();
    if (a > 0 && b > 0) {
      ours += a;
      theirs += b;
    }
  }
  if (ours > 0 && theirs > 0) metresPerUnit_ = ours / theirs;
}

Eigen::Matrix3d Retargeter::rootRotation(int frame) const {
  const BvhPose bvh = forwardKinematics(motion_, frame);
  const int b = rotationFrom_.empty() ? -1 : rotationFrom_[0];
  return b < 0 ? Eigen::Matrix3d::Identity()
               : Eigen::Matrix3d(axes_ * bvh.rotations[static_cast<std::size_t>(b)] *
                                 axes_.transpose() * correction_[0]);
}

Eigen::Vector3d Retargeter::rootPosition(int frame) const {
  return metresPerUnit_ * (axes_ * rootTranslation(motion_, frame));
}

SkeletonPose Retargeter::pose(int frame) const {
  const int nj = static_cast<int>(joints_.names.size());
  BvhPose bvh = forwardKinematics(motion_, frame);
  for (Eigen::Matrix3d& G : bvh.rotations) G = axes_ * G * axes_.transpose();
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
