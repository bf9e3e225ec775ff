#pragma once
// Single .npy files (numpy.load opens them), written in one go or streamed row by row for arrays
// larger than we want in memory (the synthesised datasets).

#include <cstdint>
#include <string>
#include <vector>

#include "core/io/atomic_file.h"
#include "core/io/npz.h"

namespace panoman {

/// Writes `array` to `path` atomically.
void writeNpy(const std::string& path, const NpyArray& array);

/// Streams a C-order array of a shape known in advance. The file appears at `path` only when
/// commit() is called after exactly product(shape) elements were appended.
class NpyStreamWriter {
 public:
  NpyStreamWriter(const std::string& path, DType dtype, int itemsize,
                  std::vector<std::int64_t> shape);
  void append(const void* data, std::size_t bytes);
  void commit();

 private:
  AtomicFileWriter file_;
  std::uint64_t expected_ = 0, written_ = 0;
};

}  // namespace panoman
