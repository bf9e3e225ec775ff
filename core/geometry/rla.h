#pragma once
// Edge lengths, signed dihedral angles and the RL / RA vectors of a pose against its rest shape
// (paper Eq. 1), with their derivatives with respect to vertex positions.

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"

namespace panoman {

/// Length (m) of every edge.
///   V  #V by 3 positions;  returns #E lengths in the order of topo.edges().
Eigen::VectorXd computeEdgeLengths(const Topology& topo, const Points& V);

/// Signed dihedral (bending) angle of every interior edge, in radians, in (-pi, pi]: the angle
/// between the normals of the edge's two faces, 0 where they are coplanar, positive where the
/// surface is convex (folds away from its outward normal, as on the edges of a cube), negative
/// where it is concave. Boundary edges get 0.
///   V  #V by 3 positions;  returns #E angles.
Eigen::VectorXd computeDihedralAngles(const Topology& topo, const Points& V);

/// `a` wrapped into (-pi, pi].
double wrapAngle(double a);

/// RL and RA vectors (Eq. 1): rl(e) = l(e) / l_rest(e) - 1 and ra(e) = a(e) - a_rest(e), the
/// angle difference wrapped into (-pi, pi].
struct Rla {
  Eigen::VectorXd rl;  ///< #E relative edge-length changes (unitless)
  Eigen::VectorXd ra;  ///< #E dihedral-angle changes (rad)
};

/// rest, pose  #V by 3 positions on the same topology. Precondition: no rest edge has length 0.
Rla computeRla(const Topology& topo, const Points& rest, const Points& pose);

/// What computeRla needs of the rest shape, for many poses of one rest.
struct RlaRest {
  Eigen::VectorXd lengths;  ///< #E, computeEdgeLengths of the rest (m)
  Eigen::VectorXd angles;   ///< #E, computeDihedralAngles of the rest (rad)
};
RlaRest computeRlaRest(const Topology& topo, const Points& rest);

/// computeRla(topo, rest, pose) with the rest's part computed once (the same values).
Rla computeRla(const Topology& topo, const RlaRest& rest, const Points& pose);

/// Gradient of each edge's length with respect to its two end points.
///   returns #E by 6: columns 0-2 are d l / d x(edges(e,0)), columns 3-5 d l / d x(edges(e,1)).
Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> edgeLengthGradients(const Topology& topo,
                                                                              const Points& V);

/// Gradient of each interior edge's signed dihedral angle with respect to its four vertices.
///   returns #E by 12: blocks of three columns for edges(e,0), edges(e,1), edgeOpposite(e,0),
///   edgeOpposite(e,1); rows of boundary edges are zero. Precondition: no degenerate triangle.
Eigen::Matrix<double, Eigen::Dynamic, 12, Eigen::RowMajor> dihedralAngleGradients(
    const Topology& topo, const Points& V);

/// Sparse Jacobians of the RL and RA vectors with respect to the flattened pose
/// (x0, y0, z0, x1, ...): #E by 3#V each. d rl / d x = (d l / d x) / l_rest.
Eigen::SparseMatrix<double> rlJacobian(const Topology& topo, const Points& rest,
                                       const Points& pose);
Eigen::SparseMatrix<double> raJacobian(const Topology& topo, const Points& pose);

}  // namespace panoman
