#pragma once
// Connectivity of a triangle mesh: edges, the two faces and two opposite vertices of each edge,
// and face adjacency. Built once per template; it never changes after construction.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// Edge-based connectivity of an oriented 2-manifold triangle mesh (boundary allowed).
///
/// Conventions, used by every module that reads it:
///   - edge e joins vertices edges(e,0) < edges(e,1);
///   - edgeFaces(e,0) is the face that runs edges(e,0) -> edges(e,1) in its corner order, and
///     edgeFaces(e,1) the face that runs edges(e,1) -> edges(e,0); -1 on a boundary edge;
///   - edgeOpposite(e,s) is the vertex of edgeFaces(e,s) that is not on e (-1 where no face);
///   - faceEdges(f,k) is the edge from corner k to corner (k+1)%3 of face f, faceNeighbors(f,k)
///     the face across it (-1 on the boundary).
/// Edges are numbered in lexicographic order of (edges(e,0), edges(e,1)), so the numbering
/// depends only on the triangles.
class Topology {
 public:
  /// F  #F by 3 triangles with indices in [0, numVertices)
  /// Throws Error when an index is out of range, a triangle repeats a vertex, an edge has more
  /// than two faces (non-manifold) or two faces run an edge in the same direction (inconsistent
  /// orientation). `what` names the mesh in those messages (a file name, "template").
  Topology(const Triangles& F, int numVertices, const std::string& what = "mesh");

  int numVertices() const { return numVertices_; }
  int numFaces() const { return static_cast<int>(faces_.rows()); }
  int numEdges() const { return static_cast<int>(edges_.rows()); }
  int numBoundaryEdges() const { return numBoundaryEdges_; }
  bool isClosed() const { return numBoundaryEdges_ == 0; }

  const Triangles& faces() const { return faces_; }
  const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edges() const { return edges_; }
  const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edgeFaces() const {
    return edgeFaces_;
  }
  const Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor>& edgeOpposite() const {
    return edgeOpposite_;
  }
  const Triangles& faceEdges() const { return faceEdges_; }
  const Triangles& faceNeighbors() const { return faceNeighbors_; }

  /// Number of connected pieces (faces joined across edges) and of vertices no face uses.
  int numComponents() const { return numComponents_; }
  int numIsolatedVertices() const { return numIsolatedVertices_; }

  /// Throws Error naming `what` unless the mesh is closed, connected and uses every vertex —
  /// what reconstruction from edge lengths and dihedral angles (g) needs.
  void requireClosedConnected(const std::string& what) const;

 private:
  int numVertices_ = 0;
  int numBoundaryEdges_ = 0;
  int numComponents_ = 0;
  int numIsolatedVertices_ = 0;
  Triangles faces_;
  Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges_;
  Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edgeFaces_;
  Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edgeOpposite_;
  Triangles faceEdges_;
  Triangles faceNeighbors_;
};

/// Sorted, unique neighbours of each vertex through the triangles' edges.
///   F  #F by 3 triangles with indices in [0, numVertices);  returns numVertices lists
std::vector<std::vector<int>> vertexNeighbors(const Triangles& F, int numVertices);

}  // namespace panoman
