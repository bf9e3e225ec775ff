// libFuzzer target: MakeHuman's .mhskel reader (parseMhSkeleton, vertex count 64); every joint of a skeleton that parses can be placed on a 64-vertex mesh (core/io/makehuman.h), the text in memory.
#include <string_view>

#include "core/io/makehuman.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.mhskel";
  fuzz::expectOnlyError(source, [&] {
    const MhSkeleton s = parseMhSkeleton(text, source, 64);
    const Points V = Points::Zero(64, 3);
    for (const MhBone& b : s.bones) {
      s.jointPosition(b.head, V);
      s.jointPosition(b.tail, V);
    }
  });
  return 0;
}
