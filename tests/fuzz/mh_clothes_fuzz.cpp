// libFuzzer target: MakeHuman's .mhclo reader (parseMhClothes, with and without a vertex count) and
// the fit of what parses onto a small base mesh (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.mhclo";
  fuzz::expectOnlyError(source, [&] {
    for (const int count : {-1, 16}) {
      const MhClothes c = parseMhClothes(text, source, count);
      if (c.vertices.empty() || c.objFile.empty()) __builtin_trap();
      for (const MhClothesVertex& v : c.vertices)
        for (int r : v.ref)
          if (r < 0 || (count >= 0 && r >= count)) __builtin_trap();
      Points base(16, 3);
      for (Eigen::Index i = 0; i < base.rows(); ++i)
        base.row(i) << double(i), double(i * i % 7), double(i % 3);
      const Points P = fitMhClothes(c, base, source);  // may throw: an index past 16, a flat scale
      if (P.rows() != static_cast<Eigen::Index>(c.vertices.size())) __builtin_trap();
    }
  });
  return 0;
}
