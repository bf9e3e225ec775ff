#pragma once
// One `panoman build-model --quick` model for every test process of a run that only reads it.
//
// ctest runs each test in a process of its own, so a function-local static would build the model
// once per test. This builds it at most once per build of the program: the file lives in
// PANOMAN_TEST_TMP/quick-model/ under a name made of the panoman binary's size and modification
// time (a rebuilt program gets a model of its own), and an flock on a lock file beside it makes
// concurrent tests wait for the one that builds it rather than build it again. The model is
// written atomically by build-model itself, so a file under that name is always complete.
// Tests that need to watch build-model run (its progress, its failures) run it themselves.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <system_error>

#include "tests/support/process.h"

namespace panoman::testmodel {

/// The path of the shared --quick model, built by the first caller that finds none. Records a
/// test failure (and returns the path anyway) if build-model fails.
inline std::string sharedQuickModel() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "quick-model";
  fs::create_directories(dir);
  std::error_code ec;
  const auto size = fs::file_size(PANOMAN_CLI, ec);
  const auto stamp = fs::last_write_time(PANOMAN_CLI, ec).time_since_epoch();
  const std::string key =
      std::to_string(size) + "-" +
      std::to_string(static_cast<unsigned long long>(
          std::chrono::duration_cast<std::chrono::nanoseconds>(stamp).count()));
  const fs::path model = dir / ("quick-" + key + ".npz");

  const int lock = ::open((dir / "lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock >= 0) ::flock(lock, LOCK_EX);  // without a lock, a racing build is only slower
  if (!fs::exists(model)) {
    for (const auto& e : fs::directory_iterator(dir, ec))  // what earlier builds left
      if (e.path().filename() != "lock") fs::remove_all(e.path(), ec);
    const auto r = testproc::run(testproc::shellQuoted(PANOMAN_CLI) + " build-model --quick --out " +
                                     testproc::shellQuoted(model.string()),
                                 dir / ("build-" + key));
    EXPECT_EQ(r.exitCode, 0) << "building the shared --quick model: " << r.err;
  }
  if (lock >= 0) ::close(lock);  // releases the flock
  return model.string();
}

}  // namespace panoman::testmodel
