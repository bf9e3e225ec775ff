// libFuzzer target: MakeHuman's modeling_modifiers.json reader (parseMhModifiers) (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.json";
  fuzz::expectOnlyError(source, [&] {
    const MhModifiers m = parseMhModifiers(text, source);
    m.targetPaths();
    m.macroVariables();
  });
  return 0;
}
