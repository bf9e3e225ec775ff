// libFuzzer target: MakeHuman's .target reader (parseMhTarget, with and without a vertex count); a target that parses has strictly increasing indices (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.target";
  fuzz::expectOnlyError(source, [&] {
    for (const int count : {-1, 64}) {
      const MhTarget t = parseMhTarget(text, source, count);
      for (std::size_t i = 1; i < t.indices.size(); ++i)
        if (t.indices[i] <= t.indices[i - 1]) __builtin_trap();
      if (t.offsets.rows() != static_cast<Eigen::Index>(t.indices.size())) __builtin_trap();
    }
  });
  return 0;
}
