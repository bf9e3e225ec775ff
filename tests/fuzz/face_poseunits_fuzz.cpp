// libFuzzer target: the face pose unit file reader (parseFacePoseUnitFrames,
// core/rig/face_units.h), the text in memory.
#include <string_view>

#include "core/rig/face_units.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.json";
  fuzz::expectOnlyError(source, [&] {
    const std::vector<std::string> frames = parseFacePoseUnitFrames(text, source);
    (void)frames;
  });
  return 0;
}
