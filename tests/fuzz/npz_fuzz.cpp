// libFuzzer target: the .npz reader (parseNpz, readNpz's reader on the bytes in memory) and the
// .npy parser (parseNpy, on the same bytes). See fuzz_support.h for what counts as a bug.
#include <cstdint>
#include <span>

#include "core/io/npz.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string path = "fuzz-input.npz";
  fuzz::expectOnlyError(path, [&] {
    const NpzArchive archive = parseNpz(std::span(data, size), path);
    for (const auto& [name, a] : archive) {
      // readNpz's guarantee: bytes match shape and itemsize.
      if (a.bytes.size() != static_cast<std::size_t>(a.size()) * static_cast<std::size_t>(a.itemsize))
        __builtin_trap();
      if (a.dtype == DType::Unicode) (void)a.asStrings();
    }
  });
  fuzz::expectOnlyError("fuzz-input.npy", [&] {
    const NpyArray a = parseNpy(std::span(data, size), "fuzz-input.npy");
    if (a.bytes.size() != static_cast<std::size_t>(a.size()) * static_cast<std::size_t>(a.itemsize))
      __builtin_trap();
    if (a.dtype != DType::Unicode) (void)a.convertToDoubles();
  });
  return 0;
}
