#pragma once
// The X display of the test run's one Xvfb server (the ctest fixture `xvfb`,
// tests/support/xvfb_server.sh), for the tests that run the editor.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace panoman::testdisplay {

/// "env DISPLAY=:N " to begin a shell command with (N: the fixture's display); records a failure
/// (and returns "") if the fixture did not start a server.
inline std::string displayPrefix() {
  std::ifstream in(std::filesystem::path(PANOMAN_TEST_XVFB_DIR) / "display");
  int display = -1;
  if (!(in >> display) || display < 0) {
    ADD_FAILURE() << "no Xvfb display in " << PANOMAN_TEST_XVFB_DIR
                  << "/display: the ctest fixture `xvfb` did not run (run the tests with ctest)";
    return {};
  }
  return "env DISPLAY=:" + std::to_string(display) + " ";
}

}  // namespace panoman::testdisplay
