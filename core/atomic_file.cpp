#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <filesystem>
#include <system_error>

#include "core/error.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;

std::string errnoText(int code) { return std::error_code(code, std::generic_category()).message(); }

}  // namespace

void writeFileAtomically(const std::string& path, std::string_view bytes) {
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
  const fs::path temp = folder / name;

  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) {
    throw Error(path + ": not written: cannot create a temporary file in " + folder.string() +
                " (" + errnoText(errno) + "); check that the folder exists and is writable");
  }
  auto abandon = [&](const std::string& what, int code) -> void {
    ::close(fd);
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw Error(path + ": not written: " + what + " (" + errnoText(code) +
                "); the previous file is unchanged");
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      abandon("write failed", errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) abandon("cannot flush the file to disk", errno);
  if (::close(fd) != 0) {
    const int code = errno;
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw Error(path + ": not written: closing the file failed (" + errnoText(code) +
                "); the previous file is unchanged");
  }
  std::error_code ec;
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw Error(path + ": not written: cannot replace the file (" + ec.message() +
                "); the previous file is unchanged");
  }
}

}  // namespace panoman
