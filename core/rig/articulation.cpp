#include "core/rig/articulation.h"

#include <Eigen/Geometry>
#include <algorithm>

namespace panoman {
namespace {

double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

LimbChain templateLeftArm() {
  LimbChain arm;
  arm.root = {0.19, 1.36, 0.01};
  arm.middle = {0.34, 1.12, 0.03};
  arm.end = {0.45, 1.02, 0.20};
  arm.axis = 0;
  arm.minCoordinate = 0.25;
  return arm;
}

Points articulateLimb(const Points& V, const LimbChain& limb, double bend_rad, double twist_rad) {
  const Eigen::Vector3d up = (limb.middle - limb.root).normalized();
  const Eigen::Vector3d fore = limb.end - limb.middle;
  const double foreLength = fore.norm();
  const Eigen::Vector3d foreDir = fore / foreLength;
  const Eigen::Vector3d hinge = up.cross(foreDir).normalized();
  // The plane bisecting the two segments at the hinge separates the proximal from the distal part.
  const Eigen::Vector3d bisector = (up + foreDir).normalized();
  Points out = V;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    if (V(i, limb.axis) <= limb.minCoordinate) continue;
    const Eigen::Vector3d p = V.row(i).transpose() - limb.middle;
    const double w = smoothstep(-limb.blend_m, limb.blend_m, p.dot(bisector));
    if (w == 0.0) continue;
    const double t = std::clamp(p.dot(foreDir) / foreLength, 0.0, 1.0);
    const Eigen::Vector3d twisted = Eigen::AngleAxisd(twist_rad * t * w, foreDir) * p;
    const Eigen::Vector3d bent = Eigen::AngleAxisd(bend_rad * w, hinge) * twisted;
    out.row(i) = (bent + limb.middle).transpose();
  }
  return out;
}

}  // namespace panoman
