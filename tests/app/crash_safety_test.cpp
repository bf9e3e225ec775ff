// Nothing lost (issue 7): a program killed, or out of disk space, in the middle of writing a file
// leaves the previous file where it was, intact. The failures are injected with
// PANOMAN_FAULT_INJECT_WRITE (core/io/atomic_file.h) into the real programs.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "core/model/model.h"
#include "tests/support/files.h"
#include "tests/support/process.h"
#include "tests/support/quick_model.h"

using namespace panoman;
namespace fs = std::filesystem;
using testproc::shellQuoted;

namespace {

testproc::Result cli(const std::string& env, const std::string& args, const fs::path& dir) {
  static int n = 0;
  return testproc::run(env + " " + shellQuoted(PANOMAN_CLI) + " " + args,
                       dir / ("proc" + std::to_string(n++)));
}

std::string lastLine(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const auto nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

int temporaries(const fs::path& dir, const std::string& name) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("." + name + ".tmp-", 0) == 0 ||
        e.path().filename().string().rfind(name + ".tmp-", 0) == 0)
      ++n;
  return n;
}

}  // namespace

TEST(CrashSafety, AModelWriteKilledOrOutOfSpaceLeavesThePreviousModel) {
  const fs::path dir = testfiles::freshScratch("crash_safety");
  const fs::path model = dir / "m.npz";
  const std::string build = "build-model --quick --out " + shellQuoted(model.string());
  // The previous model: the shared --quick one (the same command built it).
  fs::copy_file(testmodel::sharedQuickModel(), model);
  const std::string before = testfiles::readFile(model);
  ASSERT_GT(before.size(), 2000000u);

  // Killed (SIGKILL) one megabyte into the new model: no normal exit, the old file intact.
  const auto killed = cli("PANOMAN_FAULT_INJECT_WRITE=m.npz:1000000:kill", build, dir);
  // Killed by a signal: the shell that ran it reports 128 + 9.
  EXPECT_TRUE(killed.exitCode == -1 || killed.exitCode == 128 + 9) << killed.exitCode;
  EXPECT_TRUE(testfiles::readFile(model) == before) << "the previous model is intact";
  EXPECT_NO_THROW(loadModel(model.string()));
  EXPECT_LE(temporaries(dir, "m.npz"), 1) << "at most the killed write's temporary is left";

  // Out of space: exit 2, the error on the last line of stderr (after the progress), the old
  // file intact, no temporary left by this run.
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find("m.npz.tmp-") != std::string::npos) fs::remove(e.path());
  const auto full = cli("PANOMAN_FAULT_INJECT_WRITE=m.npz:1000000:fail", build, dir);
  EXPECT_EQ(full.exitCode, 2) << full.err;
  const std::string last = lastLine(full.err);
  EXPECT_NE(last.find("m.npz"), std::string::npos) << full.err;
  EXPECT_NE(last.find("unchanged"), std::string::npos) << full.err;
  EXPECT_TRUE(testfiles::readFile(model) == before) << "the previous model is intact";
  EXPECT_EQ(temporaries(dir, "m.npz"), 0);

  // The same for an export: a posed .glb over an existing one.
  const fs::path glb = dir / "p.glb";
  const std::string pose = "pose " + shellQuoted(model.string()) + " --out " + shellQuoted(glb.string());
  ASSERT_EQ(cli("", pose, dir).exitCode, 0);
  const std::string glbBefore = testfiles::readFile(glb);
  const auto poseFull = cli("PANOMAN_FAULT_INJECT_WRITE=p.glb:1000:fail", pose + " --beta body.ra.0=0.5", dir);
  EXPECT_EQ(poseFull.exitCode, 2) << poseFull.err;
  EXPECT_TRUE(testfiles::readFile(glb) == glbBefore) << "the previous export is intact";
  EXPECT_EQ(temporaries(dir, "p.glb"), 0);
}
