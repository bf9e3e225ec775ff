// libFuzzer target: the PLY reader (readMesh on a .ply; ASCII and binary). See fuzz_support.h.
#include "tests/fuzz/mesh_fuzz.h"
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return panoman::fuzz::fuzzMesh(".ply", data, size);
}
