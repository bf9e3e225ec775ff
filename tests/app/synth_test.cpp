// End-to-end: `panoman synth --quick` on the real template, checked independently with numpy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/io/npz.h"
#include "tests/support/process.h"

namespace fs = std::filesystem;
using panoman::testproc::shellQuoted;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(PANOMAN_TEST_TMP) / "synth" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

panoman::testproc::Result runCli(const std::string& args, const fs::path& scratchDir) {
  return panoman::testproc::run(shellQuoted(PANOMAN_CLI) + " " + args, scratchDir);
}

/// Checks one subset with numpy: shapes, dtypes, labels in range, no NaN, every sample's edges
/// within [0.5, 2] of its rest, and at most 0.1 % of triangles folded against their neighbours.
const char* kCheckScript = R"(
import json, sys, numpy as np
d, obj = sys.argv[1], sys.argv[2]
F = np.array([[int(t.split('/')[0]) - 1 for t in l.split()[1:4]] for l in open(obj) if l.startswith('f ')])
meta = json.load(open(d + '/meta.json'))
E = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
# face adjacency through shared edges
he = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
fid = np.tile(np.arange(len(F)), 3)
order = np.lexsort((he[:, 1], he[:, 0]))
pairs = fid[order].reshape(-1, 2)
def normals(V):
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)
def agrees(n):
    s = np.zeros_like(n)
    np.add.at(s, pairs[:, 0], n[pairs[:, 1]])
    np.add.at(s, pairs[:, 1], n[pairs[:, 0]])
    return (n * s).sum(1) > 0
for sub in ['body', 'face', 'hand']:
    v = np.load(f'{d}/{sub}/vertices.npy'); r = np.load(f'{d}/{sub}/rest.npy')
    i = np.load(f'{d}/{sub}/identity.npy'); th = np.load(f'{d}/{sub}/theta.npy')
    assert v.dtype == np.float32 and v.ndim == 3 and v.shape[1:] == (13380, 3), v.shape
    assert r.dtype == np.float32 and r.shape[1:] == (13380, 3)
    assert i.dtype == np.int32 and i.shape == (len(v),) and i.min() >= 0 and i.max() < len(r)
    assert th.dtype == np.float32 and th.shape == (len(v), len(meta['theta_columns']))
    assert np.isfinite(v).all() and np.isfinite(th).all()
    for k in range(len(v)):
        rest = r[i[k]].astype(np.float64); pose = v[k].astype(np.float64)
        ratio = np.linalg.norm(pose[E[:, 0]] - pose[E[:, 1]], axis=1) / \
                np.linalg.norm(rest[E[:, 0]] - rest[E[:, 1]], axis=1)
        assert ratio.min() >= 0.5 - 1e-4 and ratio.max() <= 2.0 + 1e-4, (sub, k, ratio.min(), ratio.max())
        folded = (agrees(normals(rest)) & ~agrees(normals(pose))).mean()
        assert folded <= 1e-3, (sub, k, folded)
    assert (th != 0).any(), sub
# The slider identities are exactly MakeHuman's macro bodies: no local variation on top.
s = np.load(d + '/shape/slider_identities.npy'); P = np.load(d + '/shape/params.npy')
macro = np.where(~(P[:, 8:] != 0).any(1))[0]
assert s.dtype == np.int32 and len(s) == len(macro) and (s == macro).all(), (s, macro)
assert 0 < len(s) < len(P)
print('ok')
)";

}  // namespace

TEST(Synth, QuickDatasetIsCompleteValidAndDeterministic) {
  const std::string python = panoman::testproc::pythonWithNumpy();
  const fs::path a = scratch("a"), b = scratch("b"), work = scratch("work");
  const auto ra = runCli("synth --quick --seed 3 --out " + shellQuoted(a.string()), work);
  ASSERT_EQ(ra.exitCode, 0) << ra.err;
  EXPECT_NE(ra.out.find("explained variance"), std::string::npos);
  const auto rb =
      runCli("synth --quick --seed 3 --threads 1 --out " + shellQuoted(b.string()), work);
  ASSERT_EQ(rb.exitCode, 0) << rb.err;
  // Same seed: the same bytes, whatever the thread count (meta.json holds a timing, so compare
  // the arrays and images).
  for (const char* f :
       {"shape/rest.npy", "shape/params.npy", "shape/slider_identities.npy", "body/vertices.npy",
        "body/theta.npy", "face/vertices.npy", "face/theta.npy", "hand/vertices.npy",
        "hand/identity.npy", "body/contact_sheet.png"}) {
    ASSERT_TRUE(fs::exists(a / f)) << f;
    EXPECT_EQ(panoman::testproc::slurp(a / f), panoman::testproc::slurp(b / f)) << f;
  }
  const auto meta = nlohmann::json::parse(panoman::testproc::slurp(a / "meta.json"));
  EXPECT_EQ(meta.at("joint_names").size(), 55u);
  EXPECT_EQ(meta.at("shape_pca_explained_variance").size(), 10u);
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy";
  ASSERT_EQ(runCli("template --out " + shellQuoted((work / "T.obj").string()), work).exitCode, 0);
  const fs::path script = work / "check.py";
  std::ofstream(script) << kCheckScript;
  const auto check = panoman::testproc::run(python + " " + shellQuoted(script.string()) + " " +
                                                shellQuoted(a.string()) + " " +
                                                shellQuoted((work / "T.obj").string()),
                                            work / "py");
  EXPECT_EQ(check.exitCode, 0) << check.out << check.err;
}

TEST(Synth, HeldOutFaceUnitsAndTheirPartnersNeverShow) {
  const fs::path out = scratch("held"), work = scratch("held-work");
  const auto r =
      runCli("synth --quick --hold-out-units mouth-open,eyebrows-left-up,JawDrop --out " +
                 shellQuoted(out.string()),
             work);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto meta = nlohmann::json::parse(panoman::testproc::slurp(out / "meta.json"));
  const auto names = meta.at("theta_columns").get<std::vector<std::string>>();
  const panoman::NpyArray theta = panoman::readNpy((out / "face" / "theta.npy").string());
  const std::vector<float> t = theta.asFloats();
  ASSERT_EQ(theta.shape.size(), 2u);
  const auto rows = static_cast<std::size_t>(theta.shape[0]),
             cols = static_cast<std::size_t>(theta.shape[1]);
  ASSERT_EQ(cols, names.size());
  std::size_t shownUnits = 0;
  for (std::size_t c = 0; c < cols; ++c) {
    double used = 0;
    for (std::size_t i = 0; i < rows; ++i) used += std::abs(t[i * cols + c]);
    const std::string& n = names[c];
    if (n == "expression.unit.mouth-open" || n == "expression.unit.eyebrows-left-up" ||
        n == "expression.unit.eyebrows-right-up" || n == "expression.poseunit.JawDrop")
      EXPECT_EQ(used, 0.0) << n;
    else if (n.rfind("expression.unit.", 0) == 0 || n.rfind("expression.poseunit.", 0) == 0)
      shownUnits += used > 0;
  }
  EXPECT_GT(shownUnits, 0u);
  const auto bad = runCli(
      "synth --quick --hold-out-units mouth-shut --out " + shellQuoted((work / "x").string()),
      work / "p");
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_NE(bad.err.find("mouth-shut"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
}

TEST(Synth, BadInputIsRejectedWithOneLine) {
  const fs::path work = scratch("bad");
  fs::create_directories(work);
  const auto noBvh =
      runCli("synth --quick --bvh-dir /nonexistent --out " + shellQuoted((work / "x").string()),
             work / "p1");
  EXPECT_EQ(noBvh.exitCode, 2);
  EXPECT_NE(noBvh.err.find("01_01.bvh"), std::string::npos) << noBvh.err;
  std::ofstream(work / "file") << "not a folder";
  const auto blocked =
      runCli("synth --quick --out " + shellQuoted((work / "file").string()), work / "p2");
  EXPECT_EQ(blocked.exitCode, 2) << blocked.err;
  EXPECT_EQ(std::count(blocked.err.begin(), blocked.err.end(), '\n'), 1) << blocked.err;
  EXPECT_EQ(runCli("synth --quick --seed -1 --out x", work / "p3").exitCode, 2);
  EXPECT_EQ(runCli("synth --quick --threads 0 --out x", work / "p4").exitCode, 2);
}
