// End-to-end: `panoman build-model --quick`, then pose, info, eval and bench on the model it
// built; and every bad input of those commands rejected with one line and exit code 2.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/geometry/reconstruct.h"
#include "core/io/gltf_io.h"
#include "core/io/mesh_io.h"
#include "core/io/npy_file.h"
#include "core/io/template_mesh.h"
#include "core/model/model.h"
#include "core/rig/face_rig.h"
#include "core/rig/face_units.h"
#include "tests/support/files.h"
#include "tests/support/process.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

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
  EXPECT_EQ(j.at("theta_mlp").at("hidden").size(), 2u);
  // theta: alpha, the joints' axis-angles, the face rig's expressions and MakeHuman's units.
  const int thetaInputs = 10 + 3 * 54 + static_cast<int>(expressionNames().size()) +
                          static_cast<int>(faceUnitColumnNames().size());
  EXPECT_EQ(j.at("theta_mlp").at("inputs"), thetaInputs);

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
  const TriMesh q = weldByTemplateVertex(readGlb(posed.string()), posed.string());
  ASSERT_EQ(q.V.rows(), templ.V.rows());
  EXPECT_TRUE(q.V.allFinite());
  EXPECT_GT(rigidAlignedMaxError(q.V, templ.V), 1e-3);

  // pose --shape: the asked height is the body's, in the report; a shape in words is one of α.
  const fs::path tall = dir / "tall.glb", shapeReport = dir / "tall.json";
  const auto sh = runCli("pose " + shellQuoted(model) +
                             " --shape gender=1,age=40,height=182,weight=0.6 --out " +
                             shellQuoted(tall.string()) + " --report " + shellQuoted(shapeReport.string()),
                         dir);
  ASSERT_EQ(sh.exitCode, 0) << sh.err;
  {
    const auto r = nlohmann::json::parse(testfiles::readFile(shapeReport));
    EXPECT_NEAR(r.at("height_cm").get<double>(), 182.0, 1.0);
    EXPECT_GT(r.at("weight_kg").get<double>(), 30.0);
    EXPECT_EQ(r.at("alpha").size(), 10u);
    const TriMesh body = weldByTemplateVertex(readGlb(tall.string()), tall.string());
    EXPECT_NEAR(100 * (body.V.col(1).maxCoeff() - body.V.col(1).minCoeff()), 182.0, 1.0);
  }
  expectBadInput(runCli("pose " + shellQuoted(model) + " --shape age=200 --out " +
                            shellQuoted((dir / "x.glb").string()),
                        dir),
                 {"age"});
  expectBadInput(runCli("pose " + shellQuoted(model) + " --shape size=3 --out " +
                            shellQuoted((dir / "x.glb").string()),
                        dir),
                 {"size"});
  expectBadInput(runCli("pose " + shellQuoted(model) + " --shape gender=1 --alpha 1 --out " +
                            shellQuoted((dir / "x.glb").string()),
                        dir),
                 {"--shape", "--alpha"});
  expectBadInput(runCli("pose " + shellQuoted(model) + " --out " + shellQuoted((dir / "x.glb").string()) +
                            " --report " + shellQuoted((dir / "no" / "r.json").string()),
                        dir),
                 {"r.json"});
  expectBadInput(runCli("pose " + shellQuoted(model) + " --face-preset grin --out " +
                            shellQuoted((dir / "x.glb").string()),
                        dir),
                 {"grin", "smile-left"});
  EXPECT_FALSE(fs::exists(dir / "x.glb"));
  {
    // A one-click expression moves the face and only the face (its betas are the face group's).
    const fs::path open = dir / "jaw.obj", rest = dir / "rest.obj";
    ASSERT_EQ(runCli("pose " + shellQuoted(model) +
                         " --face-preset jaw-open=0.8 --face-preset "
                         "blink-left --out " +
                         shellQuoted(open.string()),
                     dir)
                  .exitCode,
              0);
    ASSERT_EQ(
        runCli("pose " + shellQuoted(model) + " --out " + shellQuoted(rest.string()), dir).exitCode,
        0);
    const TriMesh a = readMesh(open.string()), b = readMesh(rest.string());
    ASSERT_EQ(a.V.rows(), b.V.rows());
    EXPECT_GT((a.V - b.V).rowwise().norm().maxCoeff(), 1e-4);
  }

  // pose --joint: the elbow bent as asked (reported within its limits), a mesh written.
  const fs::path bent = dir / "bent.obj", bentReport = dir / "bent.json";
  const auto pj = runCli("pose " + shellQuoted(model) + " --joint elbow_l=90,0,0 --joint " +
                             "knee_r=400,0,0 --out " + shellQuoted(bent.string()) + " --report " +
                             shellQuoted(bentReport.string()),
                         dir);
  ASSERT_EQ(pj.exitCode, 0) << pj.err;
  EXPECT_TRUE(fs::exists(bent));
  const auto bentJson = nlohmann::json::parse(testfiles::readFile(bentReport));
  EXPECT_NEAR(bentJson.at("joints_deg").at("elbow_l").at(0).get<double>(), 90.0, 1e-9);
  EXPECT_LT(bentJson.at("joints_deg").at("knee_r").at(0).get<double>(), 400.0);

  // eval: every key, finite; linear blend skinning loses more of a twisted forearm than the rig.
  const auto ev = runCli("eval --quick --json " + shellQuoted(model), dir);
  ASSERT_EQ(ev.exitCode, 0) << ev.err;
  const auto e = nlohmann::json::parse(ev.out);
  for (const char* key : {"body_mean_mm",
                          "body_mean_mm_components_only",
                          "body_max_mm",
                          "face_mean_mm",
                          "hand_mean_mm",
                          "heldout_motion_mean_mm",
                          "composite_mean_mm",
                          "twist150_area_ratio",
                          "twist150_area_ratio_lbs",
                          "twist90_area_ratio",
                          "nnz_per_edge",
                          "real_shape_mean_mm",
                          "real_shape_local_mean_mm",
                          "joint_error_mm",
                          "joint_error_max_mm",
                          "finger_joint_error_mm",
                          "semantic_height_max_error_cm",
                          "joint_pose_joint_mm",
                          "joint_pose_joint_max_mm",
                          "joint_pose_vertex_mm",
                          "joint_pose_draft_joint_mm",
                          "joint_pose_draft_vertex_mm",
                          "joint_pose_rest_joint_mm",
                          "real_expression_mean_mm",
                          "real_expression_relative",
                          "face_pose_unit_mean_mm",
                          "face_locality_max_mm",
                          "mirror_twice_max_mm"}) {
    ASSERT_TRUE(e.contains(key)) << key;
    EXPECT_TRUE(std::isfinite(e.at(key).get<double>())) << key;
    EXPECT_GE(e.at(key).get<double>(), 0.0) << key;
  }
  EXPECT_LT(e.at("body_mean_mm").get<double>(), e.at("body_max_mm").get<double>());
  EXPECT_LE(e.at("joint_error_mm").get<double>(), e.at("joint_error_max_mm").get<double>());
  // The whole shape space holds the 10 slider components.
  EXPECT_LE(e.at("real_shape_local_mean_mm").get<double>(),
            e.at("real_shape_local_mean_mm_10").get<double>() + 1e-9);
  EXPECT_LT(e.at("twist150_area_ratio_lbs").get<double>(),
            e.at("twist150_area_ratio_rig").get<double>());
  // Real faces: every sculpted unit of the quick evaluation's set, measured on moved vertices.
  EXPECT_EQ(e.at("real_expressions").at("given").at("units").get<int>(), 24);
  EXPECT_GT(e.at("real_expressions").at("given").at("displacement_mm").get<double>(), 0.0);
  EXPECT_FALSE(e.contains("real_expression_held_out_mean_mm"));
  // --only measures the parts it names and no other; a part it does not know is refused.
  const auto only = runCli(
      "eval --quick --json --only joint-posing --joint-stage none " + shellQuoted(model), dir);
  ASSERT_EQ(only.exitCode, 0) << only.err;
  const auto o = nlohmann::json::parse(only.out);
  EXPECT_TRUE(o.contains("joint_pose_joint_mm"));
  EXPECT_FALSE(o.contains("body_mean_mm"));
  EXPECT_FALSE(o.contains("real_expression_mean_mm"));
  EXPECT_NE(runCli("eval --quick --only posing " + shellQuoted(model), dir).exitCode, 0);

  // components: a name beside every id; --filter keeps the matching ones.
  const auto names = runCli("components --json " + shellQuoted(model), dir);
  ASSERT_EQ(names.exitCode, 0) << names.err;
  const auto all = nlohmann::json::parse(names.out).at("components");
  std::size_t total = 0;
  for (int k = 0; k < 2; ++k)
    for (const char* g : {"body", "face", "hand"})
      total += j.at("components").at(k == 0 ? "rl" : "ra").at(g).get<std::size_t>();
  EXPECT_EQ(all.size(), total);
  for (const auto& c : all) EXPECT_FALSE(c.at("region").get<std::string>().empty()) << c;
  const auto ra = runCli("components --json --filter body.ra " + shellQuoted(model), dir);
  ASSERT_EQ(ra.exitCode, 0) << ra.err;
  for (const auto& c : nlohmann::json::parse(ra.out).at("components"))
    EXPECT_EQ(c.at("id").get<std::string>().rfind("body.ra.", 0), 0u) << c;

  // bench measures the model's evaluation.
  const auto b = runCli("bench --json --runs 2 --model " + shellQuoted(model), dir);
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const auto bj = nlohmann::json::parse(b.out);
  EXPECT_GT(bj.at("eval_ms").get<double>(), 0.0);
  for (const char* part : {"blend", "mlp", "g"}) EXPECT_TRUE(bj.at("eval_parts_ms").contains(part));
  EXPECT_GT(bj.at("fit_s").get<double>(), 0.0);
  // ... and a drag session on it, with CGAL's ARAP as a peer (null with a note without CGAL).
  EXPECT_GT(bj.at("drag_step_ms").get<double>(), 0.0);
  EXPECT_LE(bj.at("drag_step_ms").get<double>(), bj.at("drag_max_step_ms").get<double>());
  for (const char* key : {"drag_energy_ratio_10", "drag_refine_energy_ratio"}) {
    EXPECT_TRUE(std::isfinite(bj.at(key).get<double>())) << key;
    EXPECT_GT(bj.at(key).get<double>(), 0.0) << key;
  }
  EXPECT_TRUE(bj.contains("arap_cgal_iteration_ms"));

  // fit: joints and a vertex of the neutral pose moved a little, and a parameter target.
  {
    const PanoManModel m = loadModel(model);
    const Points J = m.jointRegressor * m.shapeMean;
    nlohmann::json c = nlohmann::json::array();
    for (const char* name : {"pelvis", "neck", "head", "wrist_l", "wrist_r", "ankle_l", "ankle_r"}) {
      const int k = static_cast<int>(std::find(m.jointNames.begin(), m.jointNames.end(), name) -
                                     m.jointNames.begin());
      const double dy = std::string(name) == "wrist_l" ? 0.05 : 0.0;
      c.push_back({{"joint", name}, {"position", {J(k, 0), J(k, 1) + dy, J(k, 2)}}});
    }
    c.push_back({{"vertex", 100}, {"position", {m.shapeMean(100, 0), m.shapeMean(100, 1), m.shapeMean(100, 2)}},
                 {"weight", 0.5}});
    c.push_back({{"param", "beta.face.ra.0"}, {"value", 0.3}});
    testfiles::writeFile(dir / "targets.json", nlohmann::json{{"constraints", c}}.dump());
    const fs::path fitted = dir / "fitted.glb", report = dir / "fit.json";
    const auto f = runCli("fit " + shellQuoted(model) + " --targets " +
                              shellQuoted((dir / "targets.json").string()) + " --out " +
                              shellQuoted(fitted.string()) + " --report " + shellQuoted(report.string()),
                          dir);
    ASSERT_EQ(f.exitCode, 0) << f.err;
    const TriMesh fm = weldByTemplateVertex(readGlb(fitted.string()), fitted.string());
    EXPECT_EQ(fm.V.rows(), templ.V.rows());
    EXPECT_TRUE(fm.V.allFinite());
    const auto r = nlohmann::json::parse(testfiles::readFile(report));
    ASSERT_EQ(r.at("constraints").size(), c.size());
    EXPECT_LT(r.at("residual_mean_mm").get<double>(), 5.0);
    std::vector<std::string> stages;
    for (const auto& st : r.at("stages")) stages.push_back(st.at("name"));
    EXPECT_EQ(stages, (std::vector<std::string>{"ik", "g", "face", "body", "hand"}));
    EXPECT_EQ(r.at("beta").at("ra").at("face").size(), static_cast<std::size_t>(m.numComponents(kKindRa, kGroupFace)));

    // Bad targets: one line naming the entry, exit 2, nothing written.
    const fs::path out = dir / "never.obj";
    auto badTargets = [&](const std::string& body, const std::vector<std::string>& parts) {
      testfiles::writeFile(dir / "bad.json", body);
      expectBadInput(runCli("fit " + shellQuoted(model) + " --targets " +
                                shellQuoted((dir / "bad.json").string()) + " --out " + shellQuoted(out.string()),
                            dir),
                     parts);
      EXPECT_FALSE(fs::exists(out)) << body;
    };
    badTargets(R"({"constraints": [{"joint": "tail", "position": [0, 0, 0]}]})",
               {"bad.json", "constraints[0]", "unknown joint 'tail'"});
    badTargets(R"({"constraints": [{"vertex": 1, "position": [0, 0, 0]}, {"vertex": 13380, "position": [0, 0, 0]}]})",
               {"constraints[1]", "out of range"});
    badTargets(R"({"constraints": [{"vertex": 1, "position": [0, 1e999, 0]}]})", {"bad.json", "1e999"});
    badTargets(R"({"constraints": []})", {"bad.json", "empty"});
    badTargets(R"({"constraints": [{"vertex": 1, "position": [0, 0, 0]})", {"bad.json", "malformed JSON"});
  }

  // eval --fit: fits held-out poses from the 127 feature points.
  const auto ef = runCli("eval --fit --quick --json " + shellQuoted(model), dir);
  ASSERT_EQ(ef.exitCode, 0) << ef.err;
  const auto fj = nlohmann::json::parse(ef.out);
  EXPECT_EQ(fj.at("fit_feature_points"), 127);
  for (const char* key : {"fit_feature_mean_mm", "fit_vertex_mean_mm", "fit_seconds_mean",
                          "fit_twist150_area_ratio", "fit_twist150_area_ratio_lbs"}) {
    ASSERT_TRUE(fj.contains(key)) << key;
    EXPECT_TRUE(std::isfinite(fj.at(key).get<double>())) << key;
    EXPECT_GT(fj.at(key).get<double>(), 0.0) << key;
  }
  // The body parts' shares of the vertex error partition it.
  double shares = 0;
  for (const auto& [part, err] : fj.at("fit_vertex_parts").items()) {
    EXPECT_GE(err.at("share_mm").get<double>(), 0.0) << part;
    EXPECT_GE(err.at("mean_mm").get<double>(), err.at("share_mm").get<double>()) << part;
    shares += err.at("share_mm").get<double>();
  }
  EXPECT_EQ(fj.at("fit_vertex_parts").size(), 8u);
  EXPECT_NEAR(shares, fj.at("fit_vertex_mean_mm").get<double>(),
              1e-9 * fj.at("fit_vertex_mean_mm").get<double>());

  // --theta-mlp-from retrains only the theta MLP, on a dataset of the same template.
  const std::string data = (dir / "data").string(), re = (dir / "re.npz").string();
  ASSERT_EQ(runCli("synth --quick --out " + shellQuoted(data), dir).exitCode, 0);
  const auto retrained =
      runCli("build-model --quick --theta-mlp-from " + shellQuoted(model) + " --data " +
                 shellQuoted(data) + " --theta-mlp-hidden 8,12 --out " + shellQuoted(re),
             dir);
  ASSERT_EQ(retrained.exitCode, 0) << retrained.err;
  EXPECT_NE(retrained.out.find("theta mlp: " + std::to_string(thetaInputs) + " -> 8 -> 12"),
            std::string::npos)
      << retrained.out;
  const auto reInfo = nlohmann::json::parse(runCli("info --json " + shellQuoted(re), dir).out);
  EXPECT_EQ(reInfo.at("theta_mlp").at("hidden"), nlohmann::json::array({8, 12}));
  EXPECT_EQ(reInfo.at("mlp"), j.at("mlp"));
  EXPECT_EQ(reInfo.at("nonzeros"), j.at("nonzeros"));
  const auto report = nlohmann::json::parse(testfiles::readFile(dir / "re.train.json"));
  EXPECT_TRUE(report.at("theta_mlp").at("trained").get<bool>());
  EXPECT_GT(report.at("theta_mlp").at("validation").at("mse_zero").get<double>(), 0.0);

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
           {"--alpha 1,2,3,4,5,6,7,8,9,10,11", "10 shape components"},
           {"--joint elbow_l=1,2", "NAME=x,y,z"},
           {"--joint elbow_q=1,2,3", "unknown joint 'elbow_q'"},
           {"--joint elbow_l=1,2,3 --beta body.rl.0=1", "--beta and --joint"}}) {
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

  // build-model --theta-mlp-from: no dataset, two models, a model of another mesh, no theta
  // labels, no theta MLP asked for, a missing model.
  const std::string from = "build-model --theta-mlp-from " + shellQuoted(model);
  const std::string to = " --out " + shellQuoted(built);
  expectBadInput(runCli(from + to, dir), {"--theta-mlp-from", "--data"});
  expectBadInput(
      runCli(from + " --mlp-from " + shellQuoted(model) + " --data " + shellQuoted(data) + to, dir),
      {"--mlp-from", "--theta-mlp-from"});
  {
    const std::string sphere = (dir / "sphere.npz").string();
    saveModel(sphere, testmodel::syntheticModel(testmesh::icosphere(1), {}, 4));
    expectBadInput(runCli("build-model --theta-mlp-from " + shellQuoted(sphere) + " --data " +
                              shellQuoted(data) + to,
                          dir),
                   {"mesh differs"});
  }
  {
    const fs::path bare = dir / "bare";
    fs::copy(data, bare, fs::copy_options::recursive);
    fs::remove(bare / "hand" / "theta.npy");
    expectBadInput(runCli(from + " --data " + shellQuoted(bare.string()) + to, dir),
                   {"hand/theta.npy", "missing"});
  }
  expectBadInput(runCli(from + " --data " + shellQuoted(data) + " --theta-mlp-hidden 0" + to, dir),
                 {"no theta MLP"});
  expectBadInput(runCli("build-model --theta-mlp-from " + shellQuoted((dir / "none.npz").string()) +
                            " --data " + shellQuoted(data) + to,
                        dir),
                 {"none.npz"});
  EXPECT_FALSE(fs::exists(built));
}
