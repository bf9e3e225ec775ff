#pragma once
// Body poses sampled within joint limits and hand gestures sampled around natural poses
// (MANO-style: named gestures plus Gaussian noise on finger angles), as local joint rotations of
// the template skeleton. Axes come from the rest skeleton itself (bone directions, the plane of
// the arm, the palm), so they follow any identity.

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "core/rig/skinning.h"

namespace panoman {

/// A joint's anatomical frame in rest-pose world axes: `twist` along its bone, `flex` the axis
/// of its main bending (the hinge of elbow, knee and finger joints), `side` the third axis.
struct JointFrame {
  Eigen::Vector3d twist, flex, side;
};

/// Frames of every joint of `joints` (names as in assets/skeleton.json). Joints without a child
/// take their parent's frame.
std::vector<JointFrame> anatomicalFrames(const Joints& joints);

/// Local rotations (rest-world axes) as a #J by 3 axis-angle array (rad): the theta labels.
Eigen::MatrixXd poseToAxisAngle(const SkeletonPose& pose);
SkeletonPose axisAngleToPose(const Eigen::MatrixXd& theta);

/// A body pose within joint limits: spine, neck, head, clavicles, shoulders (including large
/// upper-arm twists), elbows (flexion and forearm twist up to 90 degrees), wrists, hips, knees,
/// ankles. Fingers, jaw and eyes stay at rest. `amount` in [0, 1] scales every range.
SkeletonPose sampleBodyPose(const Joints& joints, const std::vector<JointFrame>& frames,
                            std::mt19937_64& rng, double amount = 1.0);

/// The named gestures sampleHandPose draws from.
const std::vector<std::string>& handGestureNames();

/// One named gesture (handGestureNames()) on one hand, without noise: the finger joints of
/// `side` ("_l" or "_r") rotated, every other joint at rest. Throws Error for an unknown name or
/// side.
SkeletonPose handGesture(const Joints& joints, const std::vector<JointFrame>& frames,
                         const std::string& gesture, const std::string& side);

/// A hand gesture on both hands: one of handGestureNames() (the same for both hands or not) with
/// Gaussian noise of `noise_rad` on every finger angle. Body at rest.
SkeletonPose sampleHandPose(const Joints& joints, const std::vector<JointFrame>& frames,
                            std::mt19937_64& rng, double noise_rad = 0.12);

}  // namespace panoman
