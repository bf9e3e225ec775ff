#pragma once
// The Khronos glTF-Validator's output (tests/js/validate_gltf.mjs: one JSON report per line, one
// line per file) checked in a test: every file has 0 errors and 0 warnings, and every file has
// its report.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace panoman::testgltf {

inline void expectCleanReports(const std::string& validatorStdout, int files) {
  std::istringstream lines(validatorStdout);
  int reports = 0;
  for (std::string line; std::getline(lines, line); ++reports) {
    const nlohmann::json rep = nlohmann::json::parse(line);
    EXPECT_EQ(rep["errors"], 0) << line;
    EXPECT_EQ(rep["warnings"], 0) << line;
  }
  EXPECT_EQ(reports, files);
}

}  // namespace panoman::testgltf
