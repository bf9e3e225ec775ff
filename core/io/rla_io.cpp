#include "core/io/rla_io.h"

#include <cstdint>
#include <vector>

#include "core/base/error.h"
#include "core/io/npz.h"

namespace panoman {

void writeRlaFile(const std::string& path, const Topology& topo, const Rla& x) {
  const std::int64_t ne = topo.numEdges();
  std::vector<std::int32_t> edges(topo.edges().data(), topo.edges().data() + 2 * ne);
  NpzArchive a;
  a["rl"] = NpyArray::fromDoubles(std::span<const double>(x.rl.data(), x.rl.size()), {ne});
  a["ra"] = NpyArray::fromDoubles(std::span<const double>(x.ra.data(), x.ra.size()), {ne});
  a["edges"] = NpyArray::fromInt32(edges, {ne, 2});
  writeNpz(path, a);
}

Rla readRlaFile(const std::string& path, const Topology& topo) {
  const NpzArchive a = readNpz(path);
  const std::int64_t ne = topo.numEdges();
  const auto edges = requireArray(a, path, "edges", DType::Int32, {-1, 2}).asInt32();
  if (static_cast<std::int64_t>(edges.size()) != 2 * ne)
    throw Error(path + ": array 'edges' has " + std::to_string(edges.size() / 2) +
                " edges, the rest mesh " + std::to_string(ne) + "; was it made for another mesh?");
  for (std::int64_t e = 0; e < ne; ++e)
    if (edges[2 * e] != topo.edges()(e, 0) || edges[2 * e + 1] != topo.edges()(e, 1))
      throw Error(path + ": array 'edges' row " + std::to_string(e) +
                  " differs from the rest mesh's edges; was it made for another mesh?");
  Rla x;
  for (const char* name : {"rl", "ra"}) {
    const NpyArray& arr = requireArray(a, path, name, DType::Float64, {ne});
    requireFinite(arr, path, name);
    const std::vector<double> v = arr.asDoubles();
    (std::string(name) == "rl" ? x.rl : x.ra) = Eigen::Map<const Eigen::VectorXd>(v.data(), ne);
  }
  return x;
}

}  // namespace panoman
