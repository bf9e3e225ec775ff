// End-to-end: the real `panoman` program on the real template.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <utility>

#include "core/geometry/reconstruct.h"
#include "core/io/mesh_io.h"
#include "core/io/npz.h"
#include "core/io/template_mesh.h"
#include "core/model/model.h"
#include "core/rig/articulation.h"
#include "core/rig/skeleton.h"
#include "tests/support/process.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
namespace fs = std::filesystem;
using testproc::shellQuoted;

namespace {

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { mesh = new TriMesh(loadTemplate()); }
  static void TearDownTestSuite() { delete mesh; }
  // A folder of each test's own: ctest runs tests in parallel processes.
  void SetUp() override {
    dir = new fs::path(fs::path(PANOMAN_TEST_TMP) / "cli" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(*dir);
    fs::create_directories(*dir);
  }
  void TearDown() override { delete dir; }
  static testproc::Result panoman(const std::string& args) {
    return testproc::run(shellQuoted(PANOMAN_CLI) + " " + args, *dir / "proc");
  }
  static std::string path(const std::string& name) { return shellQuoted((*dir / name).string()); }
  static std::string raw(const std::string& name) { return (*dir / name).string(); }

  /// Exit code 2 and a single line on stderr that contains `needle`.
  static void expectBadInput(const std::string& args, const std::string& needle) {
    const auto r = panoman(args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }

  static fs::path* dir;
  static TriMesh* mesh;
};
fs::path* Cli::dir = nullptr;
TriMesh* Cli::mesh = nullptr;

}  // namespace

TEST_F(Cli, TemplateWritesTheFileOrder) {
  ASSERT_EQ(panoman("template --out " + path("T.obj")).exitCode, 0);
  const TriMesh t = readMesh(raw("T.obj"));
  EXPECT_EQ(t.V.rows(), 13380);
  EXPECT_EQ(t.V, mesh->V);
  EXPECT_EQ(t.F, mesh->F);
}

TEST_F(Cli, SkeletonWritesTheCommittedAsset) {
  const auto r =
      panoman("skeleton --out " + path("s.json") + " --obj " + path("s.obj") + " --table");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const int n = static_cast<int>(mesh->V.rows());
  const Skeleton made = readSkeleton(raw("s.json"), n);
  const Skeleton committed = readSkeleton(std::string(PANOMAN_ASSETS_DIR) + "/skeleton.json", n);
  EXPECT_EQ(made.names, committed.names);
  EXPECT_EQ(made.parents, committed.parents);
  EXPECT_LT(
      (regressJoints(made, mesh->V) - regressJoints(committed, mesh->V)).cwiseAbs().maxCoeff(),
      1e-9);
  // The table: a header and one line per joint; the viewing mesh: template plus 55 octahedra.
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 56);
  EXPECT_NE(r.out.find("elbow_l"), std::string::npos);
  const TriMesh view = readMesh(raw("s.obj"));
  EXPECT_EQ(view.V.rows(), mesh->V.rows() + 6 * 55);
  EXPECT_EQ(view.F.rows(), mesh->F.rows() + 8 * 55);
  expectBadInput("skeleton --out " + path("no/such/folder/s.json"), "s.json");
}

TEST_F(Cli, RlaThenReconstructRoundTripsAnArticulatedPose) {
  writeMesh(raw("rest.obj"), *mesh);
  const Points pose = articulateLimb(mesh->V, templateLeftArm(), 1.3, -1.1);
  writeMesh(raw("pose.obj"), TriMesh{pose, mesh->F});
  ASSERT_EQ(panoman("rla " + path("rest.obj") + " " + path("pose.obj") + " --out " + path("x.npz"))
                .exitCode,
            0);
  const NpzArchive a = readNpz(raw("x.npz"));
  const Topology topo(mesh->F, static_cast<int>(mesh->V.rows()));
  const std::int64_t ne = topo.numEdges();
  EXPECT_NO_THROW(requireArray(a, "x.npz", "rl", DType::Float64, {ne}));
  EXPECT_NO_THROW(requireArray(a, "x.npz", "ra", DType::Float64, {ne}));
  EXPECT_NO_THROW(requireArray(a, "x.npz", "edges", DType::Int32, {ne, 2}));

  ASSERT_EQ(
      panoman("reconstruct " + path("rest.obj") + " " + path("x.npz") + " --out " + path("out.obj"))
          .exitCode,
      0);
  const TriMesh out = readMesh(raw("out.obj"));
  ASSERT_EQ(out.V.rows(), mesh->V.rows());
  EXPECT_EQ(out.F, mesh->F);
  EXPECT_LT(rigidAlignedMaxError(out.V, pose), 1e-6);
}

TEST_F(Cli, RlaFileOpensWithNumpy) {
  const std::string python = testproc::pythonWithNumpy();
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy";
  writeMesh(raw("rest2.obj"), *mesh);
  ASSERT_EQ(
      panoman("rla " + path("rest2.obj") + " " + path("rest2.obj") + " --out " + path("zero.npz"))
          .exitCode,
      0);
  const std::string script =
      "import numpy as np, sys; d = np.load(sys.argv[1]); e = d['edges'];"
      "assert d['rl'].dtype == np.float64 and d['ra'].dtype == np.float64;"
      "assert e.dtype == np.int32 and e.shape == (d['rl'].shape[0], 2);"
      "assert (e[:, 0] < e[:, 1]).all() and e.max() < 13380;"
      "assert not d['rl'].any() and not d['ra'].any()";
  EXPECT_EQ(testproc::runCommand(python + " -c " + shellQuoted(script) + " " + path("zero.npz")),
            0);
}

TEST_F(Cli, BenchPrintsOneJsonObject) {
  const auto r = panoman("bench --json --runs 3");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j.at("g_ms").get<double>(), 0.0);
  EXPECT_LT(j.at("g_roundtrip_max_error_m").get<double>(), 1e-6);
  for (const char* part : {"connection_ms", "frames_ms", "orthonormal_ms", "poisson_ms"})
    EXPECT_GE(j.at("g_parts").at(part).get<double>(), 0.0);
  EXPECT_TRUE(j.contains("drag_step_ms"));  // null with a note when there is no built-in model
}

// --only runs just the named sections; an unknown one is named in a one-line message.
TEST_F(Cli, BenchOnlyRunsTheNamedSections) {
  const auto r = panoman("bench --json --runs 2 --only g");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j.at("g_ms").get<double>(), 0.0);
  EXPECT_FALSE(j.contains("eval_ms"));
  EXPECT_FALSE(j.contains("drag_step_ms"));
  EXPECT_FALSE(j.contains("fit_s"));
  expectBadInput("bench --json --only g,evaluation", "evaluation");
}

TEST_F(Cli, HelpAndUsageErrors) {
  for (const char* sub : {"", "template ", "skeleton ", "rla ", "reconstruct ", "bench "})
    EXPECT_EQ(panoman(std::string(sub) + "--help").exitCode, 0) << sub;
  EXPECT_EQ(panoman("").exitCode, 2);
  EXPECT_EQ(panoman("no-such-command").exitCode, 2);
  EXPECT_EQ(panoman("template").exitCode, 2);  // --out missing
}

TEST_F(Cli, MissingTemplateNamesThePackage) {
  expectBadInput("template --template /nonexistent/human.zae --out " + path("t.obj"),
                 "assimp-testmodels");
  EXPECT_FALSE(fs::exists(raw("t.obj")));
}

TEST_F(Cli, PoseWithAnotherVertexCountIsRejected) {
  writeMesh(raw("rest3.obj"), *mesh);
  {
    std::ofstream f(raw("small.obj"));
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
  }
  expectBadInput("rla " + path("rest3.obj") + " " + path("small.obj") + " --out " + path("r.npz"),
                 "vertices");
  EXPECT_FALSE(fs::exists(raw("r.npz")));
}

TEST_F(Cli, OpenRestMeshIsRejectedByReconstruct) {
  TriMesh open{mesh->V, mesh->F.topRows(mesh->F.rows() - 2)};
  writeMesh(raw("open.obj"), open);
  writeMesh(raw("rest4.obj"), *mesh);
  ASSERT_EQ(
      panoman("rla " + path("rest4.obj") + " " + path("rest4.obj") + " --out " + path("z4.npz"))
          .exitCode,
      0);
  expectBadInput(
      "reconstruct " + path("open.obj") + " " + path("z4.npz") + " --out " + path("o.obj"), "open");
  EXPECT_FALSE(fs::exists(raw("o.obj")));
}

TEST_F(Cli, DamagedRlaFilesAreRejected) {
  writeMesh(raw("rest5.obj"), *mesh);
  const Topology topo(mesh->F, static_cast<int>(mesh->V.rows()));
  const std::int64_t ne = topo.numEdges();
  std::vector<std::int32_t> edges(topo.edges().data(), topo.edges().data() + 2 * ne);
  const std::vector<double> zeros(ne, 0.0);
  auto base = [&] {
    NpzArchive a;
    a["rl"] = NpyArray::fromDoubles(zeros, {ne});
    a["ra"] = NpyArray::fromDoubles(zeros, {ne});
    a["edges"] = NpyArray::fromInt32(edges, {ne, 2});
    return a;
  };
  auto check = [&](const std::string& name, NpzArchive a, const std::string& needle) {
    writeNpz(raw(name), a);
    expectBadInput(
        "reconstruct " + path("rest5.obj") + " " + path(name) + " --out " + path("never.obj"),
        needle);
    EXPECT_FALSE(fs::exists(raw("never.obj")));
  };
  NpzArchive missing = base();
  missing.erase("ra");
  check("missing.npz", missing, "'ra'");
  NpzArchive shortRl = base();
  shortRl["rl"] = NpyArray::fromDoubles(std::vector<double>(ne - 1, 0.0), {ne - 1});
  check("short.npz", shortRl, "'rl'");
  NpzArchive nan = base();
  std::vector<double> bad = zeros;
  bad[10] = std::numeric_limits<double>::quiet_NaN();
  nan["ra"] = NpyArray::fromDoubles(bad, {ne});
  check("nan.npz", nan, "nan");
  NpzArchive otherMesh = base();
  std::vector<std::int32_t> shuffled = edges;
  std::swap(shuffled[1], shuffled[3]);  // edges 0 and 1 share vertex 0: swap their far ends
  otherMesh["edges"] = NpyArray::fromInt32(shuffled, {ne, 2});
  check("other.npz", otherMesh, "another mesh");
  {
    std::ofstream f(raw("truncated.npz"), std::ios::binary);
    f << "PK\x03\x04garbage";
  }
  expectBadInput("reconstruct " + path("rest5.obj") + " " + path("truncated.npz") + " --out " +
                     path("never.obj"),
                 "truncated.npz");
}

TEST_F(Cli, NonManifoldMeshIsRejected) {
  {
    std::ofstream f(raw("fin.obj"));  // a tetrahedron with a fin on edge 1-2
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\n"
         "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\nf 1 2 5\n";
  }
  expectBadInput("rla " + path("fin.obj") + " " + path("fin.obj") + " --out " + path("f.npz"),
                 "manifold");
  EXPECT_FALSE(fs::exists(raw("f.npz")));
}

TEST_F(Cli, OffAndStlGoInAndOut) {
  // OFF keeps the template's vertex order; STL is welded, so only its triangle count is the
  // template's. Both are read back by the next command.
  for (const char* name : {"T.off", "T.stl"}) {
    ASSERT_EQ(panoman("template --out " + path(name)).exitCode, 0) << name;
    const TriMesh t = readMesh(raw(name));
    EXPECT_EQ(t.F.rows(), mesh->F.rows()) << name;
    const auto r = panoman("rla " + path(name) + " " + path(name) + " --out " + path("x.npz"));
    EXPECT_EQ(r.exitCode, 0) << name << "\n" << r.err;
  }
  EXPECT_EQ(readMesh(raw("T.off")).F, mesh->F);
}

TEST_F(Cli, BadOffStlAndOmAreRejectedWithOneLine) {
  const std::pair<const char*, const char*> files[] = {
      {"bad.off", "OFF\n3 1 0\n0 abc 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"fin.off", "OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0 -1 0\n3 0 1 2\n3 0 1 3\n"
                  "3 0 1 4\n"},
      {"bad.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"},
      {"m.om", "OMP\x02"},
  };
  for (const auto& [name, text] : files) {
    {
      std::ofstream f(raw(name), std::ios::binary);
      f << text;
    }
    expectBadInput("rla " + path(name) + " " + path(name) + " --out " + path("f.npz"), name);
    EXPECT_FALSE(fs::exists(raw("f.npz")));
  }
}

TEST_F(Cli, FaceLandmarksWritesTheAsset) {
  ASSERT_EQ(panoman("face-landmarks --out " + path("lm.json")).exitCode, 0);
  std::ifstream a(raw("lm.json")), b(std::string(PANOMAN_ASSETS_DIR) + "/face_landmarks.json");
  const std::string written((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string stored((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  EXPECT_EQ(written, stored);
}

TEST_F(Cli, ExpressionPosesTheTemplate) {
  ASSERT_EQ(panoman("expression smile_L=0.5 blink_R --out " + path("F.obj")).exitCode, 0);
  const TriMesh f = readMesh(raw("F.obj"));
  EXPECT_EQ(f.F, mesh->F);
  EXPECT_GT((f.V - mesh->V).rowwise().norm().maxCoeff(), 0.003);
  expectBadInput("expression grin --out " + path("G.obj"), "no expression called 'grin'");
  expectBadInput("expression smile_L=much --out " + path("G.obj"), "NAME=WEIGHT");
}

TEST_F(Cli, InfoSummarisesAModelAndRejectsADamagedOne) {
  const PanoManModel m = testmodel::syntheticModel(testmesh::icosphere(1), {}, 21);
  saveModel(raw("m.npz"), m);
  const auto r = panoman("info " + path("m.npz") + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("vertices").get<int>(), m.numVertices());
  EXPECT_EQ(j.at("edges").get<int>(), m.numEdges());
  EXPECT_EQ(j.at("path").get<std::string>(), raw("m.npz"));
  EXPECT_EQ(panoman("info " + path("m.npz")).exitCode, 0);
  NpzArchive a = readNpz(raw("m.npz"));
  a.erase("shape_basis");
  writeNpz(raw("bad.npz"), a);
  expectBadInput("info " + path("bad.npz"), "shape_basis");
  // No MODEL and no built-in model: the message names the command that builds it.
  const auto none = testproc::run("PANOMAN_MODEL=" + shellQuoted(raw("absent.npz")) + " " +
                                      shellQuoted(PANOMAN_CLI) + " info",
                                  *dir / "proc-none");
  EXPECT_EQ(none.exitCode, 2) << none.err;
  EXPECT_NE(none.err.find("build-model"), std::string::npos) << none.err;
  EXPECT_EQ(std::count(none.err.begin(), none.err.end(), '\n'), 1) << none.err;
}
