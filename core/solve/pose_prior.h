#pragma once
// A pose prior for the joints no target sees, from the model's body training poses
// (PanoManModel::posePriorTheta). With the 127 feature points of the paper's Totalcapture setup
// the body's joints end at the ankles: nothing observes how the feet are turned. IK leaves such
// joints at the rest; but in captured motion the feet follow the legs (a walking foot is
// plantar-flexed with the knee bent), and the training data hold such motion.
//
// The estimate is a kernel-weighted k-nearest-neighbour mean: the pose is described by the
// directions of the bones between the joints the targets do observe (unit vectors in the root
// joint's frame, so bone lengths and the body's heading do not matter), the nearest training
// poses by that description vote with their rotations of the unobserved joints (axis-angle,
// weights exp(-d^2 / d_k^2)), and the mean is shrunk towards the rest where the neighbours
// disagree (James-Stein-like: by the variance of their mean over its squared size). Where the
// training poses move a joint independently of the rest of the body — the synthetic poses
// sampled within joint limits — the neighbours disagree and the rest stays; where motion
// capture couples it, the neighbours agree.
#include <vector>

#include "core/model/model.h"
#include "core/solve/ik.h"

namespace panoman {

struct PosePriorOptions {
  int neighbours = 96;  ///< k; 0: no prior (the joints stay where IK left them)
  /// Strength of the shrinkage towards the rest (0: the plain weighted mean). The mean m of the
  /// neighbours' rotations is scaled by max(0, 1 - shrink var / (n |m|^2)), var their weighted
  /// variance and n their effective number; at 100 and about 50 effective neighbours, a joint
  /// turns only where the mean is larger than about 1.4 times the neighbours' spread.
  double shrink = 100.0;
};

/// Bone-direction description of a pose: for each joint of `observed` but the first (the root
/// of the description, which must be an ancestor of all others), the unit direction from its
/// nearest ancestor in `observed` to it, in the first joint's posed frame; 3 entries each.
/// Zero-length bones give zeros; no joints, an empty vector. Throws Error for an index out of
/// range or a first joint that is not an ancestor of the others.
Eigen::VectorXd poseDescription(const Joints& joints, const SkeletonPose& pose,
                                const std::vector<int>& observed);

/// Sets the local rotations (pose.local and theta) of `unobserved` joints in `result` to the
/// prior's estimate for the pose that `observed` joints describe (poseDescription; observed[0]
/// = 0, the root). Returns how many joints it set: 0 when the model has no pose prior, k is 0,
/// or fewer than two joints are observed.
int applyPosePrior(const PanoManModel& model, const std::vector<int>& observed,
                   const std::vector<int>& unobserved, IkResult& result,
                   const PosePriorOptions& options = {});

}  // namespace panoman
