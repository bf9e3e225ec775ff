#pragma once
// A .glb's two chunks and its float accessors, read as the file holds them, so that a test can
// check what a client would compute from the file (glTF 2.0, "Binary glTF Layout": a 12-byte
// header, the JSON chunk, then the BIN chunk; little-endian).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/support/files.h"

namespace panoman::testglb {

struct GlbFile {
  nlohmann::json gltf;  ///< the JSON chunk (null when the file is not a .glb)
  std::string bin;      ///< the BIN chunk's bytes (empty without one)
};

inline std::uint32_t uint32At(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

inline GlbFile readGlbFile(const std::filesystem::path& path) {
  const std::string bytes = testfiles::readFile(path);
  GlbFile f;
  if (bytes.size() < 20) return f;
  const std::uint32_t jsonLength = uint32At(bytes, 12);
  f.gltf = nlohmann::json::parse(bytes.substr(20, jsonLength));
  const std::size_t bin = 20 + jsonLength;
  if (bytes.size() >= bin + 8) f.bin = bytes.substr(bin + 8, uint32At(bytes, bin));
  return f;
}

/// The JSON chunk of a .glb.
inline nlohmann::json glbJson(const std::filesystem::path& file) { return readGlbFile(file).gltf; }

/// Accessor `index` of float32 components (tightly packed; sparse or not) as #count rows of its
/// type's width (SCALAR 1, VEC2 2, VEC3 3, VEC4 4).
inline Eigen::MatrixXd floatAccessor(const GlbFile& f, std::size_t index) {
  const nlohmann::json& a = f.gltf["accessors"][index];
  EXPECT_EQ(a["componentType"], 5126) << "float32";
  const std::string type = a["type"];
  const int width = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
  const auto count = a["count"].get<Eigen::Index>();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(count, width);
  const auto floatAt = [&](std::size_t at) {
    float x = 0;
    std::memcpy(&x, f.bin.data() + at, 4);
    return static_cast<double>(x);
  };
  const auto viewStart = [&](const nlohmann::json& view) {
    EXPECT_FALSE(view.contains("byteStride")) << "tightly packed";
    return view.value("byteOffset", std::size_t{0});
  };
  if (a.contains("bufferView")) {
    const std::size_t at = viewStart(f.gltf["bufferViews"][a["bufferView"].get<std::size_t>()]) +
                           a.value("byteOffset", std::size_t{0});
    for (Eigen::Index i = 0; i < count; ++i)
      for (int c = 0; c < width; ++c)
        out(i, c) = floatAt(at + 4 * static_cast<std::size_t>(i * width + c));
  }
  if (a.contains("sparse")) {
    const nlohmann::json& s = a["sparse"];
    EXPECT_EQ(s["indices"]["componentType"], 5125) << "uint32 indices";
    const std::size_t ia =
        viewStart(f.gltf["bufferViews"][s["indices"]["bufferView"].get<std::size_t>()]) +
        s["indices"].value("byteOffset", std::size_t{0});
    const std::size_t va =
        viewStart(f.gltf["bufferViews"][s["values"]["bufferView"].get<std::size_t>()]) +
        s["values"].value("byteOffset", std::size_t{0});
    for (std::size_t k = 0; k < s["count"].get<std::size_t>(); ++k) {
      const std::uint32_t row = uint32At(f.bin, ia + 4 * k);
      for (int c = 0; c < width; ++c)
        out(row, c) = floatAt(va + 4 * (k * static_cast<std::size_t>(width) + c));
    }
  }
  return out;
}

/// The value at key k of the channel of animation 0 that moves node `node`'s `path`
/// (translation, rotation as x y z w, scale, weights: one row per key; weights a row of all the
/// node's targets), or 0 rows when no channel does.
inline Eigen::MatrixXd channelKey(const GlbFile& f, int node, const std::string& path,
                                  Eigen::Index k) {
  const nlohmann::json& anim = f.gltf["animations"][0];
  for (const nlohmann::json& c : anim["channels"]) {
    if (c["target"]["node"] != node || c["target"]["path"] != path) continue;
    const nlohmann::json& sampler = anim["samplers"][c["sampler"].get<std::size_t>()];
    const Eigen::MatrixXd values = floatAccessor(f, sampler["output"].get<std::size_t>());
    if (path != "weights") return values.row(k);
    const auto keys =
        f.gltf["accessors"][sampler["input"].get<std::size_t>()]["count"].get<Eigen::Index>();
    const Eigen::Index perKey = values.rows() / keys;
    return values.block(k * perKey, 0, perKey, 1).transpose();
  }
  return Eigen::MatrixXd(0, 0);
}

/// Node `node`'s local transform at key k of animation 0: its channels where it has them, else
/// its own translation / rotation / scale (glTF's defaults when it has none).
inline Eigen::Affine3d nodeTransformAt(const GlbFile& f, int node, Eigen::Index k) {
  const nlohmann::json& n = f.gltf["nodes"][node];
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), s = Eigen::Vector3d::Ones();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  const auto vec3 = [](const nlohmann::json& v) {
    return Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  };
  if (n.contains("translation")) t = vec3(n["translation"]);
  if (n.contains("scale")) s = vec3(n["scale"]);
  if (n.contains("rotation"))
    q = Eigen::Quaterniond(n["rotation"][3].get<double>(), n["rotation"][0].get<double>(),
                           n["rotation"][1].get<double>(), n["rotation"][2].get<double>());
  if (f.gltf.contains("animations")) {
    if (const Eigen::MatrixXd v = channelKey(f, node, "translation", k); v.size() == 3)
      t = v.row(0).transpose();
    if (const Eigen::MatrixXd v = channelKey(f, node, "scale", k); v.size() == 3)
      s = v.row(0).transpose();
    if (const Eigen::MatrixXd v = channelKey(f, node, "rotation", k); v.size() == 4)
      q = Eigen::Quaterniond(v(0, 3), v(0, 0), v(0, 1), v(0, 2));
  }
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.translate(t).rotate(q.normalized()).scale(s);
  return T;
}

/// The index of the node named `name`, or -1.
inline int nodeNamed(const GlbFile& f, const std::string& name) {
  const nlohmann::json& nodes = f.gltf["nodes"];
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].value("name", "") == name) return static_cast<int>(i);
  return -1;
}

}  // namespace panoman::testglb
