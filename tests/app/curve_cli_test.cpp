// End-to-end: `panoman component-curve` on `panoman synth --quick` data writes the CSV and the
// chart; bad input is rejected with one line and exit code 2 before anything is written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/files.h"
#include "tests/support/process.h"

namespace fs = std::filesystem;
using panoman::testfiles::readFile;
using panoman::testproc::shellQuoted;

namespace {

const char* kHeader =
    "group,components,vertex_mean_mm,vertex_max_mm,rl_relative_residual,ra_relative_residual,"
    "nnz_per_component,seconds";

fs::path scratch() { return panoman::testfiles::freshScratch("curve_cli"); }

panoman::testproc::Result runCli(const std::string& args, const fs::path& dir) {
  static int n = 0;
  return panoman::testproc::run(shellQuoted(PANOMAN_CLI) + " " + args,
                                dir / ("proc" + std::to_string(n++)));
}

/// The quick dataset in dir/data.
std::string quickData(const fs::path& dir) {
  const std::string data = (dir / "data").string();
  const auto r = runCli("synth --quick --out " + shellQuoted(data), dir);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return data;
}

std::vector<std::string> split(const std::string& s, char by) {
  std::vector<std::string> parts;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, by);) parts.push_back(item);
  return parts;
}

/// Big-endian 32-bit integer at byte `at`.
unsigned bigEndian(const std::string& b, std::size_t at) {
  unsigned v = 0;
  for (std::size_t k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(b[at + k]);
  return v;
}

}  // namespace

TEST(CurveCli, HandCurveWritesCsvAndChart) {
  const fs::path dir = scratch();
  const std::string data = quickData(dir);
  const fs::path csv = dir / "out" / "hand.csv", png = dir / "out" / "hand.png";
  const auto r = runCli("component-curve --data " + shellQuoted(data) +
                            " --group hand --counts 2,4,8 --iterations 2 --out " +
                            shellQuoted(csv.string()) + " --png " + shellQuoted(png.string()),
                        dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;

  const std::vector<std::string> lines = split(readFile(csv), '\n');
  ASSERT_EQ(lines.size(), 4u) << readFile(csv);
  EXPECT_EQ(lines[0], kHeader);
  const int counts[3] = {2, 4, 8};
  for (int i = 0; i < 3; ++i) {
    const std::vector<std::string> f = split(lines[static_cast<std::size_t>(i + 1)], ',');
    ASSERT_EQ(f.size(), 8u) << lines[static_cast<std::size_t>(i + 1)];
    EXPECT_EQ(f[0], "hand");
    EXPECT_EQ(std::stoi(f[1]), counts[i]) << "rows in the order asked";
    std::vector<double> v;
    for (std::size_t k = 2; k < f.size(); ++k) {
      v.push_back(std::stod(f[k]));
      EXPECT_TRUE(std::isfinite(v.back())) << f[k];
      EXPECT_GE(v.back(), 0.0) << f[k];
    }
    EXPECT_GT(v[0], 0.0) << "mean vertex error (mm)";
    EXPECT_LE(v[0], v[1]) << "mean <= max";
    EXPECT_LE(v[2], 1.0 + 1e-9) << "least squares never does worse than zero weights";
    EXPECT_LE(v[3], 1.0 + 1e-9);
    EXPECT_GT(v[4], 0.0) << "non-zeros per component";
  }

  // A PNG of the default chart size.
  const std::string bytes = readFile(png);
  ASSERT_GT(bytes.size(), 33u);
  EXPECT_EQ(bytes.substr(0, 8), "\x89PNG\r\n\x1a\n");
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  EXPECT_EQ(bigEndian(bytes, 16), 800u);
  EXPECT_EQ(bigEndian(bytes, 20), 500u);
}

TEST(CurveCli, BadInputIsRejectedWithOneLineAndWritesNothing) {
  const fs::path dir = scratch();
  const std::string data = quickData(dir);
  const fs::path out = dir / "bad";
  const std::string files = " --out " + shellQuoted((out / "c.csv").string()) + " --png " +
                            shellQuoted((out / "c.png").string());
  for (const auto& [args, parts] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"--data " + shellQuoted((dir / "nope").string()) + " --group hand --counts 2,4",
            {"nope", "no such dataset folder"}},
           {"--data " + shellQuoted(data) + " --group hand --counts 4,2",
            {data + "/hand", "must increase", "4 is followed by 2"}},
           {"--data " + shellQuoted(data) + " --group hand --counts 2,2",
            {data + "/hand", "must increase"}},
           {"--data " + shellQuoted(data) + " --group hand --counts 0,2",
            {data + "/hand", "not positive"}},
           {"--data " + shellQuoted(data) + " --group hand --counts 2,50",
            {data + "/hand", "50 components", "27 frames"}},
           {"--data " + shellQuoted(data) + " --group face --counts 8 --frames 4",
            {data + "/face", "8 components", "4 frames"}},
           {"--data " + shellQuoted(data) + " --group leg --counts 2,4",
            {"--group 'leg'", "unknown group"}}}) {
    const auto r = runCli("component-curve " + args + files, dir);
    EXPECT_EQ(r.exitCode, 2) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << p << " in " << r.err;
    EXPECT_FALSE(fs::exists(out)) << args << ": nothing written, not even the folder";
  }
}
