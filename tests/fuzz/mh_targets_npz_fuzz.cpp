// libFuzzer target: reading targets.npz back (mhTargetsFromNpz on parseNpz's archive, with and
// without a vertex count), the bytes in memory. A target set that reads has partnered arrays:
// strictly increasing indices within the vertex count and one finite offset row per index.
#include <cmath>
#include <cstdint>
#include <span>

#include "core/io/makehuman_assets.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string path = "fuzz-input/targets.npz";
  fuzz::expectOnlyError(path, [&] {
    const NpzArchive archive = parseNpz(std::span(data, size), path);
    for (const int count : {-1, 64}) {
      for (const auto& [name, t] : mhTargetsFromNpz(archive, path, count)) {
        if (t.offsets.rows() != static_cast<Eigen::Index>(t.indices.size())) __builtin_trap();
        if (!t.offsets.allFinite()) __builtin_trap();
        for (std::size_t i = 0; i < t.indices.size(); ++i) {
          if (t.indices[i] < 0 || (count >= 0 && t.indices[i] >= count)) __builtin_trap();
          if (i > 0 && t.indices[i] <= t.indices[i - 1]) __builtin_trap();
        }
      }
    }
  });
  return 0;
}
