// The in-memory readers (parseNpz, parseMesh, parseGlb, parseFitTargetsText, and the editor's
// parseSession) are what the fuzz targets exercise; the programs read files. These tests check
// that the two are one reader: on a good file and on damaged copies of it (truncated at many
// lengths, bytes flipped at many places), the file reader and the in-memory reader either both
// accept it with the same result or both reject it with the same message.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "app/editor/session_file.h"
#include "core/base/error.h"
#include "core/io/gltf_io.h"
#include "core/io/makehuman.h"
#include "core/io/mesh_io.h"
#include "core/io/npz.h"
#include "core/solve/fit.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

namespace fs = std::filesystem;
using namespace panoman;

namespace {

/// The good bytes and damaged copies: truncated to 0, 1, 2, 3 bytes and at 24 evenly spaced
/// lengths, and with one byte inverted at 48 evenly spaced places.
std::vector<std::string> variantsOf(const std::string& good) {
  std::vector<std::string> out{good};
  const std::size_t n = good.size();
  for (std::size_t len : {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{3}})
    if (len < n) out.push_back(good.substr(0, len));
  for (std::size_t i = 1; i <= 24; ++i) out.push_back(good.substr(0, n * i / 25));
  for (std::size_t i = 0; i < 48 && n > 0; ++i) {
    std::string v = good;
    const std::size_t at = (n - 1) * i / 47;
    v[at] = static_cast<char>(~static_cast<unsigned char>(v[at]));
    out.push_back(std::move(v));
  }
  return out;
}

/// What one reader made of one input: its result, or its panoman::Error message.
template <class T>
struct Outcome {
  std::optional<T> value;
  std::string error;
};

template <class T>
Outcome<T> outcomeOf(const std::function<T()>& read) {
  Outcome<T> o;
  try {
    o.value = read();
  } catch (const Error& e) {
    o.error = e.what();
  }
  return o;
}

/// For every variant of `good`: writes it to `path`, reads it with `fromFile(path)` and with
/// `fromMemory(bytes, path)`, and expects the same outcome (`same` compares results). Returns
/// how many variants were rejected, so a caller can check that the damage was noticed at all.
template <class T>
int expectOneReader(const fs::path& path, const std::string& good,
                    const std::function<T(const std::string&)>& fromFile,
                    const std::function<T(const std::string&, const std::string&)>& fromMemory,
                    const std::function<bool(const T&, const T&)>& same) {
  int rejected = 0;
  int index = 0;
  for (const std::string& bytes : variantsOf(good)) {
    testfiles::writeFile(path, bytes);
    const Outcome<T> a = outcomeOf<T>([&] { return fromFile(path.string()); });
    const Outcome<T> b = outcomeOf<T>([&] { return fromMemory(bytes, path.string()); });
    SCOPED_TRACE("variant " + std::to_string(index++) + " (" + std::to_string(bytes.size()) +
                 " bytes)");
    EXPECT_EQ(a.value.has_value(), b.value.has_value()) << a.error << " | " << b.error;
    EXPECT_EQ(a.error, b.error);
    if (a.value && b.value) {
      EXPECT_TRUE(same(*a.value, *b.value));
    }
    if (!a.value) ++rejected;
  }
  return rejected;
}

std::span<const std::uint8_t> spanOf(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

bool sameArchive(const NpzArchive& a, const NpzArchive& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [name, x] : a) {
    const auto it = b.find(name);
    if (it == b.end()) return false;
    const NpyArray& y = it->second;
    if (x.dtype != y.dtype || x.shape != y.shape || x.itemsize != y.itemsize || x.bytes != y.bytes)
      return false;
  }
  return true;
}

bool sameMesh(const TriMesh& a, const TriMesh& b) { return a.V == b.V && a.F == b.F; }

}  // namespace

TEST(ParseInMemory, NpzMatchesReadNpz) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  NpzArchive arrays;
  const std::vector<double> positions{0.5, -1.25, 3.0, 4.5, 5.0, -6.0};
  const std::vector<std::int32_t> faces{0, 1, 2};
  arrays.emplace("positions", NpyArray::fromDoubles(positions, {2, 3}));
  arrays.emplace("faces", NpyArray::fromInt32(faces, {1, 3}));
  for (const bool compress : {false, true}) {
    const fs::path path = dir / (compress ? "deflated.npz" : "stored.npz");
    writeNpz(path.string(), arrays, compress);
    const std::string good = testfiles::readFile(path);
    const int rejected = expectOneReader<NpzArchive>(
        path, good, [](const std::string& p) { return readNpz(p); },
        [](const std::string& bytes, const std::string& p) { return parseNpz(spanOf(bytes), p); },
        sameArchive);
    EXPECT_GT(rejected, 0);
    EXPECT_TRUE(sameArchive(parseNpz(spanOf(good), path.string()), arrays));
  }
}

TEST(ParseInMemory, MeshFilesMatchReadMesh) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  const TriMesh mesh = testmesh::icosphere(1);
  for (const char* name : {"mesh.obj", "mesh.ply", "mesh.off", "mesh.stl", "mesh.glb"}) {
    SCOPED_TRACE(name);
    const fs::path path = dir / name;
    writeMesh(path.string(), mesh);
    const std::string good = testfiles::readFile(path);
    const int rejected = expectOneReader<TriMesh>(
        path, good, [](const std::string& p) { return readMesh(p); },
        [](const std::string& bytes, const std::string& p) { return parseMesh(bytes, p); },
        sameMesh);
    EXPECT_GT(rejected, 0);
    // STL is welded: its vertices are numbered in order of first appearance.
    if (path.extension() != ".stl") {
      EXPECT_EQ(parseMesh(good, path.string()).F, mesh.F);
    }
  }
  // The format comes from the name, as for files.
  testfiles::expectError([] { (void)parseMesh("v 0 0 0\n", "mesh.3ds"); }, {"mesh.3ds", ".3ds"});
}

TEST(ParseInMemory, GlbMatchesReadGlb) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  const TriMesh mesh = testmesh::icosphere(1);
  GlbOptions options;
  options.morphTargets.emplace_back("lift", (mesh.V.array() + 0.25).matrix());
  const fs::path path = dir / "morph.glb";
  writeGlb(path.string(), mesh.V, mesh.F, options);
  const std::string good = testfiles::readFile(path);
  const int rejected = expectOneReader<GlbMesh>(
      path, good, [](const std::string& p) { return readGlb(p); },
      [](const std::string& bytes, const std::string& p) { return parseGlb(spanOf(bytes), p); },
      [](const GlbMesh& a, const GlbMesh& b) {
        return a.V == b.V && a.F == b.F && a.normals == b.normals &&
               a.targetNames == b.targetNames && a.targets == b.targets;
      });
  EXPECT_GT(rejected, 0);
  EXPECT_EQ(parseGlb(spanOf(good), path.string()).targetNames, std::vector<std::string>{"lift"});
}

TEST(ParseInMemory, FitTargetsMatchReadFitTargets) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  const PanoManModel model = testmodel::syntheticModel(testmesh::icosphere(0), {}, 3);
  const std::string good =
      R"({"constraints": [{"vertex": 3, "position": [0.1, -0.2, 0.3], "weight": 2},)"
      R"( {"joint": ")" + model.jointNames[1] + R"(", "position": [1, 2, 3]},)"
      R"( {"param": "alpha.2", "value": 0.5}, {"param": "beta.face.ra.1", "value": -1}]})";
  const fs::path path = dir / "targets.json";
  const int rejected = expectOneReader<FitTargets>(
      path, good, [&](const std::string& p) { return readFitTargets(p, model); },
      [&](const std::string& text, const std::string& p) {
        return parseFitTargetsText(text, model, p);
      },
      [](const FitTargets& a, const FitTargets& b) {
        if (a.points.size() != b.points.size() || a.params.size() != b.params.size()) return false;
        for (std::size_t i = 0; i < a.points.size(); ++i) {
          const FitPoint &p = a.points[i], &q = b.points[i];
          if (p.vertex != q.vertex || p.joint != q.joint || p.position != q.position ||
              p.weight != q.weight || p.name != q.name)
            return false;
        }
        for (std::size_t i = 0; i < a.params.size(); ++i) {
          const FitParam &p = a.params[i], &q = b.params[i];
          if (p.alpha != q.alpha || p.kind != q.kind || p.group != q.group ||
              p.index != q.index || p.value != q.value || p.weight != q.weight)
            return false;
        }
        return true;
      });
  EXPECT_GT(rejected, 0);
  const FitTargets t = parseFitTargetsText(good, model, "targets.json");
  EXPECT_EQ(t.points.size(), 2U);
  EXPECT_EQ(t.params.size(), 2U);
}

TEST(ParseInMemory, SessionMatchesLoadSession) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  const PanoManModel model = testmodel::syntheticModel(testmesh::icosphere(0), {}, 3);
  editor::SessionFile s;
  s.doc.params = neutralParams(model);
  s.doc.params.alpha[1] = 0.75;
  s.doc.params.beta[kKindRa][kGroupHand][0] = -0.5;
  s.doc.handles.push_back(editor::EditorHandle{4, Eigen::Vector3d(0.1, 0.2, 0.3)});
  const fs::path path = dir / "pose.json";
  editor::saveSession(path.string(), s, model);
  const std::string good = testfiles::readFile(path);
  const int rejected = expectOneReader<editor::SessionFile>(
      path, good, [&](const std::string& p) { return editor::loadSession(p, model); },
      [&](const std::string& text, const std::string& p) {
        return editor::parseSession(text, p, model);
      },
      [](const editor::SessionFile& a, const editor::SessionFile& b) {
        if (a.doc.params.alpha != b.doc.params.alpha) return false;
        for (int k = 0; k < kModelKinds; ++k)
          for (int g = 0; g < kModelGroups; ++g)
            if (a.doc.params.beta[k][g] != b.doc.params.beta[k][g]) return false;
        if (a.doc.handles.size() != b.doc.handles.size()) return false;
        for (std::size_t i = 0; i < a.doc.handles.size(); ++i)
          if (a.doc.handles[i].vertex != b.doc.handles[i].vertex ||
              a.doc.handles[i].target != b.doc.handles[i].target)
            return false;
        return a.camera.has_value() == b.camera.has_value();
      });
  EXPECT_GT(rejected, 0);
  EXPECT_EQ(editor::parseSession(good, path.string(), model).doc.params.alpha[1], 0.75);
}

TEST(ParseInMemory, MakeHumanReadersMatchTheirFileReaders) {
  const fs::path dir = testfiles::freshScratch("parse_in_memory");
  const std::string target = "# t\n0 .026 .154 -.166\n3 .027 .154 -.162\n12 -1 0 2.5\n";
  EXPECT_GT(expectOneReader<MhTarget>(
                dir / "a.target", target, [](const std::string& p) { return readMhTarget(p, 16); },
                [](const std::string& b, const std::string& p) { return parseMhTarget(b, p, 16); },
                [](const MhTarget& a, const MhTarget& b) {
                  return a.indices == b.indices && a.offsets == b.offsets;
                }),
            0);
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\ng body\n"
                          "f 1/1 2/2 3/2 4/1\ng joint-a\nf 1/1 2/2 3/2\n";
  EXPECT_GT(expectOneReader<MhBaseMesh>(
                dir / "base.obj", obj, [](const std::string& p) { return readMhBaseMesh(p); },
                [](const std::string& b, const std::string& p) { return parseMhBaseMesh(b, p); },
                [](const MhBaseMesh& a, const MhBaseMesh& b) {
                  return a.positions == b.positions && a.cornerVertex == b.cornerVertex &&
                         a.cornerUv == b.cornerUv && a.faceGroup == b.faceGroup;
                }),
            0);
  const std::string mhw = R"({"name": "w", "weights": {"a": [[0, 1.0], [1, 0.25]], "b": [[1, 0.75]]}})";
  EXPECT_GT(expectOneReader<MhWeights>(
                dir / "w.mhw", mhw, [](const std::string& p) { return readMhWeights(p, 4); },
                [](const std::string& b, const std::string& p) { return parseMhWeights(b, p, 4); },
                [](const MhWeights& a, const MhWeights& b) { return a.bones == b.bones; }),
            0);
}
