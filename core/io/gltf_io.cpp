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

/// Appends `bytes` to buffer 0 as a new bufferView for `target` (ARRAY_BUFFER,
/// ELEMENT_ARRAY_BUFFER, or 0 for none, as an image's view has), tightly packed; returns the
/// view's index. Every view starts, and the buffer ends, on a 4-byte boundary, as glTF requires
/// for float32 and uint32 data.
template <class Bytes>
int addView(tinygltf::Model& model, const Bytes& bytes, int target) {
  std::vector<unsigned char>& data = model.buffers[0].data;
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = bytes.size();
  view.target = target;
  data.insert(data.end(), bytes.begin(), bytes.end());
  while (data.size() % 4 != 0) data.push_back(0);
  model.bufferViews.push_back(std::move(view));
  return static_cast<int>(model.bufferViews.size()) - 1;
}

/// Adds `bytes` as a view for `target` and an accessor of `count` elements of `type`
/// (TINYGLTF_TYPE_*) and `componentType` reading it; returns the accessor's index.
int addAccessor(tinygltf::Model& model, const std::vector<unsigned char>& bytes, int componentType,
                int type, std::size_t count, int target) {
  tinygltf::Accessor accessor;
  accessor.componentType = componentType;
  accessor.type = type;
  accessor.count = count;
  accessor.bufferView = addView(model, bytes, target);
  model.accessors.push_back(std::move(accessor));
  return static_cast<int>(model.accessors.size()) - 1;
}

/// Adds P (checked by checkFloat32) as a float32 VEC3 vertex attribute accessor with its own
/// bufferView and with min / max of the stored float32 values; returns the accessor's index.
int addVec3Accessor(tinygltf::Model& model, const Points& P) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<std::size_t>(P.rows()) * 12);
  std::vector<double> lo(3, std::numeric_limits<double>::infinity()),
      hi(3, -std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const auto value = static_cast<float>(P(i, k));
      const auto kk = static_cast<std::size_t>(k);
      lo[kk] = std::min(lo[kk], static_cast<double>(value));
      hi[kk] = std::max(hi[kk], static_cast<double>(value));
      appendUInt32(bytes, std::bit_cast<std::uint32_t>(value));
    }
  }
  const int index = addAccessor(model, bytes, kFloat, TINYGLTF_TYPE_VEC3,
                                static_cast<std::size_t>(P.rows()), TINYGLTF_TARGET_ARRAY_BUFFER);
  model.accessors.back().minValues = std::move(lo);
  model.accessors.back().maxValues = std::move(hi);
  return index;
}

/// Adds the rows of F (indices already checked) as an UNSIGNED_INT SCALAR index accessor;
/// returns its index.
int addIndexAccessor(tinygltf::Model& model, const Triangles& F) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<std::size_t>(F.size()) * 4);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) appendUInt32(bytes, static_cast<std::uint32_t>(F(t, k)));
  }
  return addAccessor(model, bytes, kUInt32, TINYGLTF_TYPE_SCALAR, static_cast<std::size_t>(F.size()),
                     TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
}

/// Adds UVs as a float32 VEC2 TEXCOORD_0 accessor, (u, 1 - v): glTF's texture origin is the
/// top-left corner, OBJ's the bottom-left. Returns the accessor's index.
int addUvAccessor(tinygltf::Model& model, const Uvs& uv) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<std::size_t>(uv.rows()) * 8);
  for (Eigen::Index i = 0; i < uv.rows(); ++i) {
    appendUInt32(bytes, std::bit_cast<std::uint32_t>(static_cast<float>(uv(i, 0))));
    appendUInt32(bytes, std::bit_cast<std::uint32_t>(static_cast<float>(1.0 - uv(i, 1))));
  }
  return addAccessor(model, bytes, kFloat, TINYGLTF_TYPE_VEC2, static_cast<std::size_t>(uv.rows()),
                     TINYGLTF_TARGET_ARRAY_BUFFER);
}

int addMaterial(tinygltf::Model& model, const GlbMaterial& m) {
  tinygltf::Material material;
  material.name = m.name;
  material.pbrMetallicRoughness.baseColorFactor.assign(m.baseColour.begin(), m.baseColour.end());
  material.pbrMetallicRoughness.roughnessFactor = m.roughness;
  material.pbrMetallicRoughness.metallicFactor = m.metallic;
  if (!m.texturePng.empty()) {
    tinygltf::Image image;
    image.name = m.name;
    image.mimeType = "image/png";
    image.bufferView = addView(model, m.texturePng, 0);  // an image's view has no target
    model.images.push_back(std::move(image));
    tinygltf::Texture texture;
    texture.source = static_cast<int>(model.images.size()) - 1;
    model.textures.push_back(std::move(texture));
    material.pbrMetallicRoughness.baseColorTexture.index = static_cast<int>(model.textures.size()) - 1;
  }
  model.materials.push_back(std::move(material));
  return static_cast<int>(model.materials.size()) - 1;
}

/// Rows source[i] of P.
Points gather(const Points& P, const std::vector<int>& source) {
  Points out(static_cast<Eigen::Index>(source.size()), 3);
  for (std::size_t i = 0; i < source.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = P.row(source[i]);
  return out;
}

/// Throws unless `uv` has one corner row per triangle of F, indices into uv.uv, finite values.
void checkUv(const std::string& path, const std::string& what, const Triangles& F,
             const UvCorners& uv) {
  if (uv.empty()) return;
  if (uv.corner.rows() != F.rows()) {
    throw Error(path + ": not written: " + what + " has UV corners for " +
                std::to_string(uv.corner.rows()) + " triangles, but " +
                std::to_string(F.rows()) + " triangles");
  }
  if (!uv.uv.allFinite()) throw Error(path + ": not written: " + what + " has a non-finite UV");
  if (uv.corner.size() > 0 && (uv.corner.minCoeff() < 0 || uv.corner.maxCoeff() >= uv.uv.rows())) {
    throw Error(path + ": not written: " + what + " has a UV corner index outside its " +
                std::to_string(uv.uv.rows()) + " UVs");
  }
}

/// One mesh of one primitive and its node: V, F (checked) split at the seams of `uv` when given,
/// with normals of the unsplit mesh, the morph targets as displacements, the material; with
/// `writeMap`, the split's vertex map as mesh.extras.templateVertex.
void addMesh(tinygltf::Model& model, const std::string& name, const Points& V, const Triangles& F,
             const UvCorners& uv, const std::vector<std::pair<std::string, Points>>& morphTargets,
             const GlbMaterial& materialSpec, bool writeMap) {
  UvSplit split;
  if (uv.empty()) {
    split.source.resize(static_cast<std::size_t>(V.rows()));
    for (std::size_t i = 0; i < split.source.size(); ++i) split.source[i] = static_cast<int>(i);
    split.F = F;
  } else {
    split = splitUvSeams(static_cast<int>(V.rows()), F, uv);
  }
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] = addVec3Accessor(model, gather(V, split.source));
  primitive.attributes["NORMAL"] = addVec3Accessor(model, gather(vertexNormals(V, F), split.source));
  if (!uv.empty()) primitive.attributes["TEXCOORD_0"] = addUvAccessor(model, split.uv);
  primitive.indices = addIndexAccessor(model, split.F);
  primitive.material = addMaterial(model, materialSpec);

  tinygltf::Mesh mesh;
  mesh.name = name;
  tinygltf::Value::Object extras;
  if (!morphTargets.empty()) {
    tinygltf::Value::Array names;
    for (const auto& [targetName, target] : morphTargets) {
      primitive.targets.push_back(
          {{"POSITION", addVec3Accessor(model, gather(target - V, split.source))}});
      names.emplace_back(targetName);
    }
    mesh.weights.assign(morphTargets.size(), 0.0);
    extras["targetNames"] = tinygltf::Value(names);
  }
  if (writeMap && !uv.empty()) {
    tinygltf::Value::Array map;
    map.reserve(split.source.size());
    for (int v : split.source) map.emplace_back(v);
    extras["templateVertex"] = tinygltf::Value(map);
  }
  if (!extras.empty()) mesh.extras = tinygltf::Value(extras);
  mesh.primitives.push_back(std::move(primitive));
  model.meshes.push_back(std::move(mesh));

  tinygltf::Node node;
  node.name = name;
  node.mesh = static_cast<int>(model.meshes.size()) - 1;
  model.nodes.push_back(std::move(node));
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
  const std::size_t components = type == TINYGLTF_TYPE_VEC3 ? 3 : type == TINYGLTF_TYPE_VEC2 ? 2 : 1;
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

  checkUv(path, "the mesh", F, options.uv);
  for (const GlbPart& part : options.parts) {
    const std::string what = "part '" + part.name + "'";
    if (part.name == "body") throw Error(path + ": not written: a part may not be named 'body'");
    checkWritableMesh(path, part.V, part.F);
    checkFloat32(path, part.V, what + " vertex");
    checkUv(path, what, part.F, part.uv);
    if (!part.material.texturePng.empty() && part.uv.empty())
      throw Error(path + ": not written: " + what + " has a texture but no UVs");
  }
  if (!options.material.texturePng.empty() && options.uv.empty())
    throw Error(path + ": not written: the mesh has a texture but no UVs");

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "PanoMan Studio";
  model.buffers.emplace_back();
  tinygltf::Scene scene;
  addMesh(model, "body", V, F, options.uv, options.morphTargets, options.material, true);
  for (const GlbPart& part : options.parts)
    addMesh(model, part.name, part.V, part.F, part.uv, {}, part.material, false);
  for (std::size_t n = 0; n < model.nodes.size(); ++n) scene.nodes.push_back(static_cast<int>(n));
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
  std::size_t chosen = 0;
  if (model.meshes.size() > 1) {
    std::size_t bodies = 0;
    for (std::size_t m = 0; m < model.meshes.size(); ++m) {
      if (model.meshes[m].name == "body") {
        chosen = m;
        ++bodies;
      }
    }
    if (bodies != 1) {
      fail(path, "the glTF file holds " + std::to_string(model.meshes.size()) + " meshes and " +
                     std::to_string(bodies) +
                     " named 'body'; only files with one mesh, or one named 'body', are read");
    }
  }
  const tinygltf::Mesh& mesh = model.meshes[chosen];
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

  if (const auto uv = primitive.attributes.find("TEXCOORD_0"); uv != primitive.attributes.end()) {
    const Elements e = elementsOf(path, model, uv->second, "TEXCOORD_0", TINYGLTF_TYPE_VEC2, {kFloat});
    if (e.count != static_cast<std::size_t>(nv)) {
      fail(path, "TEXCOORD_0 has " + std::to_string(e.count) + " elements, but POSITION has " +
                     std::to_string(nv));
    }
    out.uv.resize(nv, 2);
    for (std::size_t i = 0; i < e.count; ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      out.uv(row, 0) = std::bit_cast<float>(component(e, i, 0));
      out.uv(row, 1) = 1.0 - static_cast<double>(std::bit_cast<float>(component(e, i, 1)));
      if (!out.uv.row(row).allFinite()) fail(path, "TEXCOORD_0 " + std::to_string(i) + " is not finite");
    }
  }
  if (mesh.extras.Has("templateVertex")) {
    const tinygltf::Value& map = mesh.extras.Get("templateVertex");
    if (!map.IsArray() || map.ArrayLen() != static_cast<std::size_t>(nv)) {
      fail(path, "mesh.extras.templateVertex is not an array of one index per vertex (" +
                     std::to_string(nv) + ")");
    }
    out.templateVertex.reserve(static_cast<std::size_t>(nv));
    for (int i = 0; i < static_cast<int>(nv); ++i) {
      const tinygltf::Value& x = map.Get(i);
      if (!x.IsInt() || x.GetNumberAsInt() < 0) {
        fail(path, "mesh.extras.templateVertex[" + std::to_string(i) + "] is not an index >= 0");
      }
      out.templateVertex.push_back(x.GetNumberAsInt());
    }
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

TriMesh weldByTemplateVertex(const GlbMesh& g, const std::string& source) {
  if (g.templateVertex.empty() || g.templateVertex.size() != static_cast<std::size_t>(g.V.rows())) {
    throw Error(source + ": the file has no vertex map (mesh.extras.templateVertex)");
  }
  const int count = *std::max_element(g.templateVertex.begin(), g.templateVertex.end()) + 1;
  TriMesh out;
  out.V.resize(count, 3);
  std::vector<bool> seen(static_cast<std::size_t>(count), false);
  for (std::size_t i = g.templateVertex.size(); i-- > 0;) {  // backwards: the first copy wins
    out.V.row(g.templateVertex[i]) = g.V.row(static_cast<Eigen::Index>(i));
    seen[static_cast<std::size_t>(g.templateVertex[i])] = true;
  }
  for (int t = 0; t < count; ++t) {
    if (!seen[static_cast<std::size_t>(t)]) {
      throw Error(source + ": template vertex " + std::to_string(t) + " has no exported vertex");
    }
  }
  out.F.resize(g.F.rows(), 3);
  for (Eigen::Index f = 0; f < g.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) out.F(f, k) = g.templateVertex[static_cast<std::size_t>(g.F(f, k))];
  return out;
}

}  // namespace panoman
