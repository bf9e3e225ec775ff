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

/// The map for the file's naming: the CMU convention (01_01.bvh: Hips, LeftUpLeg, LowerBack, ...)
/// or the Boxing_Toes convention (Ab, Chest, LeftCollar, ...). Throws Error naming `source` and
/// the first BVH joint the chosen map does not cover.
RetargetMap retargetMapFor(const BvhMotion& motion, const std::string& source);

class Retargeter {
 public:
  /// Throws Error naming `source` if a map entry names a joint that is in neither skeleton.
  Retargeter(const BvhMotion& motion, const Joints& joints, const RetargetMap& map,
             const std::string& source);
  /// Local rotations (rest-world axes, identity = the template's rest) for one frame.
  SkeletonPose pose(int frame) const;

 private:
  const BvhMotion& motion_;
  const Joints& joints_;
  std::vector<int> bvhOf_;         ///< per template joint: mapped BVH joint or -1
  std::vector<int> rotationFrom_;  ///< per template joint: BVH joint whose rotation it takes, or -1
  std::vector<Eigen::Matrix3d> correction_;  ///< per template joint: rest-bone correction C_j
};

}  // namespace panoman
