#pragma once
// Shared pieces of the libFuzzer targets (tests/fuzz/*_fuzz.cpp, scripts/fuzz.sh).
//
// Every target feeds its input to one reader and accepts exactly one failure mode: a
// panoman::Error whose message is one non-empty line naming the input. Any other exception, a
// crash, a leak, a hang or a sanitizer report is a bug; so is an Error message that breaks the
// one-line rule (checkMessage aborts, which libFuzzer reports as a crash with the input).

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>
#include <unistd.h>

#include "core/base/error.h"
#include "core/model/model.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

namespace panoman::fuzz {

/// Aborts unless `e` is one non-empty line that contains `source` (the file or input name).
inline void checkMessage(const Error& e, std::string_view source) {
  const std::string_view m = e.what();
  const char* problem = nullptr;
  if (m.empty()) problem = "is empty";
  else if (m.find('\n') != std::string_view::npos || m.find('\r') != std::string_view::npos)
    problem = "is more than one line";
  else if (m.find(source) == std::string_view::npos)
    problem = "does not name the input";
  if (problem) {
    std::fprintf(stderr, "panoman::Error message %s: \"%.*s\" (input %.*s)\n", problem,
                 static_cast<int>(m.size()), m.data(), static_cast<int>(source.size()),
                 source.data());
    std::abort();
  }
}

/// Runs `read()`; a panoman::Error is an accepted outcome (its message checked against
/// `source`), anything else propagates and libFuzzer reports it.
template <class Read>
void expectOnlyError(std::string_view source, const Read& read) {
  try {
    read();
  } catch (const Error& e) {
    checkMessage(e, source);
  }
}

/// A path in a folder of its own under $TMPDIR (scripts/fuzz.sh points it into build-fuzz/),
/// removed at exit: the name of an input whose reader resolves references beside it (a .glb's
/// buffer URIs), so that those resolve to an empty folder. The readers take the bytes from
/// memory (parseNpz, parseMesh, parseGlb, ...); nothing is written per input.
class InputFile {
 public:
  explicit InputFile(const std::string& extension) {
    std::error_code ec;
    folder_ = std::filesystem::temp_directory_path(ec) /
              ("panoman-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(folder_, ec);
    path_ = (folder_ / ("input" + extension)).string();
  }
  ~InputFile() {
    std::error_code ec;
    std::filesystem::remove_all(folder_, ec);
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::filesystem::path folder_;
  std::string path_;
};

/// The small model the model-dependent readers (fit targets, sessions) check their input
/// against, and whose file is the seed of model_fuzz: tests/support's synthetic model on an
/// icosahedron (12 vertices, 3 joints pelvis / épaule_l / 手, K = 4, 3, 2 per group).
inline const PanoManModel& fuzzModel() {
  static const PanoManModel model =
      testmodel::syntheticModel(testmesh::icosphere(0), testmodel::SynthSizes{}, 7);
  return model;
}

/// model_fuzz's in-memory container of .npy arrays: records "\n@npy NAME\n" followed by the
/// array's .npy bytes up to the next record (so mutations reach the model checks without
/// having to keep a zip's CRCs right).
inline constexpr std::string_view kNpyRecord = "\n@npy ";

}  // namespace panoman::fuzz
