#include "core/geometry/topology.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <vector>

#include "core/base/error.h"

namespace panoman {

Topology::Topology(const Triangles& F, int numVertices, const std::string& what)
    : numVertices_(numVertices), faces_(F) {
  const int nf = static_cast<int>(F.rows());
  if (nf == 0) throw Error(what + ": the mesh has no triangles");
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      if (F(f, k) < 0 || F(f, k) >= numVertices)
        throw Error(what + ": triangle " + std::to_string(f) + " uses vertex " +
                    std::to_string(F(f, k)) + ", outside [0, " + std::to_string(numVertices) + ")");
    }
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 2) == F(f, 0))
      throw Error(what + ": triangle " + std::to_string(f) + " repeats a vertex");
  }

  // One half-edge per face corner, sorted by its undirected edge.
  struct HalfEdge {
    int lo, hi, face, corner;
  };
  std::vector<HalfEdge> half(3 * static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      half[3 * f + k] = {std::min(a, b), std::max(a, b), f, k};
    }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return std::tie(x.lo, x.hi, x.face, x.corner) < std::tie(y.lo, y.hi, y.face, y.corner);
  });

  std::vector<std::array<int, 2>> edges, faces, opposite;
  edges.reserve(half.size() / 2 + 1);
  faceEdges_.resize(nf, 3);
  for (size_t i = 0; i < half.size();) {
    size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    const std::string edgeName =
        "edge (" + std::to_string(half[i].lo) + ", " + std::to_string(half[i].hi) + ")";
    if (j - i > 2)
      throw Error(what + ": " + edgeName + " has " + std::to_string(j - i) +
                  " triangles; the mesh must be manifold (at most two per edge)");
    const int e = static_cast<int>(edges.size());
    std::array<int, 2> ef{-1, -1}, eo{-1, -1};
    for (size_t h = i; h < j; ++h) {
      const int f = half[h].face, k = half[h].corner;
      const bool forward = F(f, k) == half[h].lo;  // runs lo -> hi
      const int side = forward ? 0 : 1;
      if (ef[side] != -1)
        throw Error(what + ": triangles " + std::to_string(ef[side]) + " and " + std::to_string(f) +
                    " run " + edgeName +
                    " in the same direction; orient all triangles consistently");
      ef[side] = f;
      eo[side] = F(f, (k + 2) % 3);
      faceEdges_(f, k) = e;
    }
    edges.push_back({half[i].lo, half[i].hi});
    faces.push_back(ef);
    opposite.push_back(eo);
    if (ef[0] == -1 || ef[1] == -1) ++numBoundaryEdges_;
    i = j;
  }

  const int ne = static_cast<int>(edges.size());
  edges_.resize(ne, 2);
  edgeFaces_.resize(ne, 2);
  edgeOpposite_.resize(ne, 2);
  for (int e = 0; e < ne; ++e)
    for (int s = 0; s < 2; ++s) {
      edges_(e, s) = edges[e][s];
      edgeFaces_(e, s) = faces[e][s];
      edgeOpposite_(e, s) = opposite[e][s];
    }

  faceNeighbors_.resize(nf, 3);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = faceEdges_(f, k);
      faceNeighbors_(f, k) = edgeFaces_(e, 0) == f ? edgeFaces_(e, 1) : edgeFaces_(e, 0);
    }

  // Connected pieces by a flood fill over face adjacency.
  std::vector<int> piece(nf, -1), stack;
  for (int seed = 0; seed < nf; ++seed) {
    if (piece[seed] != -1) continue;
    piece[seed] = numComponents_;
    stack.push_back(seed);
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int g = faceNeighbors_(f, k);
        if (g >= 0 && piece[g] == -1) {
          piece[g] = numComponents_;
          stack.push_back(g);
        }
      }
    }
    ++numComponents_;
  }
  std::vector<char> used(numVertices, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) used[F(f, k)] = 1;
  numIsolatedVertices_ = static_cast<int>(std::count(used.begin(), used.end(), 0));
}

void Topology::requireClosedConnected(const std::string& what) const {
  if (numBoundaryEdges_ > 0)
    throw Error(what + ": the mesh is open (" + std::to_string(numBoundaryEdges_) +
                " boundary edges); reconstruction needs a closed surface");
  if (numComponents_ != 1)
    throw Error(what + ": the mesh has " + std::to_string(numComponents_) +
                " separate pieces; reconstruction needs one connected surface");
  if (numIsolatedVertices_ > 0)
    throw Error(what + ": " + std::to_string(numIsolatedVertices_) +
                " vertices belong to no triangle; remove them");
}

std::vector<std::vector<int>> vertexNeighbors(const Triangles& F, int numVertices) {
  std::vector<std::vector<int>> adj(numVertices);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      adj[a].push_back(b);
      adj[b].push_back(a);
    }
  for (auto& list : adj) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return adj;
}

}  // namespace panoman
