#include "core/io/npy_file.h"

#include "core/base/error.h"

namespace panoman {

void writeNpy(const std::string& path, const NpyArray& array) {
  std::string bytes = npyHeaderFor(array.dtype, array.itemsize, array.shape);
  if (array.bytes.size() != static_cast<std::size_t>(array.size()) * array.itemsize)
    throw Error(path + ": not written: the array's bytes do not match its shape");
  bytes.append(reinterpret_cast<const char*>(array.bytes.data()), array.bytes.size());
  writeFileAtomically(path, bytes);
}

NpyStreamWriter::NpyStreamWriter(const std::string& path, DType dtype, int itemsize,
                                 std::vector<std::int64_t> shape)
    : file_(path) {
  expected_ = static_cast<std::uint64_t>(itemsize);
  for (const std::int64_t d : shape) {
    if (d < 0) throw Error(path + ": not written: negative extent in the shape");
    expected_ *= static_cast<std::uint64_t>(d);
  }
  file_.write(npyHeaderFor(dtype, itemsize, shape));
}

void NpyStreamWriter::append(const void* data, std::size_t bytes) {
  if (written_ + bytes > expected_)
    throw Error(file_.path() + ": not written: more data than the declared shape holds");
  file_.write(data, bytes);
  written_ += bytes;
}

void NpyStreamWriter::commit() {
  if (written_ != expected_)
    throw Error(file_.path() + ": not written: " + std::to_string(written_) + " of " +
                std::to_string(expected_) + " bytes were appended");
  file_.commit();
}

}  // namespace panoman
