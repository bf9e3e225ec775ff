// libFuzzer target: MakeHuman's base.obj reader (parseMhBaseMesh); a mesh that parses has every corner index in range (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.obj";
  fuzz::expectOnlyError(source, [&] {
    const MhBaseMesh m = parseMhBaseMesh(text, source);
    for (std::size_t c = 0; c < m.cornerVertex.size(); ++c) {
      if (m.cornerVertex[c] < 0 || m.cornerVertex[c] >= m.positions.rows()) __builtin_trap();
      if (m.cornerUv[c] >= m.uvs.rows()) __builtin_trap();
    }
  });
  return 0;
}
