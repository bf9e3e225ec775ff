#pragma once
// Running programs from tests: exit codes, captured output, a Python with numpy.

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace panoman::testproc {

inline std::string shellQuoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// Exit code of `command` run by the shell, -1 if it did not exit normally.
inline int runCommand(const std::string& command) {
  const int status = std::system(command.c_str());
  return status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Result {
  int exitCode = -1;
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Runs `command` with stdout and stderr captured into files under `scratch`.
inline Result run(const std::string& command, const std::filesystem::path& scratch) {
  std::filesystem::create_directories(scratch);
  const auto out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  Result r;
  r.exitCode = runCommand(command + " >" + shellQuoted(out.string()) + " 2>" +
                          shellQuoted(err.string()) + " </dev/null");
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

/// A Python interpreter that can import numpy ($PANOMAN_PYTHON, python3, /usr/bin/python3),
/// or "" if there is none.
inline std::string pythonWithNumpy() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("PANOMAN_PYTHON")) candidates.emplace_back(env);
  candidates.emplace_back("python3");
  candidates.emplace_back("/usr/bin/python3");
  for (const auto& c : candidates) {
    if (runCommand(c + " -c \"import numpy\" >/dev/null 2>&1") == 0) return c;
  }
  return {};
}

}  // namespace panoman::testproc
