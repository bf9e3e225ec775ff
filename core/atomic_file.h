#pragma once
// Files are never half-written: everything the programs write goes to a temporary file in the
// target's folder, is flushed to disk and renamed over the target.

#include <string>
#include <string_view>

namespace panoman {

/// A file written in pieces and put in place only by commit(). Until then `path` is untouched;
/// destroying the writer without commit() removes the temporary. Errors name `path`.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  void write(std::string_view bytes);
  void write(const void* data, std::size_t size) {
    write(std::string_view(static_cast<const char*>(data), size));
  }
  /// Flushes to disk and renames over `path`.
  void commit();
  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void abandon(const std::string& what, int code);
  std::string path_, temp_;
  int fd_ = -1;
};

/// Writes `bytes` to `path` atomically: readers see the old file or the complete new one. On any
/// failure the temporary is removed, an existing file at `path` is left as it was, and Error names
/// `path` and the cause.
void writeFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace panoman
