#pragma once
// Inside / outside of a closed triangle mesh: the generalized winding number (Jacobson et al.
// 2013), i.e. the signed solid angle the surface subtends at a point divided by 4 pi.

#include <Eigen/Core>

#include "core/geometry/mesh.h"

namespace panoman {

/// Generalized winding number of the surface (V, F) at the point p.
///
/// Inputs:
///   V  #V by 3 positions (m)
///   F  #F by 3 triangles, counter-clockwise seen from outside (as every PanoMan mesh)
///   p  the query point (m)
/// Returns sum over triangles of the signed solid angle at p (Van Oosterom-Strackee formula)
/// divided by 4 pi: 1 inside a closed, outward-oriented surface, 0 outside, ~1/2 on the surface,
/// and k where k nested layers enclose p. For an open surface the value varies smoothly, so
/// "inside" is taken as > 1/2. Exact in rounding only; cost O(#F).
double windingNumber(const Points& V, const Triangles& F, const Eigen::Vector3d& p);

/// windingNumber for each row of P (#P by 3); returns #P values.
Eigen::VectorXd windingNumbers(const Points& V, const Triangles& F, const Points& P);

}  // namespace panoman
