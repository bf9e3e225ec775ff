// libFuzzer target: pose preset files (parsePosePreset, what the pose library reads from the user
// pose folder). See fuzz_support.h for what counts as a bug.
#include <cmath>

#include "core/solve/pose_library.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string path = "fuzz-pose.json";
  fuzz::expectOnlyError(path, [&] {
    const PosePreset p =
        parsePosePreset(std::string_view(reinterpret_cast<const char*>(data), size), path);
    // parsePosePreset's guarantees: a name, finite angles, a plain thumbnail name; and what it
    // accepts writes back to the same preset.
    if (p.name.empty() || p.name.size() > 200) __builtin_trap();
    for (const auto& [name, d] : p.jointsDeg)
      if (name.empty() || !d.allFinite()) __builtin_trap();
    if (p.thumbnail.find('/') != std::string::npos) __builtin_trap();
    const PosePreset back = parsePosePreset(posePresetText(p), path);
    if (back.name != p.name || back.jointsDeg != p.jointsDeg) __builtin_trap();
  });
  return 0;
}
