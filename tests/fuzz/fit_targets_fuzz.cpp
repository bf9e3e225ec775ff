// libFuzzer target: fit target files (parseFitTargetsText, readFitTargets' parser) against the
// small synthetic model of fuzz_support.h. See fuzz_support.h for what counts as a bug.
#include <cmath>

#include "core/solve/fit.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const PanoManModel& model = fuzz::fuzzModel();
  const std::string path = "fuzz-targets.json";
  fuzz::expectOnlyError(path, [&] {
    const FitTargets t =
        parseFitTargetsText(std::string_view(reinterpret_cast<const char*>(data), size), model, path);
    // parseFitTargets' guarantees: entries in range, numbers finite, not empty.
    if (t.points.empty() && t.params.empty()) __builtin_trap();
    for (const FitPoint& p : t.points) {
      if ((p.vertex < 0) == (p.joint < 0)) __builtin_trap();
      if (p.vertex >= model.numVertices() || p.joint >= model.numJoints()) __builtin_trap();
      if (!p.position.allFinite() || !std::isfinite(p.weight)) __builtin_trap();
    }
    for (const FitParam& p : t.params)
      if (!std::isfinite(p.value) || !std::isfinite(p.weight)) __builtin_trap();
  });
  return 0;
}
