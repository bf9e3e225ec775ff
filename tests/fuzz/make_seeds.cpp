// Writes the binary seeds of the fuzz corpus with PanoMan's own writers:
//   panoman_fuzz_seeds CORPUS_DIR      (normally tests/fuzz/corpus)
// npz/  a small archive of every dtype, stored and deflated, and one .npy
// model/ fuzz_support.h's synthetic model as a model file and as model_fuzz's .npy records
// ply/  a binary PLY;  stl/  a binary STL;  glb/  a .glb with normals and one morph target
// mh_targets_npz/  two MakeHuman targets as targets.npz holds them
// The text seeds (OBJ, ASCII PLY, OFF, ASCII STL, JSON, BVH) are written by hand in the corpus
// itself.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/base/error.h"
#include "core/io/gltf_io.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_io.h"
#include "core/io/npz.h"
#include "core/model/model.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace panoman;
namespace fs = std::filesystem;

std::string npyBytes(const NpyArray& a) {
  std::string out = npyHeaderFor(a.dtype, a.itemsize, a.shape);
  out.append(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  return out;
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw Error(path.string() + ": cannot write");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: panoman_fuzz_seeds CORPUS_DIR\n");
    return 2;
  }
  try {
    const fs::path root = argv[1];
    for (const char* d : {"npz", "model", "ply", "stl", "glb", "mh_targets_npz"})
      fs::create_directories(root / d);

    const double d6[] = {0.5, -1.25, 3.0, 1e-300, -0.0, 42.0};
    const float f3[] = {1.5f, -2.0f, 0.25f};
    const std::int64_t i2[] = {-7, 1LL << 40};
    const std::int32_t i4[] = {0, 1, 2, 3};
    const std::uint8_t u3[] = {0, 128, 255};
    NpzArchive small;
    small["d"] = NpyArray::fromDoubles(d6, {2, 3});
    small["f"] = NpyArray::fromFloats(f3);
    small["i8"] = NpyArray::fromInt64(i2);
    small["i4"] = NpyArray::fromInt32(i4, {2, 2});
    small["u"] = NpyArray::fromUInt8(u3);
    small["b"] = NpyArray::fromBools({true, false});
    small["s"] = NpyArray::fromStrings({"pelvis", "épaule"});
    small["x"] = NpyArray::scalarDouble(2.5);
    writeNpz((root / "npz" / "small.npz").string(), small, false);
    writeNpz((root / "npz" / "small_deflated.npz").string(), small, true);
    writeText(root / "npz" / "array.npy", npyBytes(small["d"]));

    // Two MakeHuman targets in the form of assets/makehuman/targets.npz.
    std::map<std::string, MhTarget> targets;
    targets["expression/units/caucasian/mouth-open"].indices = {1, 5, 9};
    targets["expression/units/caucasian/mouth-open"].offsets = MhOffsets::Constant(3, 3, 0.25f);
    targets["macrodetails/universal"].indices = {0, 63};
    targets["macrodetails/universal"].offsets = MhOffsets::Constant(2, 3, -1.5f);
    writeNpz((root / "mh_targets_npz" / "targets.npz").string(), mhTargetsToNpz(targets), true);

    const PanoManModel& model = fuzz::fuzzModel();
    const std::string modelPath = (root / "model" / "model.npz").string();
    saveModel(modelPath, model);
    std::string records;
    for (const auto& [name, a] : readNpz(modelPath)) {
      const std::string bytes = npyBytes(a);
      if (bytes.find(fuzz::kNpyRecord) != std::string::npos)
        throw Error("array " + name + " holds the record separator");
      records += std::string(fuzz::kNpyRecord) + name + "\n" + bytes;
    }
    writeText(root / "model" / "model.records", records);

    const TriMesh mesh = testmesh::icosphere(0);
    writeMesh((root / "ply" / "icosahedron_binary.ply").string(), mesh);
    writeMesh((root / "stl" / "icosahedron_binary.stl").string(), mesh);
    GlbOptions options;
    options.morphTargets.emplace_back("grow", mesh.V * 1.5);
    writeGlb((root / "glb" / "icosahedron.glb").string(), mesh.V, mesh.F, options);
    writeGlb((root / "glb" / "plain.glb").string(), mesh.V, mesh.F);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
