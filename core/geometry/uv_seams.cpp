#include "core/geometry/uv_seams.h"

#include <cassert>
#include <map>
#include <utility>

namespace panoman {

UvSplit splitUvSeams(int numVertices, const Triangles& F, const UvCorners& uv) {
  assert(uv.corner.rows() == F.rows());
  UvSplit s;
  s.source.resize(static_cast<std::size_t>(numVertices));
  for (int i = 0; i < numVertices; ++i) s.source[static_cast<std::size_t>(i)] = i;
  std::vector<int> firstUv(static_cast<std::size_t>(numVertices), -1);
  std::map<std::pair<int, int>, int> copyOf;  // (vertex, UV index) -> output vertex
  std::vector<int> copyUv;                    // UV index of each copy
  s.F.resize(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k), t = uv.corner(f, k);
      assert(v >= 0 && v < numVertices && t >= 0 && t < uv.uv.rows());
      int& first = firstUv[static_cast<std::size_t>(v)];
      if (first < 0) first = t;
      if (first == t) {
        s.F(f, k) = v;
        continue;
      }
      const auto [it, added] =
          copyOf.try_emplace({v, t}, numVertices + static_cast<int>(copyUv.size()));
      if (added) {
        s.source.push_back(v);
        copyUv.push_back(t);
      }
      s.F(f, k) = it->second;
    }
  }
  s.uv = Uvs::Zero(static_cast<Eigen::Index>(s.source.size()), 2);
  for (int i = 0; i < numVertices; ++i)
    if (firstUv[static_cast<std::size_t>(i)] >= 0)
      s.uv.row(i) = uv.uv.row(firstUv[static_cast<std::size_t>(i)]);
  for (std::size_t c = 0; c < copyUv.size(); ++c)
    s.uv.row(numVertices + static_cast<Eigen::Index>(c)) = uv.uv.row(copyUv[c]);
  return s;
}

}  // namespace panoman
