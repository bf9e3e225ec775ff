#pragma once
// A geometric limb articulation: bend a two-segment limb at its middle joint and twist its distal
// segment, with smooth blending. It stands in for a rig where one is not yet available — the
// benchmark pose of g (elbow bent 90 degrees, forearm twisted 90 degrees) and round-trip tests on
// the template — and is not a skinning model.

#include <Eigen/Core>

#include "core/geometry/mesh.h"

namespace panoman {

/// Approximate joint centres (m) of a two-segment limb and which vertices belong to it.
struct LimbChain {
  Eigen::Vector3d root;      ///< proximal joint (shoulder)
  Eigen::Vector3d middle;    ///< hinge joint (elbow)
  Eigen::Vector3d end;       ///< distal joint (wrist)
  int axis = 0;              ///< the limb is the set of vertices with coordinate `axis` ...
  double minCoordinate = 0;  ///< ... above this value
  double blend_m = 0.10;     ///< half-width of the smooth blend across the hinge (m)
};

/// The left arm of the built-in template (A-pose, character facing +z, its left at +x). Joint
/// centres measured from cross-sections of the template mesh.
LimbChain templateLeftArm();

/// Bends the limb at `middle` by `bend_rad` more flexion about the hinge axis (normal to the plane
/// of the two segments) and twists the distal segment about its own axis by up to `twist_rad`,
/// growing from 0 at the hinge to the full angle at `end` (and the part beyond it rigidly).
///   V  #V by 3 positions;  returns #V by 3 positions.
Points articulateLimb(const Points& V, const LimbChain& limb, double bend_rad, double twist_rad);

}  // namespace panoman
