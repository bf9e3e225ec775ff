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

/// Adds morph target displacements D (#S by 3, checked) as a float32 VEC3 accessor with min / max:
/// dense, or (tolerance >= 0 and at most a quarter of the rows moving by more than it) sparse,
/// holding only the rows that move, the others reading as 0. Returns the accessor's index.
int addDisplacementAccessor(tinygltf::Model& model, const Points& D, double tolerance) {
  if (tolerance < 0) return addVec3Accessor(model, D);
  std::vector<std::uint32_t> moving;
  for (Eigen::Index i = 0; i < D.rows(); ++i) {
    bool moves = false;
    for (int k = 0; k < 3; ++k) moves = moves || std::abs(static_cast<float>(D(i, k))) > tolerance;
    if (moves) moving.push_back(static_cast<std::uint32_t>(i));
  }
  if (4 * moving.size() > static_cast<std::size_t>(D.rows())) return addVec3Accessor(model, D);
  tinygltf::Accessor accessor;
  accessor.componentType = kFloat;
  accessor.type = TINYGLTF_TYPE_VEC3;
  accessor.count = static_cast<std::size_t>(D.rows());
  accessor.bufferView = -1;  // no base data: the rows not listed are 0
  // min / max over every element, the zeros of the unlisted rows included.
  accessor.minValues.assign(3, moving.size() < static_cast<std::size_t>(D.rows()) ? 0.0 : 1e300);
  accessor.maxValues.assign(3, moving.size() < static_cast<std::size_t>(D.rows()) ? 0.0 : -1e300);
  if (!moving.empty()) {
    std::vector<unsigned char> indices, values;
    for (std::uint32_t i : moving) {
      appendUInt32(indices, i);
      for (int k = 0; k < 3; ++k) {
        const auto value = static_cast<float>(D(i, k));
        const auto kk = static_cast<std::size_t>(k);
        accessor.minValues[kk] = std::min(accessor.minValues[kk], static_cast<double>(value));
        accessor.maxValues[kk] = std::max(accessor.maxValues[kk], static_cast<double>(value));
        appendUInt32(values, std::bit_cast<std::uint32_t>(value));
      }
    }
    accessor.sparse.isSparse = true;
    accessor.sparse.count = static_cast<int>(moving.size());
    accessor.sparse.indices.bufferView = addView(model, indices, 0);  // sparse views: no target
    accessor.sparse.indices.byteOffset = 0;
    accessor.sparse.indices.componentType = kUInt32;
    accessor.sparse.values.bufferView = addView(model, values, 0);
    accessor.sparse.values.byteOffset = 0;
  }
  model.accessors.push_back(std::move(accessor));
  return static_cast<int>(model.accessors.size()) - 1;
}

/// Little-endian uint16.
void appendUInt16(std::vector<unsigned char>& out, std::uint16_t bits) {
  out.push_back(static_cast<unsigned char>(bits & 0xff));
  out.push_back(static_cast<unsigned char>(bits >> 8));
}

/// JOINTS_n / WEIGHTS_n of a primitive from per-vertex influences (each list sorted by weight,
/// largest first, at most GlbSkin::kMaxInfluences, weights > 0). The weights are normalised in
/// float32 so that they sum to 1 as the file stores them (the largest takes the rounding).
void addSkinAttributes(tinygltf::Model& model, tinygltf::Primitive& primitive,
                       const std::vector<std::vector<std::pair<int, double>>>& influences) {
  std::size_t most = 1;
  for (const auto& list : influences) most = std::max(most, list.size());
  const int sets = most > 4 ? 2 : 1;
  for (int set = 0; set < sets; ++set) {
    std::vector<unsigned char> joints, weights;
    for (const auto& list : influences) {
      double sum = 0;
      for (const auto& [joint, w] : list) sum += w;
      std::array<float, GlbSkin::kMaxInfluences> wf{};
      for (std::size_t k = 0; k < list.size(); ++k)
        wf[k] = static_cast<float>(list[k].second / sum);
      float others = 0;
      for (std::size_t k = 1; k < list.size(); ++k) others += wf[k];
      wf[0] = 1.0f - others;
      for (std::size_t k = 4 * static_cast<std::size_t>(set);
           k < 4 * static_cast<std::size_t>(set) + 4; ++k) {
        const bool used = k < list.size();
        appendUInt16(joints, static_cast<std::uint16_t>(used ? list[k].first : 0));
        appendUInt32(weights, std::bit_cast<std::uint32_t>(used ? wf[k] : 0.0f));
      }
    }
    const std::string n = std::to_string(set);
    primitive.attributes["JOINTS_" + n] =
        addAccessor(model, joints, kUInt16, TINYGLTF_TYPE_VEC4, influences.size(),
                    TINYGLTF_TARGET_ARRAY_BUFFER);
    primitive.attributes["WEIGHTS_" + n] =
        addAccessor(model, weights, kFloat, TINYGLTF_TYPE_VEC4, influences.size(),
                    TINYGLTF_TARGET_ARRAY_BUFFER);
  }
}

/// What a mesh of the file needs besides its geometry.
struct MeshSpec {
  const std::vector<std::pair<std::string, Points>>* morphTargets = nullptr;
  double sparseTolerance_m = -1;
  bool writeMap = false;  ///< the split's vertex map as mesh.extras.templateVertex
  /// Per vertex of V: its influences (see addSkinAttributes), or empty for an unskinned mesh.
  const std::vector<std::vector<std::pair<int, double>>>* influences = nullptr;
  const std::string* extrasJson = nullptr;  ///< more mesh.extras, a JSON object's text
};

/// One mesh of one primitive and its node: V, F (checked) split at the seams of `uv` when given,
/// with normals of the unsplit mesh, the morph targets as displacements, material `material` (an
/// index of model.materials), the skin attributes. Returns the node's index.
int addMesh(tinygltf::Model& model, const std::string& name, const Points& V, const Triangles& F,
            const UvCorners& uv, int material, const MeshSpec& spec) {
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
  if (spec.influences != nullptr) {
    std::vector<std::vector<std::pair<int, double>>> influences;
    influences.reserve(split.source.size());
    for (int v : split.source)
      influences.push_back((*spec.influences)[static_cast<std::size_t>(v)]);
    addSkinAttributes(model, primitive, influences);
  }
  primitive.indices = addIndexAccessor(model, split.F);
  primitive.material = material;

  tinygltf::Mesh mesh;
  mesh.name = name;
  tinygltf::Value::Object extras;
  if (spec.extrasJson != nullptr && !spec.extrasJson->empty()) {
    // Through tinygltf's own JSON-to-Value conversion (the one its loader uses).
    tinygltf::Value more;
    tinygltf::ParseJsonAsValue(&more, nlohmann::json::parse(*spec.extrasJson));
    for (const std::string& key : more.Keys()) extras[key] = more.Get(key);
  }
  if (spec.morphTargets != nullptr && !spec.morphTargets->empty()) {
    tinygltf::Value::Array names;
    for (const auto& [targetName, target] : *spec.morphTargets) {
      primitive.targets.push_back(
          {{"POSITION", addDisplacementAccessor(model, gather(target - V, split.source),
                                                spec.sparseTolerance_m)}});
      names.emplace_back(targetName);
    }
    mesh.weights.assign(spec.morphTargets->size(), 0.0);
    extras["targetNames"] = tinygltf::Value(names);
  }
  if (spec.writeMap && !uv.empty()) {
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
  return static_cast<int>(model.nodes.size()) - 1;
}

/// The skin's influences per body vertex: the kMaxInfluences largest weights of each row.
std::vector<std::vector<std::pair<int, double>>> bodyInfluences(const GlbSkin& skin) {
  std::vector<std::vector<std::pair<int, double>>> out(
      static_cast<std::size_t>(skin.weights.rows()));
  for (Eigen::Index v = 0; v < skin.weights.rows(); ++v) {
    auto& list = out[static_cast<std::size_t>(v)];
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skin.weights, v); it; ++it)
      if (it.value() > 0) list.emplace_back(static_cast<int>(it.col()), it.value());
    std::stable_sort(list.begin(), list.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    if (list.size() > static_cast<std::size_t>(GlbSkin::kMaxInfluences))
      list.resize(GlbSkin::kMaxInfluences);
  }
  return out;
}

void checkSkin(const std::string& path, const GlbSkin& skin, Eigen::Index numVertices) {
  const std::size_t nj = skin.jointNames.size();
  auto bad = [&](const std::string& problem) {
    throw Error(path + ": not written: the skin " + problem);
  };
  if (nj == 0) bad("has no joints");
  if (skin.parents.size() != nj || static_cast<std::size_t>(skin.restJoints.rows()) != nj)
    bad("has " + std::to_string(nj) + " joint names but " + std::to_string(skin.parents.size()) +
        " parents and " + std::to_string(skin.restJoints.rows()) + " rest joints");
  checkFloat32(path, skin.restJoints, "skin rest joint");
  for (std::size_t j = 0; j < nj; ++j) {
    const int p = skin.parents[j];
    if (skin.jointNames[j].empty()) bad("joint " + std::to_string(j) + " has no name");
    if ((j == 0) != (p == -1) || (j > 0 && (p < 0 || static_cast<std::size_t>(p) >= j)))
      bad("joint '" + skin.jointNames[j] + "' has parent " + std::to_string(p) +
          "; joint 0 is the only root and parents come first");
    for (std::size_t k = 0; k < j; ++k)
      if (skin.jointNames[k] == skin.jointNames[j])
        bad("names joint '" + skin.jointNames[j] + "' twice");
  }
  if (skin.weights.rows() != numVertices || static_cast<std::size_t>(skin.weights.cols()) != nj)
    bad("weights are " + std::to_string(skin.weights.rows()) + " by " +
        std::to_string(skin.weights.cols()) + ", not #V " + std::to_string(numVertices) +
        " by #J " + std::to_string(nj));
  for (Eigen::Index v = 0; v < skin.weights.rows(); ++v) {
    double sum = 0;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(skin.weights, v); it;
         ++it) {
      if (!std::isfinite(it.value()) || it.value() < 0)
        bad("weight of vertex " + std::to_string(v) + " is negative or not finite");
      sum += it.value();
    }
    if (!(sum > 0)) bad("gives vertex " + std::to_string(v) + " no weight");
  }
}

/// Whether q is a unit quaternion (to 1e-6).
bool isUnit(const Eigen::Quaterniond& q) {
  return q.coeffs().allFinite() && std::abs(q.norm() - 1) <= 1e-6;
}

/// Whether s is a scale glTF can hold: finite, > 0, a normal float32.
bool isScale(double s) {
  return std::isfinite(s) && s >= std::numeric_limits<float>::min() &&
         s <= std::numeric_limits<float>::max();
}

void checkAnimation(const std::string& path, const GlbAnimation& a, std::size_t numTargets,
                    const GlbSkin* skin, const std::vector<GlbPart>& parts) {
  auto bad = [&](const std::string& problem) {
    throw Error(path + ": not written: the animation " + problem);
  };
  const std::size_t nk = a.times_s.size();
  if (nk == 0) bad("has no key times");
  for (std::size_t k = 0; k < nk; ++k) {
    const double t = a.times_s[k];
    if (!std::isfinite(t) || t < 0 ||
        (k > 0 && !(static_cast<float>(t) > static_cast<float>(a.times_s[k - 1]))))
      bad("key time " + std::to_string(k) +
          " is not finite, >= 0 and after the one before (in float32)");
  }
  if (a.morphWeights.cols() > 0) {
    if (static_cast<std::size_t>(a.morphWeights.rows()) != nk ||
        static_cast<std::size_t>(a.morphWeights.cols()) != numTargets)
      bad("has " + std::to_string(a.morphWeights.rows()) + " by " +
          std::to_string(a.morphWeights.cols()) + " morph weights for " + std::to_string(nk) +
          " keys and " + std::to_string(numTargets) + " morph targets");
    if (!a.morphWeights.allFinite()) bad("has a morph weight that is not finite");
  }
  if (!a.jointRotations.empty()) {
    if (skin == nullptr) bad("rotates joints, but the file has no skin");
    if (a.jointRotations.size() != skin->jointNames.size())
      bad("has rotations of " + std::to_string(a.jointRotations.size()) + " joints, the skin " +
          std::to_string(skin->jointNames.size()));
    for (const auto& keys : a.jointRotations) {
      if (!keys.empty() && keys.size() != nk)
        bad("has a joint with another number of keys than times");
      for (const auto& q : keys)
        if (!isUnit(q)) bad("has a rotation that is not a unit quaternion");
    }
  }
  if (!a.bodyRotation.empty()) {
    if (skin != nullptr) bad("rotates the body node of a skinned mesh; rotate joint 0");
    if (a.bodyRotation.size() != nk) bad("has body rotations for another number of keys");
    for (const auto& q : a.bodyRotation)
      if (!isUnit(q)) bad("has a rotation that is not a unit quaternion");
  }
  if (a.rootTranslation.rows() > 0) {
    if (static_cast<std::size_t>(a.rootTranslation.rows()) != nk)
      bad("has root translations for another number of keys");
    checkFloat32(path, a.rootTranslation, "animation root translation");
  }
  if (!a.partKeys.empty() && a.partKeys.size() != parts.size())
    bad("has keys for " + std::to_string(a.partKeys.size()) + " parts, the file has " +
        std::to_string(parts.size()));
  for (std::size_t p = 0; p < a.partKeys.size(); ++p) {
    const GlbNodeKeys& keys = a.partKeys[p];
    const std::string what = "part '" + parts[p].name + "'";
    const bool animated =
        keys.translation.rows() > 0 || !keys.rotation.empty() || !keys.scale.empty();
    if (animated && !parts[p].skinJoint.empty() && skin != nullptr)
      bad("moves " + what + ", which is skinned");
    if ((keys.translation.rows() > 0 && static_cast<std::size_t>(keys.translation.rows()) != nk) ||
        (!keys.rotation.empty() && keys.rotation.size() != nk) ||
        (!keys.scale.empty() && keys.scale.size() != nk))
      bad("has keys of " + what + " for another number of keys than times");
    if (keys.translation.rows() > 0)
      checkFloat32(path, keys.translation, "animation translation of " + what + ", key");
    for (const auto& q : keys.rotation)
      if (!isUnit(q)) bad("has a rotation of " + what + " that is not a unit quaternion");
    for (double x : keys.scale)
      if (!isScale(x)) bad("has a scale of " + what + " that is not positive or beyond float32");
  }
}

/// Adds float32 values as an accessor of `type` with no buffer target (animation data).
int addFloatAccessor(tinygltf::Model& model, const std::vector<float>& values, int type,
                     std::size_t count, bool withMinMax) {
  std::vector<unsigned char> bytes;
  bytes.reserve(values.size() * 4);
  for (float x : values) appendUInt32(bytes, std::bit_cast<std::uint32_t>(x));
  const int index = addAccessor(model, bytes, kFloat, type, count, 0);
  if (withMinMax) {
    const std::size_t width = values.size() / count;
    std::vector<double> lo(width, 1e300), hi(width, -1e300);
    for (std::size_t i = 0; i < values.size(); ++i) {
      lo[i % width] = std::min(lo[i % width], static_cast<double>(values[i]));
      hi[i % width] = std::max(hi[i % width], static_cast<double>(values[i]));
    }
    model.accessors.back().minValues = std::move(lo);
    model.accessors.back().maxValues = std::move(hi);
  }
  return index;
}

void addAnimation(tinygltf::Model& model, const GlbAnimation& a, int bodyNode,
                  const std::vector<int>& jointNodes, const std::vector<int>& partNodes) {
  tinygltf::Animation animation;
  animation.name = a.name;
  const std::size_t nk = a.times_s.size();
  std::vector<float> times;
  for (double t : a.times_s) times.push_back(static_cast<float>(t));
  const int input = addFloatAccessor(model, times, TINYGLTF_TYPE_SCALAR, nk, true);
  auto channel = [&](int node, const std::string& property, const std::vector<float>& values,
                     int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = addFloatAccessor(model, values, type,
                                      type == TINYGLTF_TYPE_SCALAR ? values.size() : nk, false);
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(std::move(sampler));
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(animation.samplers.size()) - 1;
    c.target_node = node;
    c.target_path = property;
    animation.channels.push_back(std::move(c));
  };
  if (a.morphWeights.cols() > 0) {
    std::vector<float> w;
    w.reserve(static_cast<std::size_t>(a.morphWeights.size()));
    for (Eigen::Index k = 0; k < a.morphWeights.rows(); ++k)
      for (Eigen::Index t = 0; t < a.morphWeights.cols(); ++t)
        w.push_back(static_cast<float>(a.morphWeights(k, t)));
    channel(bodyNode, "weights", w, TINYGLTF_TYPE_SCALAR);
  }
  auto rotations = [&](int node, const std::vector<Eigen::Quaterniond>& keys) {
    std::vector<float> q;
    Eigen::Quaterniond previous = Eigen::Quaterniond::Identity();
    for (const Eigen::Quaterniond& r : keys) {
      // q and -q are the same rotation; the one nearer the previous key interpolates the short way.
      Eigen::Quaterniond n = r.normalized();
      if (n.dot(previous) < 0) n.coeffs() *= -1;
      previous = n;
      for (double c : {n.x(), n.y(), n.z(), n.w()}) q.push_back(static_cast<float>(c));
    }
    channel(node, "rotation", q, TINYGLTF_TYPE_VEC4);
  };
  for (std::size_t j = 0; j < a.jointRotations.size(); ++j)
    if (!a.jointRotations[j].empty()) rotations(jointNodes[j], a.jointRotations[j]);
  if (!a.bodyRotation.empty()) rotations(bodyNode, a.bodyRotation);
  if (a.rootTranslation.rows() > 0) {
    std::vector<float> p;
    for (Eigen::Index k = 0; k < a.rootTranslation.rows(); ++k)
      for (int c = 0; c < 3; ++c) p.push_back(static_cast<float>(a.rootTranslation(k, c)));
    channel(jointNodes.empty() ? bodyNode : jointNodes[0], "translation", p, TINYGLTF_TYPE_VEC3);
  }
  for (std::size_t part = 0; part < a.partKeys.size(); ++part) {
    const GlbNodeKeys& keys = a.partKeys[part];
    const int node = partNodes[part];
    if (keys.translation.rows() > 0) {
      std::vector<float> p;
      for (Eigen::Index k = 0; k < keys.translation.rows(); ++k)
        for (int c = 0; c < 3; ++c) p.push_back(static_cast<float>(keys.translation(k, c)));
      channel(node, "translation", p, TINYGLTF_TYPE_VEC3);
    }
    if (!keys.rotation.empty()) rotations(node, keys.rotation);
    if (!keys.scale.empty()) {
      std::vector<float> p;
      for (double x : keys.scale) p.insert(p.end(), 3, static_cast<float>(x));
      channel(node, "scale", p, TINYGLTF_TYPE_VEC3);
    }
  }
  model.animations.push_back(std::move(animation));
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
    if (!part.translation.allFinite() || !isUnit(part.rotation) || !isScale(part.scale))
      throw Error(path + ": not written: " + what +
                  " has a translation that is not finite, a rotation that is not a unit "
                  "quaternion or a scale that is not positive");
    checkFloat32(path, Points(part.translation.transpose()), what + " translation");
  }
  if (!options.material.texturePng.empty() && options.uv.empty())
    throw Error(path + ": not written: the mesh has a texture but no UVs");

  const GlbSkin* skin = options.skin ? &*options.skin : nullptr;
  if (skin != nullptr) {
    checkSkin(path, *skin, V.rows());
    for (const GlbPart& part : options.parts) {
      if (part.skinJoint.empty()) continue;
      if (part.skinJoint.size() != static_cast<std::size_t>(part.V.rows()))
        throw Error(path + ": not written: part '" + part.name + "' binds " +
                    std::to_string(part.skinJoint.size()) + " vertices to joints, it has " +
                    std::to_string(part.V.rows()));
      for (int j : part.skinJoint)
        if (j < 0 || static_cast<std::size_t>(j) >= skin->jointNames.size())
          throw Error(path + ": not written: part '" + part.name + "' binds a vertex to joint " +
                      std::to_string(j) + ", the skin has " +
                      std::to_string(skin->jointNames.size()));
      if (part.childOfBody || part.translation != Eigen::Vector3d::Zero() || part.scale != 1 ||
          part.rotation.coeffs() != Eigen::Quaterniond::Identity().coeffs())
        throw Error(path + ": not written: part '" + part.name +
                    "' is skinned, so it is a scene root without a transform");
    }
  }
  if (options.animation)
    checkAnimation(path, *options.animation, options.morphTargets.size(), skin, options.parts);
  if (!options.bodyExtrasJson.empty()) {
    const nlohmann::json extras = nlohmann::json::parse(options.bodyExtrasJson, nullptr, false);
    if (!extras.is_object())
      throw Error(path + ": not written: the body's extras are not a JSON object");
  }

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "PanoMan Studio";
  model.buffers.emplace_back();
  tinygltf::Scene scene;
  std::vector<std::vector<std::pair<int, double>>> influences;
  if (skin != nullptr) influences = bodyInfluences(*skin);
  MeshSpec body;
  body.morphTargets = &options.morphTargets;
  body.sparseTolerance_m = options.sparseTolerance_m;
  body.writeMap = true;
  body.influences = skin != nullptr ? &influences : nullptr;
  body.extrasJson = &options.bodyExtrasJson;
  // Equal materials are written once (the eyes of an animation: two nodes, one texture).
  std::vector<const GlbMaterial*> materials;  // model.materials[i] is *materials[i]
  auto material = [&](const GlbMaterial& m) {
    for (std::size_t i = 0; i < materials.size(); ++i)
      if (*materials[i] == m) return static_cast<int>(i);
    materials.push_back(&m);
    return addMaterial(model, m);
  };
  const int bodyNode = addMesh(model, "body", V, F, options.uv, material(options.material), body);
  scene.nodes.push_back(bodyNode);
  std::vector<int> skinned{bodyNode}, partNodes;
  for (const GlbPart& part : options.parts) {
    std::vector<std::vector<std::pair<int, double>>> rigid;
    for (int j : part.skinJoint) rigid.push_back({{j, 1.0}});
    MeshSpec spec;
    spec.influences = skin != nullptr && !part.skinJoint.empty() ? &rigid : nullptr;
    const int node =
        addMesh(model, part.name, part.V, part.F, part.uv, material(part.material), spec);
    if (spec.influences != nullptr) skinned.push_back(node);
    tinygltf::Node& n = model.nodes[static_cast<std::size_t>(node)];
    if (part.translation != Eigen::Vector3d::Zero())
      n.translation = {part.translation.x(), part.translation.y(), part.translation.z()};
    const Eigen::Quaterniond q = part.rotation.normalized();
    if (q.coeffs() != Eigen::Quaterniond::Identity().coeffs())
      n.rotation = {q.x(), q.y(), q.z(), q.w()};
    if (part.scale != 1) n.scale = {part.scale, part.scale, part.scale};
    if (part.childOfBody)
      model.nodes[static_cast<std::size_t>(bodyNode)].children.push_back(node);
    else
      scene.nodes.push_back(node);
    partNodes.push_back(node);
  }
  std::vector<int> jointNodes;
  if (skin != nullptr) {
    // Joint nodes: translated by the rest offset from the parent, not rotated, so that node
    // rotations are SkeletonPose's rest-relative rotations (skeletonTransforms: G_j = G_p L_j).
    tinygltf::Skin s;
    s.name = "skeleton";
    std::vector<float> ibm;
    for (std::size_t j = 0; j < skin->jointNames.size(); ++j) {
      tinygltf::Node node;
      node.name = skin->jointNames[j];
      const int p = skin->parents[j];
      const Eigen::RowVector3d offset =
          skin->restJoints.row(static_cast<Eigen::Index>(j)) -
          (p < 0 ? Eigen::RowVector3d::Zero() : Eigen::RowVector3d(skin->restJoints.row(p)));
      node.translation = {offset.x(), offset.y(), offset.z()};
      model.nodes.push_back(std::move(node));
      const int index = static_cast<int>(model.nodes.size()) - 1;
      jointNodes.push_back(index);
      if (p < 0)
        scene.nodes.push_back(index);
      else
        model.nodes[static_cast<std::size_t>(jointNodes[static_cast<std::size_t>(p)])]
            .children.push_back(index);
      s.joints.push_back(index);
      // Column-major 4 by 4: the translation by -rest in the last column.
      const Eigen::RowVector3d rest = skin->restJoints.row(static_cast<Eigen::Index>(j));
      const float m[16] = {1,
                           0,
                           0,
                           0,
                           0,
                           1,
                           0,
                           0,
                           0,
                           0,
                           1,
                           0,
                           static_cast<float>(-rest.x()),
                           static_cast<float>(-rest.y()),
                           static_cast<float>(-rest.z()),
                           1};
      ibm.insert(ibm.end(), std::begin(m), std::end(m));
    }
    s.skeleton = jointNodes[0];
    s.inverseBindMatrices =
        addFloatAccessor(model, ibm, TINYGLTF_TYPE_MAT4, skin->jointNames.size(), false);
    model.skins.push_back(std::move(s));
    for (int node : skinned) model.nodes[static_cast<std::size_t>(node)].skin = 0;
  }
  if (options.animation) addAnimation(model, *options.animation, bodyNode, jointNodes, partNodes);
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
