#pragma once
// Retargeting BVH motion capture to the template skeleton by joint-name maps: each mapped bone
// of ours takes the world-space rotation of its BVH counterpart relative to the BVH rest pose
// (a T-pose), after a fixed correction that turns our rest bone (the template's A-pose) onto the
// BVH rest bone. Root orientation and translation are dropped: the dataset needs body shapes,
// and RL / RA do not see rigid motions.

#include <string>
#include <utility>
#include <vector>

#include "core/io/bvh.h"
#include "core/rig/skinning.h"

namespace panoman {

/// BVH joint name -> template joint name; an empty target means "ignore this BVH joint" (zero-
/// length helpers, coarse finger joints).
using RetargetMap = std::vector<std::pair<std::string, std::string>>;

/// The map for the file's naming: the CMU convention (01_01.bvh: Hips, LeftUpLeg, LowerBack, ...),
/// the Boxing_Toes convention (Ab, Chest, LeftCollar, ...) or MakeHuman's default skeleton
/// (root, spine05 .. spine01, upperarm01.L, lowerarm01.L, finger1-1.L, ...; its other bones, the
/// twist and face bones, are ignored). Throws Error naming `source` and the first BVH joint the
/// chosen map does not cover.
RetargetMap retargetMapFor(const BvhMotion& motion, const std::string& source);

/// The rotation taking the file's axes to the template's (Y up, facing +z, its left at +x): the
/// identity for Y-up files (CMU, Boxing_Toes), (x, y, z) -> (x, z, -y) for MakeHuman's Z-up BVHs
/// (they face -y with their left at +x), told by MakeHuman's joint names.
Eigen::Matrix3d bvhAxesFor(const BvhMotion& motion);

class Retargeter {
 public:
  /// Throws Error naming `source` if a map entry names a joint that is in neither skeleton.
  ///   axes  the file's axes to the template's (bvhAxesFor)
  Retargeter(const BvhMotion& motion, const Joints& joints, const RetargetMap& map,
             const std::string& source, const Eigen::Matrix3d& axes = Eigen::Matrix3d::Identity());
  /// Local rotations (rest-world axes, identity = the template's rest) for one frame.
  SkeletonPose pose(int frame) const;
  /// What pose() drops, for motion exports: the root joint's world rotation at `frame` (the
  /// template's axes, identity when the clip's root is as at its rest) and the BVH root's
  /// position (the template's axes, in metres by metresPerUnit).
  Eigen::Matrix3d rootRotation(int frame) const;
  Eigen::Vector3d rootPosition(int frame) const;
  /// Metres per file unit that make the clip's legs (hip to ankle, both sides) as long as the
  /// template's: the scale at which its root travels as our body's stride would.
  double metresPerUnit() const { return metresPerUnit_; }

 private:
  const BvhMotion& motion_;
  const Joints& joints_;
  Eigen::Matrix3d axes_;
  double metresPerUnit_ = 1;
  std::vector<int> bvhOf_;         ///< per template joint: mapped BVH joint or -1
  std::vector<int> rotationFrom_;  ///< per template joint: BVH joint whose rotation it takes, or -1
  std::vector<Eigen::Matrix3d> correction_;  ///< per template joint: rest-bone correction C_j
};

}  // namespace panoman
