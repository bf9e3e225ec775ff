#pragma once
// The body of obj_fuzz, ply_fuzz, off_fuzz and stl_fuzz: parseMesh (readMesh's parser, on the bytes in memory) with
// a name of `extension`, then readMesh's guarantees: at least one face, indices in range, finite
// positions.
#include <cstdint>

#include "core/io/mesh_io.h"
#include "tests/fuzz/fuzz_support.h"

namespace panoman::fuzz {

inline int fuzzMesh(const char* extension, const std::uint8_t* data, std::size_t size) {
  const std::string path = std::string("fuzz-input") + extension;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  expectOnlyError(path, [&] {
    const TriMesh m = parseMesh(bytes, path);
    if (m.F.rows() == 0 || m.F.cols() != 3 || m.V.cols() != 3) __builtin_trap();
    if (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows()) __builtin_trap();
    if (!m.V.allFinite()) __builtin_trap();
  });
  return 0;
}

}  // namespace panoman::fuzz
