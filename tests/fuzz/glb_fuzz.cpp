// libFuzzer target: the binary glTF reader (parseGlb, readGlb's reader on the bytes in memory;
// readMesh on a .glb is the same reader).
#include <cmath>

#include "core/io/gltf_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  // Named as a file in a folder of its own, so that a buffer URI resolves there (to nothing).
  static const fuzz::InputFile file(".glb");
  const std::string& path = file.path();
  fuzz::expectOnlyError(path, [&] {
    const GlbMesh m = parseGlb(std::span(data, size), path);
    // readGlb's guarantees: indices in range, finite positions, one name per target.
    if (m.F.size() > 0 && (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows())) __builtin_trap();
    if (!m.V.allFinite()) __builtin_trap();
    if (m.targetNames.size() != m.targets.size()) __builtin_trap();
    for (const Points& t : m.targets)
      if (t.rows() != m.V.rows()) __builtin_trap();
    if (m.normals.rows() != 0 && m.normals.rows() != m.V.rows()) __builtin_trap();
  });
  return 0;
}
