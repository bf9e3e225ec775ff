#include "core/io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <string>
#include <filesystem>
#include <system_error>

#include "core/base/error.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;

std::string errnoText(int code) { return std::error_code(code, std::generic_category()).message(); }

// The fault-injection hook (atomic_file.h): the byte count after which writes fail, and how.
struct Fault {
  std::string suffix;         // files whose path ends with it
  long long afterBytes = -1;  // -1: no fault
  bool kill = false;
};

Fault faultFromEnvironment() {
  const char* e = std::getenv("PANOMAN_FAULT_INJECT_WRITE");
  if (e == nullptr) return {};
  const std::string s(e);
  const auto a = s.find(':'), b = s.rfind(':');
  if (a == std::string::npos || b == a) return {};
  Fault f;
  f.suffix = s.substr(0, a);
  try {
    f.afterBytes = std::stoll(s.substr(a + 1, b - a - 1));
  } catch (const std::exception&) {
    return {};
  }
  f.kill = s.substr(b + 1) == "kill";
  return f;
}

const Fault& fault() {
  static const Fault f = faultFromEnvironment();
  return f;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

bool injectedWriteFault(const std::string& path, long long bytesSoFar) {
  const Fault& f = fault();
  if (f.afterBytes < 0 || bytesSoFar <= f.afterBytes || !endsWith(path, f.suffix)) return false;
  if (f.kill) ::raise(SIGKILL);
  return true;
}

namespace {

}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path) {
  static std::atomic<unsigned> serial{0};
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  // Appended piece by piece: GCC 12 reports a false -Wrestrict for a chain of operator+ here.
  std::string name = ".";
  name += target.filename().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  name += "-";
  name += std::to_string(serial++);
  temp_ = (folder / name).string();
  fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    throw Error(path + ": not written: cannot create a temporary file in " + folder.string() +
                " (" + errnoText(errno) + "); check that the folder exists and is writable");
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) ::close(fd_);
  if (!temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicFileWriter::abandon(const std::string& what, int code) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(temp_.c_str());
  temp_.clear();
  throw Error(path_ + ": not written: " + what + " (" + errnoText(code) +
              "); the previous file is unchanged");
}

void AtomicFileWriter::write(std::string_view bytes) {
  if (fd_ < 0) throw Error(path_ + ": not written: the file was already committed or abandoned");
  written_ += static_cast<long long>(bytes.size());
  if (injectedWriteFault(path_, written_)) abandon("write failed", ENOSPC);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      abandon("write failed", errno);
    }
    done += static_cast<std::size_t>(n);
  }
}

void AtomicFileWriter::commit() {
  if (fd_ < 0) throw Error(path_ + ": not written: the file was already committed or abandoned");
  if (::fsync(fd_) != 0) abandon("cannot flush the file to disk", errno);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) abandon("closing the file failed", errno);
  std::error_code ec;
  fs::rename(temp_, path_, ec);
  if (ec) abandon("cannot replace the file", ec.value());
  temp_.clear();
}

void writeFileAtomically(const std::string& path, std::string_view bytes) {
  AtomicFileWriter w(path);
  w.write(bytes);
  w.commit();
}

}  // namespace panoman
