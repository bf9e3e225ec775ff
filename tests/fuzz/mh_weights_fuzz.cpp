// libFuzzer target: MakeHuman's .mhw reader (parseMhWeights, vertex count 64) and denseInfluences on what parses (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.mhw";
  fuzz::expectOnlyError(source, [&] {
    const MhWeights w = parseMhWeights(text, source, 64);
    std::vector<std::string> names;
    for (const auto& [bone, list] : w.bones) names.push_back(bone);
    const MhInfluences inf = denseInfluences(w, names, 64, 4);
    if (inf.bone.size() != 256u) __builtin_trap();
  });
  return 0;
}
