// End-to-end: `panoman build-model --quick`, then pose, info, eval and bench on the model it
// built; and every bad input of those commands rejected with one line and exit code 2.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/mesh_io.h"
#include "core/model.h"
#include "core/npy_file.h"
#include "core/reconstruct.h"
#include "core/template_mesh.h"
#include "tests/support/files.h"
#include "tests/support/process.h"
#include "tests/support/synthetic_model.h"

using namespace panoman;
namespace fs = std::filesystem;
using testproc::shellQuoted;

namespace {

fs::path scratch() { return testfiles::freshScratch("model_cli"); }

testproc::Result runCli(const std::string& args, const fs::path& dir,
                         const std::string& env = "") {
  static int n = 0;
  return testproc::run(env + " " + shellQuoted(PANOMAN_CLI) + " " + args,
                       dir / ("proc" + std::to_string(n++)));
}

/// Exit code 2, one line on stderr holding every part.
void expectBadInput(const testproc::Result& r, const std::vector<std::string>& parts) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << p << " in " << r.err;
}

}  // namespace

TEST(ModelCli, BuildPoseInfoEvalBench) {
  const fs::path dir = scratch();
  const std::string model = (dir / "quick.npz").string();
  const auto built = runCli("build-model --quick --out " + shellQuoted(model), dir);
  ASSERT_EQ(built.exitCode, 0) << built.err;
  ASSERT_TRUE(fs::exists(model));
  EXPECT_TRUE(fs::exists(dir / "quick.train.json"));
  EXPECT_FALSE(fs::exists(dir / "quick.data")) << "the synthesised data is removed";

  // info describes it.
  const auto info = runCli("info --json " + shellQuoted(model), dir);
  ASSERT_EQ(info.exitCode, 0) << info.err;
  const auto j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j.at("path"), model);
  EXPECT_EQ(j.at("vertices"), 13380);
  EXPECT_GT(j.at("mlp").at("hidden").get<int>(), 0);

  // pose: the neutral pose is the template; a beta and an alpha change it; .glb works too.
  const TriMesh templ = loadTemplate();
  const fs::path neutral = dir / "neutral.obj", posed = dir / "posed.glb";
  ASSERT_EQ(runCli("pose " + shellQuoted(model) + " --out " + shellQuoted(neutral.string()), dir)
                .exitCode,
            0);
  const TriMesh n = readMesh(neutral.string());
  ASSERT_EQ(n.V.rows(), templ.V.rows());
  EXPECT_EQ(n.F, templ.F);
  EXPECT_LT((n.V - templ.V).cwiseAbs().maxCoeff(), 1e-5);
  const auto p = runCli("pose " + shellQuoted(model) +
                             " --alpha 1,-0.5 --beta body.ra.0=0.8 --beta hand.rl.1=-0.5 --out " +
                             shellQuoted(posed.string()),
                         dir);
  ASSERT_EQ(p.exitCode, 0) << p.err;
  const TriMesh q = readMesh(posed.string());
  ASSERT_EQ(q.V.rows(), templ.V.rows());
  EXPECT_TRUE(q.V.allFinite());
  EXPECT_GT(rigidAlignedMaxError(q.V, templ.V), 1e-3);

  // eval: every key, finite; linear blend skinning loses more of a twisted forearm than the rig.
  const auto ev = runCli("eval --quick --json " + shellQuoted(model), dir);
  ASSERT_EQ(ev.exitCode, 0) << ev.err;
  const auto e = nlohmann::json::parse(ev.out);
  for (const char* key :
       {"body_mean_mm", "body_mean_mm_components_only", "body_max_mm", "face_mean_mm",
        "hand_mean_mm", "heldout_motion_mean_mm", "composite_mean_mm", "twist150_area_ratio",
        "twist150_area_ratio_lbs", "twist90_area_ratio", "nnz_per_edge"}) {
    ASSERT_TRUE(e.contains(key)) << key;
    EXPECT_TRUE(std::isfinite(e.at(key).get<double>())) << key;
    EXPECT_GE(e.at(key).get<double>(), 0.0) << key;
  }
  EXPECT_LT(e.at("body_mean_mm").get<double>(), e.at("body_max_mm").get<double>());
  EXPECT_LT(e.at("twist150_area_ratio_lbs").get<double>(),
            e.at("twist150_area_ratio_rig").get<double>());

  // bench measures the model's evaluation.
  const auto b = runCli("bench --json --runs 2 --model " + shellQuoted(model), dir);
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const auto bj = nlohmann::json::parse(b.out);
  EXPECT_GT(bj.at("eval_ms").get<double>(), 0.0);
  for (const char* part : {"blend", "mlp", "g"}) EXPECT_TRUE(bj.at("eval_parts_ms").contains(part));
  // ... and a drag session on it, with CGAL's ARAP as a peer (null with a note without CGAL).
  EXPECT_GT(bj.at("drag_step_ms").get<double>(), 0.0);
  EXPECT_LE(bj.at("drag_step_ms").get<double>(), bj.at("drag_max_step_ms").get<double>());
  for (const char* key : {"drag_energy_ratio_10", "drag_refine_energy_ratio"}) {
    EXPECT_TRUE(std::isfinite(bj.at(key).get<double>())) << key;
    EXPECT_GT(bj.at(key).get<double>(), 0.0) << key;
  }
  EXPECT_TRUE(bj.contains("arap_cgal_iteration_ms"));

  // Without MODEL the commands use the built-in model ($PANOMAN_MODEL here).
  const auto builtin =
      runCli("info --json", dir, "PANOMAN_MODEL=" + shellQuoted(model));
  ASSERT_EQ(builtin.exitCode, 0) << builtin.err;
  EXPECT_EQ(nlohmann::json::parse(builtin.out).at("path"), model);
}

TEST(ModelCli, BadInputIsRejectedWithOneLine) {
  const fs::path dir = scratch();
  const TriMesh templ = loadTemplate();
  const std::string model = (dir / "m.npz").string();
  saveModel(model, testmodel::syntheticModel(templ, {}, 3));
  const std::string out = (dir / "out.obj").string();

  // pose
  for (const auto& [arg, part] : std::vector<std::pair<std::string, std::string>>{
           {"--beta leg.rl.0=1", "unknown group 'leg'"},
           {"--beta body.xx.0=1", "unknown kind 'xx'"},
           {"--beta body.rl.99=1", "index out of range"},
           {"--beta body.rl.0=abc", "not a finite number"},
           {"--beta body.rl.0=nan", "not a finite number"},
           {"--beta body.rl=1", "GROUP.KIND.INDEX=VALUE"},
           {"--alpha 1,2,x", "--alpha"},
           {"--alpha 1,2,3,4,5,6,7,8,9,10,11", "10 shape components"}}) {
    expectBadInput(runCli("pose " + shellQuoted(model) + " " + arg + " --out " + shellQuoted(out), dir),
                   {part});
    EXPECT_FALSE(fs::exists(out)) << arg;
  }
  expectBadInput(runCli("pose " + shellQuoted((dir / "none.npz").string()) + " --out " +
                             shellQuoted(out),
                         dir),
                 {"none.npz"});
  expectBadInput(runCli("pose --out " + shellQuoted(out), dir,
                         "PANOMAN_MODEL=" + shellQuoted((dir / "absent.npz").string())),
                 {"absent.npz", "build-model"});
  expectBadInput(runCli("eval --quick", dir,
                         "PANOMAN_MODEL=" + shellQuoted((dir / "absent.npz").string())),
                 {"build-model"});

  // build-model: a missing folder, a dataset of another mesh, too few samples, NaN.
  const std::string data = (dir / "data").string();
  ASSERT_EQ(runCli("synth --quick --out " + shellQuoted(data), dir).exitCode, 0);
  const std::string built = (dir / "built.npz").string();
  expectBadInput(runCli("build-model --data " + shellQuoted((dir / "nope").string()) +
                             " --out " + shellQuoted(built),
                         dir),
                 {"nope", "no such dataset folder"});
  expectBadInput(runCli("build-model --quick --data " + shellQuoted(data) +
                             " --components 500,4,4 --out " + shellQuoted(built),
                         dir),
                 {"body", "too few"});
  expectBadInput(runCli("build-model --quick --out " + shellQuoted((dir / "m.obj").string()), dir),
                 {".npz"});
  {
    const fs::path other = dir / "other";
    fs::copy(data, other, fs::copy_options::recursive);
    const std::string f = (other / "shape" / "rest.npy").string();
    NpyArray a = readNpy(f);
    std::vector<float> v = a.asFloats();
    v.resize(static_cast<std::size_t>(a.shape[0]) * 200 * 3);
    writeNpy(f, NpyArray::fromFloats(v, {a.shape[0], 200, 3}));
    expectBadInput(runCli("build-model --quick --data " + shellQuoted(other.string()) +
                               " --out " + shellQuoted(built),
                           dir),
                   {"shape/rest.npy", "200 vertices"});
  }
  {
    const fs::path nan = dir / "nan";
    fs::copy(data, nan, fs::copy_options::recursive);
    const std::string f = (nan / "body" / "vertices.npy").string();
    NpyArray a = readNpy(f);
    std::vector<float> v = a.asFloats();
    v[123] = std::nanf("");
    writeNpy(f, NpyArray::fromFloats(v, a.shape));
    expectBadInput(runCli("build-model --quick --data " + shellQuoted(nan.string()) +
                               " --out " + shellQuoted(built),
                           dir),
                   {"body/vertices.npy", "nan"});
  }
  EXPECT_FALSE(fs::exists(built));
}
