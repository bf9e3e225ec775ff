#pragma once
// Joint angles as an artist sets them: three rotations in degrees in each joint's own frame,
// within anatomical limits, and the conversion to and from the rest-relative rotations the rig
// poses with (SkeletonPose, core/rig/skinning.h).
//
// The frame of a joint (columns of JointAxes::axes, rest-pose world axes):
//   x  the flexion axis of anatomicalFrames (core/rig/pose_sampler.h): the hinge of the elbow,
//      knee and finger joints; the body's left-right axis for the trunk, neck, hips and feet;
//   y  along the bone, towards the joint's main child (the twist axis);
//   z  x cross y (sideways bending: abduction, side bend, finger spread).
// The rotation of angles (x, y, z) is R = A Rx(x) Rz(z) Ry(y) A^T with A = axes: the bone is
// twisted first, then swung sideways, then flexed. On the character's right side (names ending
// in _r) y and z are negated, so the same three numbers on the left and the right joint give
// mirror-image poses, and both sides share one set of limits.

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/rig/skinning.h"

namespace panoman {

/// One joint's frame and limits.
struct JointAxes {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns x, y, z (rest-world axes)
  Eigen::Vector3d lower_deg = Eigen::Vector3d::Constant(-180);  ///< per angle x, y, z
  Eigen::Vector3d upper_deg = Eigen::Vector3d::Constant(180);
};

/// The frames and limits of every joint of `joints` (names as in assets/skeleton.json; joints of
/// other names get the trunk's frame and +-180 degrees). The root (joint 0) is unlimited: it is
/// the body's orientation.
std::vector<JointAxes> jointAxes(const Joints& joints);

/// R = A Rx(x) Rz(z) Ry(y) A^T for angles (x, y, z) in degrees.
Eigen::Matrix3d rotationFromAngles(const JointAxes& axes, const Eigen::Vector3d& degrees);

/// The angles (degrees) of a rotation: the inverse of rotationFromAngles, z in [-90, 90], x and y
/// in (-180, 180]. At z = +-90 (gimbal lock) x takes the whole turn and y is 0.
Eigen::Vector3d anglesFromRotation(const JointAxes& axes, const Eigen::Matrix3d& R);

/// `degrees` limited to the joint's range.
Eigen::Vector3d clampToLimits(const JointAxes& axes, const Eigen::Vector3d& degrees);

/// Per joint: the index of the joint of the other side (name with _l and _r swapped), or the
/// joint itself for a joint on the midline or without a partner.
std::vector<int> jointMirrorMap(const std::vector<std::string>& names);

/// The rotation mirrored through the plane x = 0: M R M with M = diag(-1, 1, 1).
Eigen::Matrix3d mirrorRotation(const Eigen::Matrix3d& R);

/// The mirror-image pose: joint j takes the mirrored rotation of its partner (jointMirrorMap),
/// the root translation its x negated. For a skeleton that is itself mirror-symmetric the
/// posed joints are the mirror images of `pose`'s, and mirroring twice gives `pose` back
/// exactly (up to rounding). Throws Error if pose and names differ in length.
SkeletonPose mirrorSkeletonPose(const SkeletonPose& pose, const std::vector<std::string>& names);

/// Angles by joint name (degrees), applied on top of `base` (the rest when empty): each named
/// joint's rotation is replaced by rotationFromAngles of its clamped angles. Throws Error naming
/// the joint if a name is unknown or an angle is not finite.
SkeletonPose poseFromAngles(const Joints& joints, const std::vector<JointAxes>& axes,
                            const std::map<std::string, Eigen::Vector3d>& degrees,
                            const SkeletonPose& base = {});

/// Parses "NAME=x,y,z" (degrees) as `panoman pose --joint` takes it. Throws Error starting with
/// `where` for a malformed item (the name is not checked here).
std::pair<std::string, Eigen::Vector3d> parseJointAngles(const std::string& item,
                                                         const std::string& where);

}  // namespace panoman
