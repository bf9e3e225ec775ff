// libFuzzer target: the OBJ reader (readMesh on a .obj). See fuzz_support.h.
#include "tests/fuzz/mesh_fuzz.h"
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return panoman::fuzz::fuzzMesh(".obj", data, size);
}
