#pragma once
// A progress bar with an ETA on stderr for long work; one line per finished stage when stderr
// is not a terminal (CI logs).

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace panoman::app {

class ProgressBar {
 public:
  ProgressBar() : tty_(::isatty(2) != 0) {}

  /// Called as work advances: stage name, items done, items in the stage.
  void operator()(const std::string& stage, int done, int total) {
    const auto now = std::chrono::steady_clock::now();
    if (stage != stage_) {
      stage_ = stage;
      start_ = now;
      finished_ = false;
    }
    if (finished_) return;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    if (done >= total) {
      finished_ = true;
      std::fprintf(stderr, "%s%-12s %d/%d done in %.1f s%s\n", tty_ ? "\r" : "", stage.c_str(),
                   total, total, elapsed, tty_ ? "          " : "");
      return;
    }
    if (!tty_) return;
    const int width = 30;
    const int filled = total > 0 ? width * done / total : 0;
    const double eta = done > 0 ? elapsed * (total - done) / done : 0.0;
    std::fprintf(stderr, "\r%-12s [%s%s] %d/%d  ETA %.0f s ", stage.c_str(),
                 std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(width - filled), '.').c_str(), done, total, eta);
    std::fflush(stderr);
  }

 private:
  bool tty_;
  bool finished_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace panoman::app
