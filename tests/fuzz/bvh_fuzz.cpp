// libFuzzer target: the BVH reader (parseBvh, the text in memory, both settings of
// keepRowsBeyondFrameCount); a motion that parses is posed (forwardKinematics) at its rest pose
// and its first and last frames, which must not fail: the reader's invariants are what forward
// kinematics relies on.
#include <string_view>

#include "core/io/bvh.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input.bvh";
  for (const bool keep : {false, true}) {
    fuzz::expectOnlyError(source, [&] {
      BvhReadOptions options;
      options.keepRowsBeyondFrameCount = keep;
      const BvhMotion m = parseBvh(text, source, options);
      for (const int frame : {-1, 0, m.frameCount() - 1}) {
        const BvhPose pose = forwardKinematics(m, frame);
        if (pose.positions.rows() != static_cast<Eigen::Index>(m.joints.size())) __builtin_trap();
      }
    });
  }
  return 0;
}
