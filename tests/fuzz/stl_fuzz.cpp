// libFuzzer target: the STL reader (readMesh on a .stl: OpenMesh's reader with our checks around
// it, core/io/openmesh_formats.h). See fuzz_support.h.
#include "tests/fuzz/mesh_fuzz.h"
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return panoman::fuzz::fuzzMesh(".stl", data, size);
}
