#include "core/io/gltf_io.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <sstream>
#include <system_error>

// The one translation unit that compiles tinygltf (Debian's libtinygltf-dev, a system header, so
// our warning flags do not apply to it). Only geometry is read and written: no image decoding or
// encoding (no stb), and image files next to a .glb are never opened. The JSON parser is the
// nlohmann-json that core already uses.
#include <nlohmann/json.hpp>
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_INCLUDE_JSON
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include "core/base/error.h"
#include "core/geometry/vertex_normals.h"
#include "core/io/atomic_file.h"
#include "core/io/mesh_io.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;

constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;
constexpr int kUInt8 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kUInt16 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kUInt32 = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;

// ---------------------------------------------------------------------------------------------
// Writing

/// Throws unless every coordinate of P is finite and within float32's range. `what` names a row
/// of P in the message, e.g. "vertex" or "morph target 'smile' vertex".
void checkFloat32(const std::string& path, const Points& P, const std::string& what) {
  constexpr double kMax = std::numeric_limits<float>::max();
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (!P.row(i).allFinite()) {
      throw Error(path + ": not written: " + what + " " + std::to_string(i) +
                  " has a NaN or infinite coordinate");
    }
    if (P.row(i).cwiseAbs().maxCoeff() > kMax) {
      throw Error(path + ": not written: " + what + " " + std::to_string(i) +
                  " has a coordinate beyond the float32 range of glTF (about 3.4e38)");
    }
  }
}

/// Appends `bits` to `out` as 4 little-endian bytes (glTF binary data is little-endian).
void appendUInt32(std::vector<unsigned char>& out, std::uint32_t bits) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<unsigned char>((bits >> (8 * b)) & 0xff));
}

/// Moves `bytes` to the end of buffer 0 as a new bufferView for `target` (ARRAY_BUFFER or
/// ELEMENT_ARRAY_BUFFER), tightly packed, and adds `accessor` (all set but its bufferView)
/// reading that view; returns the accessor's index. Every view starts, and the buffer ends, on a
/// 4-byte boundary, as glTF requires for float32 and uint32 data.
int addAccessor(tinygltf::Model& model, tinygltf::Accessor accessor,
                const std::vector<unsigned char>& bytes, int target) {
  std::vector<unsigned char>& data = model.buffers[0].data;
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = bytes.size();
  view.target = target;
  data.insert(data.end(), bytes.begin(), bytes.end());
  while (data.size() % 4 != 0) data.push_back(0);
  model.bufferViews.push_back(std::move(view));
  accessor.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
  model.accessors.push_back(std::move(accessor));
  return static_cast<int>(model.accessors.size()) - 1;
}

/// Adds P (checked by checkFloat32) as a float32 VEC3 vertex attribute accessor with its own
/// bufferView and with min / max of the stored float32 values; returns the accessor's index.
int addVec3Accessor(tinygltf::Model& model, const Points& P) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<std::size_t>(P.rows()) * 12);
  tinygltf::Accessor accessor;
  accessor.componentType = kFloat;
  accessor.type = TINYGLTF_TYPE_VEC3;
  accessor.count = static_cast<std::size_t>(P.rows());
  accessor.minValues.assign(3, std::numeric_limits<double>::infinity());
  accessor.maxValues.assign(3, -std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const auto value = static_cast<float>(P(i, k));
      const auto kk = static_cast<std::size_t>(k);
      accessor.minValues[kk] = std::min(accessor.minValues[kk], static_cast<double>(value));
      accessor.maxValues[kk] = std::max(accessor.maxValues[kk], static_cast<double>(value));
      appendUInt32(bytes, std::bit_cast<std::uint32_t>(value));
    }
  }
  return addAccessor(model, std::move(accessor), bytes, TINYGLTF_TARGET_ARRAY_BUFFER);
}

/// Adds the rows of F (indices already checked) as an UNSIGNED_INT SCALAR index accessor;
/// returns its index.
int addIndexAccessor(tinygltf::Model& model, const Triangles& F) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<std::size_t>(F.size()) * 4);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) appendUInt32(bytes, static_cast<std::uint32_t>(F(t, k)));
  }
  tinygltf::Accessor accessor;
  accessor.componentType = kUInt32;
  accessor.type = TINYGLTF_TYPE_SCALAR;
  accessor.count = static_cast<std::size_t>(F.size());
  return addAccessor(model, std::move(accessor), bytes, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
}

// ---------------------------------------------------------------------------------------------
// Reading

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw Error(path + ": " + problem);
}

/// tinygltf's multi-line message as one line.
std::string oneLine(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      if (!out.empty() && out.back() != ' ') out += "; ";
    } else {
      out += c;
    }
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

/// Accepts the images of files that have them without decoding them: only geometry is read.
bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
  return true;
}

/// The elements of one accessor, located and bounds-checked in their buffer.
struct Elements {
  const unsigned char* first = nullptr;  ///< the first byte of element 0
  std::size_t stride = 0;                ///< bytes from one element to the next
  std::size_t count = 0;                 ///< number of elements (>= 1)
  int componentType = 0;                 ///< TINYGLTF_COMPONENT_TYPE_*
};

std::size_t componentSize(int componentType) {
  switch (componentType) {
    case kUInt8:
      return 1;
    case kUInt16:
      return 2;
    default:
      return 4;
  }
}

/// Accessor `index`, named `what` in messages, as Elements. It must exist, be of `type`
/// (TINYGLTF_TYPE_*) and of one of `componentTypes`, not sparse, and lie inside its bufferView,
/// which must lie inside its buffer.
Elements elementsOf(const std::string& path, const tinygltf::Model& model, int index,
                    const std::string& what, int type, std::initializer_list<int> componentTypes) {
  if (index < 0 || static_cast<std::size_t>(index) >= model.accessors.size()) {
    fail(path, what + " refers to accessor " + std::to_string(index) + ", but the file has " +
                   std::to_string(model.accessors.size()));
  }
  const tinygltf::Accessor& a = model.accessors[static_cast<std::size_t>(index)];
  const std::string named = what + " (accessor " + std::to_string(index) + ")";
  if (a.type != type) fail(path, named + " has an unsupported element type");
  bool known = false;
  for (int c : componentTypes) known = known || a.componentType == c;
  if (!known) {
    fail(path, named + " has unsupported component type " + std::to_string(a.componentType));
  }
  if (a.sparse.isSparse) fail(path, named + " is sparse; sparse accessors are not read");
  if (a.count == 0) fail(path, named + " has no elements");
  if (a.count > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    fail(path, named + " has more than 2^31 - 1 elements; the mesh is too large");
  }
  if (a.bufferView < 0 || static_cast<std::size_t>(a.bufferView) >= model.bufferViews.size()) {
    fail(path, named + " has no valid bufferView");
  }
  const tinygltf::BufferView& view = model.bufferViews[static_cast<std::size_t>(a.bufferView)];
  if (view.buffer < 0 || static_cast<std::size_t>(view.buffer) >= model.buffers.size()) {
    fail(path, named + ": its bufferView has no valid buffer");
  }
  const std::vector<unsigned char>& data =
      model.buffers[static_cast<std::size_t>(view.buffer)].data;
  const std::size_t components = type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
  const std::size_t elementSize = components * componentSize(a.componentType);
  const std::size_t stride = view.byteStride == 0 ? elementSize : view.byteStride;
  if (stride < elementSize) {
    fail(path, named + ": its bufferView's byteStride " + std::to_string(stride) +
                   " is smaller than an element (" + std::to_string(elementSize) + " bytes)");
  }
  // In 64 bits: each term is below 2^32 (a GLB is at most 4 GiB), so nothing overflows.
  const auto viewEnd = std::uint64_t{view.byteOffset} + view.byteLength;
  const auto accessorEnd =
      std::uint64_t{a.byteOffset} + std::uint64_t{stride} * (a.count - 1) + elementSize;
  if (viewEnd > data.size() || accessorEnd > view.byteLength) {
    fail(path, named + " reaches past the end of its buffer; the file is truncated or corrupt");
  }
  return Elements{data.data() + view.byteOffset + a.byteOffset, stride, a.count, a.componentType};
}

/// Component `k` of element `i`, little-endian, as an unsigned integer of its size.
std::uint32_t component(const Elements& e, std::size_t i, std::size_t k) {
  const std::size_t size = componentSize(e.componentType);
  const unsigned char* p = e.first + i * e.stride + k * size;
  std::uint32_t bits = 0;
  for (std::size_t b = 0; b < size; ++b) bits |= std::uint32_t{p[b]} << (8 * b);
  return bits;
}

/// Float32 VEC3 accessor `index` as #count by 3 doubles. `count` >= 0 requires that many.
Points readVec3(const std::string& path, const tinygltf::Model& model, int index,
                const std::string& what, Eigen::Index count) {
  const Elements e = elementsOf(path, model, index, what, TINYGLTF_TYPE_VEC3, {kFloat});
  if (count >= 0 && e.count != static_cast<std::size_t>(count)) {
    fail(path, what + " has " + std::to_string(e.count) + " elements, but POSITION has " +
                   std::to_string(count));
  }
  Points P(static_cast<Eigen::Index>(e.count), 3);
  for (std::size_t i = 0; i < e.count; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) =
          std::bit_cast<float>(component(e, i, k));
    }
  }
  return P;
}

/// Throws unless every coordinate of P is finite; `what` names the rows in the message.
void requireFinite(const std::string& path, const Points& P, const std::string& what) {
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (!P.row(i).allFinite()) {
      fail(path, what + " " + std::to_string(i) + " has a NaN or infinite coordinate");
    }
  }
}

}  // namespace

void writeGlb(const std::string& path, const Points& V, const Triangles& F,
              const GlbOptions& options) {
  checkWritableMesh(path, V, F);
  checkFloat32(path, V, "vertex");
  for (std::size_t k = 0; k < options.morphTargets.size(); ++k) {
    const auto& [name, target] = options.morphTargets[k];
    const std::string what = "morph target " + std::to_string(k) + " '" + name + "'";
    if (target.rows() != V.rows()) {
      throw Error(path + ": not written: " + what + " has " + std::to_string(target.rows()) +
                  " vertices, but the mesh has " + std::to_string(V.rows()));
    }
    checkFloat32(path, target, what + " vertex");
    checkFloat32(path, target - V, what + " displacement of vertex");
  }

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "PanoMan Studio";
  model.buffers.emplace_back();

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] = addVec3Accessor(model, V);
  primitive.attributes["NORMAL"] = addVec3Accessor(model, vertexNormals(V, F));
  primitive.indices = addIndexAccessor(model, F);

  tinygltf::Mesh mesh;
  if (!options.morphTargets.empty()) {
    tinygltf::Value::Array names;
    for (const auto& [name, target] : options.morphTargets) {
      primitive.targets.push_back({{"POSITION", addVec3Accessor(model, target - V)}});
      names.emplace_back(name);
    }
    mesh.weights.assign(options.morphTargets.size(), 0.0);
    mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", tinygltf::Value(names)}});
  }
  mesh.primitives.push_back(std::move(primitive));
  model.meshes.push_back(std::move(mesh));

  tinygltf::Node node;
  node.mesh = 0;
  model.nodes.push_back(std::move(node));
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;

  std::ostringstream out;
  bool written = false;
  try {
    tinygltf::TinyGLTF writer;
    written = writer.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/false,
                                            /*writeBinary=*/true);
  } catch (const std::exception& e) {  // nlohmann::json throws on strings that are not UTF-8
    throw Error(path + ": not written: cannot serialise the glTF JSON (" + oneLine(e.what()) +
                "); check that the morph target names are valid UTF-8");
  }
  if (!written || !out) throw Error(path + ": not written: tinygltf could not serialise the mesh");
  writeFileAtomically(path, std::move(out).str());
}

GlbMesh readGlb(const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) fail(path, "file not found; check the path");
  if (!fs::is_regular_file(status)) fail(path, "is not a regular file; pass the path of a .glb");
  if (fs::file_size(path, ec) == 0 && !ec) fail(path, "is empty, not a binary glTF (.glb) file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot be opened for reading; check its permissions");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(path, "read error; check the disk and the file");
  return parseGlb(std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()),
                  path);
}

GlbMesh parseGlb(std::span<const std::uint8_t> bytes, const std::string& path) {
  if (bytes.empty()) fail(path, "is empty, not a binary glTF (.glb) file");
  // tinygltf takes an unsigned int length; the .glb header's own length field is 32-bit too.
  if (bytes.size() > std::numeric_limits<unsigned int>::max())
    fail(path, "is larger than 4 GiB, the most a binary glTF file can hold");
  // tinygltf 2.8 checks a BIN chunk's length against the file without its 8-byte chunk header,
  // so a length up to 8 bytes too long reads past the end (found by tests/fuzz/glb_fuzz). The
  // container is checked here first: header (12 bytes), JSON chunk, then an optional BIN chunk.
  auto u32 = [&](std::size_t at) {
    return static_cast<std::uint64_t>(bytes[at]) | static_cast<std::uint64_t>(bytes[at + 1]) << 8 |
           static_cast<std::uint64_t>(bytes[at + 2]) << 16 |
           static_cast<std::uint64_t>(bytes[at + 3]) << 24;
  };
  if (bytes.size() >= 20) {
    const std::uint64_t length = std::min<std::uint64_t>(u32(8), bytes.size());
    const std::uint64_t jsonEnd = 20 + u32(12);
    if (jsonEnd + 8 <= length) {
      const std::uint64_t binLength = u32(static_cast<std::size_t>(jsonEnd));
      if (jsonEnd + 8 + binLength > length)
        fail(path, "its BIN chunk claims " + std::to_string(binLength) + " bytes, but only " +
                       std::to_string(length - jsonEnd - 8) +
                       " follow it; the file is truncated or damaged");
    }
  }
  tinygltf::Model model;
  std::string err, warn;
  bool loaded = false;
  try {
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&skipImage, nullptr);
    loaded = loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                         static_cast<unsigned int>(bytes.size()),
                                         fs::path(path).parent_path().string());
  } catch (const std::exception& e) {
    err = e.what();
  }
  if (!loaded) {
    fail(path, "not a valid binary glTF 2.0 (.glb) file: " +
                   (err.empty() ? std::string("tinygltf gave no reason") : oneLine(err)));
  }

  if (model.meshes.empty()) fail(path, "the glTF file holds no mesh");
  if (model.meshes.size() > 1) {
    fail(path, "the glTF file holds " + std::to_string(model.meshes.size()) +
                   " meshes; only files with exactly one are read");
  }
  const tinygltf::Mesh& mesh = model.meshes[0];
  if (mesh.primitives.size() != 1) {
    fail(path, "the glTF mesh has " + std::to_string(mesh.primitives.size()) +
                   " primitives; only meshes with exactly one are read");
  }
  const tinygltf::Primitive& primitive = mesh.primitives[0];
  if (primitive.mode != TINYGLTF_MODE_TRIANGLES) {
    fail(path, "the glTF primitive has mode " + std::to_string(primitive.mode) +
                   "; only triangles (mode 4) are read");
  }

  GlbMesh out;
  const auto position = primitive.attributes.find("POSITION");
  if (position == primitive.attributes.end()) fail(path, "the glTF primitive has no POSITION");
  out.V = readVec3(path, model, position->second, "POSITION", -1);
  requireFinite(path, out.V, "vertex");
  const Eigen::Index nv = out.V.rows();

  if (const auto normal = primitive.attributes.find("NORMAL");
      normal != primitive.attributes.end()) {
    out.normals = readVec3(path, model, normal->second, "NORMAL", nv);
  }

  if (primitive.indices < 0) {  // non-indexed: vertices 3t, 3t + 1, 3t + 2 make triangle t
    if (nv % 3 != 0) {
      fail(path, "the glTF primitive has no indices and " + std::to_string(nv) +
                     " vertices, not a multiple of 3");
    }
    out.F.resize(nv / 3, 3);
    for (Eigen::Index i = 0; i < nv; ++i) out.F(i / 3, i % 3) = static_cast<int>(i);
  } else {
    const Elements e = elementsOf(path, model, primitive.indices, "indices", TINYGLTF_TYPE_SCALAR,
                                  {kUInt8, kUInt16, kUInt32});
    if (e.count % 3 != 0) {
      fail(path,
           "the glTF primitive has " + std::to_string(e.count) + " indices, not a multiple of 3");
    }
    out.F.resize(static_cast<Eigen::Index>(e.count / 3), 3);
    for (std::size_t i = 0; i < e.count; ++i) {
      const std::uint32_t index = component(e, i, 0);
      if (index >= static_cast<std::uint64_t>(nv)) {
        fail(path, "triangle " + std::to_string(i / 3) + " uses vertex " + std::to_string(index) +
                       " outside [0, " + std::to_string(nv) + ")");
      }
      out.F(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) =
          static_cast<int>(index);
    }
  }

  const tinygltf::Value& names =
      mesh.extras.Has("targetNames") ? mesh.extras.Get("targetNames") : tinygltf::Value();
  bool named = names.ArrayLen() == primitive.targets.size();
  for (std::size_t k = 0; named && k < primitive.targets.size(); ++k) {
    named = names.Get(static_cast<int>(k)).IsString();
  }
  for (std::size_t k = 0; k < primitive.targets.size(); ++k) {
    const std::string what = "morph target " + std::to_string(k) + " POSITION";
    const auto target = primitive.targets[k].find("POSITION");
    if (target == primitive.targets[k].end()) {
      fail(path, "morph target " + std::to_string(k) + " has no POSITION displacement");
    }
    Points P = out.V + readVec3(path, model, target->second, what, nv);
    requireFinite(path, P, what + " vertex");
    out.targets.push_back(std::move(P));
    out.targetNames.push_back(named ? names.Get(static_cast<int>(k)).Get<std::string>() : "");
  }
  return out;
}

}  // namespace panoman
