#include "core/io/npy_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/base/error.h"
#include "tests/support/files.h"
#include "tests/support/process.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {
fs::path scratch() {
  const fs::path d = fs::path(PANOMAN_TEST_TMP) / "npy_file" /
                     ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(NpyFile, StreamedArrayOpensWithNumpy) {
  const std::string python = testproc::pythonWithNumpy();
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy";
  const fs::path p = scratch() / "x.npy";
  NpyStreamWriter w(p.string(), DType::Float32, 4, {3, 2, 2});
  for (int i = 0; i < 3; ++i) {
    const float row[4] = {float(i), float(i) + 0.5f, -float(i), 7.0f};
    w.append(row, sizeof row);
  }
  w.commit();
  const std::string script =
      "import numpy as np, sys; a = np.load(sys.argv[1]); "
      "assert a.dtype == np.float32 and a.shape == (3, 2, 2); "
      "assert (a[:, 0, 0] == [0, 1, 2]).all() and (a[:, 1, 1] == 7).all()";
  EXPECT_EQ(testproc::runCommand(python + " -c " + testproc::shellQuoted(script) + " " +
                                 testproc::shellQuoted(p.string())),
            0);
}

TEST(NpyFile, IncompleteStreamLeavesNoFile) {
  const fs::path p = scratch() / "y.npy";
  {
    NpyStreamWriter w(p.string(), DType::Int32, 4, {4});
    const std::int32_t two[2] = {1, 2};
    w.append(two, sizeof two);
    EXPECT_THROW(w.commit(), Error);
    EXPECT_THROW(w.append(two, 3 * sizeof two), Error);
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_TRUE(fs::is_empty(p.parent_path()));
}

TEST(NpyFile, OneShotWriteRoundTripsThroughTheHeader) {
  const fs::path p = scratch() / "z.npy";
  const std::vector<std::int32_t> v = {4, 5, 6};
  writeNpy(p.string(), NpyArray::fromInt32(v, {3}));
  EXPECT_EQ(fs::file_size(p), npyHeaderFor(DType::Int32, 4, {3}).size() + 12);
}

TEST(NpyFile, ReadBackAndRejectDamagedFiles) {
  const fs::path dir = scratch();
  const fs::path p = dir / "r.npy";
  const std::vector<float> v = {1.5f, -2.0f, 3.25f, 4.0f, 5.0f, 6.0f};
  panoman::writeNpy(p.string(), panoman::NpyArray::fromFloats(v, {2, 3}));
  const panoman::NpyArray a = panoman::readNpy(p.string());
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(a.asFloats(), v);

  const std::string bytes = panoman::testfiles::readFile(p);
  panoman::testfiles::writeFile(dir / "short.npy", bytes.substr(0, bytes.size() - 4));
  panoman::testfiles::expectError([&] { panoman::readNpy((dir / "short.npy").string()); },
                                  {"short.npy", "needs 24 bytes"});
  panoman::testfiles::writeFile(dir / "text.npy", "not an array at all");
  panoman::testfiles::expectError([&] { panoman::readNpy((dir / "text.npy").string()); },
                                  {"text.npy", "bad magic"});
  panoman::testfiles::expectError([&] { panoman::readNpy(dir.string()); }, {"is a folder"});
  panoman::testfiles::expectError([&] { panoman::readNpy((dir / "none.npy").string()); },
                                  {"none.npy", "cannot open"});
}
