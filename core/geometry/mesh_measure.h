#pragma once
// Measurements on meshes used by tests, data-quality reports and benchmarks.

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"

namespace panoman {

/// Area (m^2) enclosed by the cross-section of a closed, consistently oriented mesh with the plane
/// through `point` with normal `normal`, restricted to the part within `radius` of `point` (so a
/// limb can be cut without the torso). Each triangle crossing the plane contributes a segment; the
/// segments are oriented by the triangles' orientation, so their signed areas add up to the
/// enclosed area whatever the shape of the section.
double crossSectionArea(const Points& V, const Triangles& F, const Eigen::Vector3d& point,
                        const Eigen::Vector3d& normal, double radius);

/// Triangles flipped in `pose`, in increasing order: a triangle's normal agrees with (has a
/// positive dot product with) the sum of its neighbours' normals at rest but not in the pose.
/// Local, so a limb turned as a whole does not count. Precondition: a manifold mesh.
std::vector<int> flippedTriangles(const Topology& topo, const Points& rest, const Points& pose);

/// Fraction of triangles, in [0, 1], that flippedTriangles lists.
double invertedTriangleFraction(const Topology& topo, const Points& rest, const Points& pose);

/// Smallest and largest ratio of posed to rest edge length.
std::pair<double, double> edgeLengthRatioRange(const Topology& topo, const Points& rest,
                                               const Points& pose);

}  // namespace panoman
