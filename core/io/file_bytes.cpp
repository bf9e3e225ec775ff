#include "core/io/file_bytes.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

#include "core/base/error.h"

namespace panoman {

std::string readFileBytes(const std::string& path, std::string_view what) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw Error(path + ": file not found; check the path");
  if (!std::filesystem::is_regular_file(status)) {
    throw Error(path + ": is not a regular file; pass the path of " + std::string(what));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot be opened for reading; check its permissions");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(path + ": read error; check the disk and the file");
  return data;
}

}  // namespace panoman
