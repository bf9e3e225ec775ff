#pragma once
// Plain mesh arrays shared by every module. Positions and connectivity are separate types
// (STYLE.md item 2): the template's triangles never change, poses are new Points arrays.

#include <Eigen/Core>

namespace panoman {

/// #V by 3 vertex positions in metres, one row per vertex (row-major, xyz contiguous).
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by 3 vertex indices, one row per triangle, counter-clockwise seen from outside.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// A triangle mesh: positions plus triangles indexing into them.
struct TriMesh {
  Points V;     ///< #V by 3 positions (m)
  Triangles F;  ///< #F by 3 vertex indices in [0, #V)
};

}  // namespace panoman
