#pragma once
// Files are never half-written: everything the programs write goes to a temporary file in the
// target's folder, is flushed to disk and renamed over the target.
//
// Fault injection, for tests of exactly that: with PANOMAN_FAULT_INJECT_WRITE=SUFFIX:N:fail in
// the environment, the write that takes a file whose path ends with SUFFIX past N bytes fails as
// on a full disk (ENOSPC); with SUFFIX:N:kill the process kills itself (SIGKILL) there, as a
// crash would.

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
  long long written_ = 0;  ///< bytes written so far (for the fault-injection hook)
};

/// The fault-injection hook (see the top of this file) for writers that do not go through
/// AtomicFileWriter: call it with the bytes written so far to the temporary of `path`. Kills
/// the process (N:kill) or returns true (N:fail: the caller abandons the write as on ENOSPC)
/// once they exceed N for a matching path; false otherwise (and always without the variable).
bool injectedWriteFault(const std::string& path, long long bytesSoFar);

/// Writes `bytes` to `path` atomically: readers see the old file or the complete new one. On any
/// failure the temporary is removed, an existing file at `path` is left as it was, and Error names
/// `path` and the cause.
void writeFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace panoman
