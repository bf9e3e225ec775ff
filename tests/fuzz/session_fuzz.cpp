// libFuzzer target: the editor's pose / session files (editor::parseSession, loadSession's
// parser) against the small synthetic model of fuzz_support.h. See fuzz_support.h for what counts as a bug.
#include <cmath>

#include "app/editor/session_file.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const PanoManModel& model = fuzz::fuzzModel();
  const std::string path = "fuzz-session.json";
  fuzz::expectOnlyError(path, [&] {
    const editor::SessionFile s =
        editor::parseSession(std::string(reinterpret_cast<const char*>(data), size), path, model);
    if (!s.doc.params.alpha.allFinite()) __builtin_trap();
    for (int k = 0; k < kModelKinds; ++k)
      for (int g = 0; g < kModelGroups; ++g)
        if (s.doc.params.beta[k][g].size() != model.numComponents(k, g)) __builtin_trap();
    // The root offset of a pose by joints (the pelvis handle): finite, only with joints.
    if (!s.doc.rootOffset_m.allFinite()) __builtin_trap();
    if (s.doc.jointsDeg.empty() && !s.doc.rootOffset_m.isZero(0)) __builtin_trap();
    // The keyframes (issue 20): finite, non-negative, strictly increasing times.
    for (std::size_t i = 0; i < s.keyframes.size(); ++i) {
      const double t = s.keyframes[i].time_s;
      if (!std::isfinite(t) || t < 0) __builtin_trap();
      if (i > 0 && !(s.keyframes[i - 1].time_s < t)) __builtin_trap();
      if (!s.keyframes[i].doc.params.alpha.allFinite()) __builtin_trap();
    }
  });
  return 0;
}
