#include "core/io/file_bytes.h"
#include "core/io/template_mesh.h"

#include <zip.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <numbers>
#include <pugixml.hpp>
#include <string_view>

#include "core/base/error.h"
#include "core/base/text.h"

namespace panoman {

Triangles triangulatePolygons(const Points& V, const std::vector<std::vector<int>>& polygons) {
  Eigen::Index count = 0;
  for (std::size_t k = 0; k < polygons.size(); ++k) {
    const std::vector<int>& poly = polygons[k];
    if (poly.size() < 3) {
      throw Error("triangulatePolygons: polygon " + std::to_string(k) + " has " +
                  std::to_string(poly.size()) + " corners; a polygon needs at least 3");
    }
    for (int i : poly) {
      if (i < 0 || i >= V.rows()) {
        throw Error("triangulatePolygons: polygon " + std::to_string(k) + " uses vertex " +
                    std::to_string(i) + " outside [0, " + std::to_string(V.rows()) + ")");
      }
    }
    count += static_cast<Eigen::Index>(poly.size()) - 2;
  }

  Triangles F(count, 3);
  Eigen::Index t = 0;
  for (const std::vector<int>& poly : polygons) {
    if (poly.size() == 4) {
      const int a = poly[0], b = poly[1], c = poly[2], d = poly[3];
      const double ac = (V.row(a) - V.row(c)).squaredNorm();
      const double bd = (V.row(b) - V.row(d)).squaredNorm();
      if (ac <= bd) {
        F.row(t++) << a, b, c;
        F.row(t++) << a, c, d;
      } else {
        F.row(t++) << a, b, d;
        F.row(t++) << b, c, d;
      }
    } else {
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
        F.row(t++) << poly[0], poly[i], poly[i + 1];
      }
    }
  }
  return F;
}

namespace {

constexpr const char* kGeometryId = "human-baseMesh";
constexpr std::uint64_t kMaxDaeBytes = std::uint64_t{1} << 30;  // refuse zip bombs

/// Where an error happened: the file, and inside a zip the entry.
struct Origin {
  std::string path;
  std::string entry;  // empty for a plain .dae

  std::string name() const { return entry.empty() ? path : path + " (entry " + entry + ")"; }
  [[noreturn]] void fail(const std::string& problem) const { throw Error(name() + ": " + problem); }
};

constexpr std::string_view kRetry =
    "; reinstall assimp-testmodels (apt-get install --reinstall assimp-testmodels) or pass an "
    "intact human.zae";



std::string shown(std::string_view token) {
  std::string s(token.substr(0, 32));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  return "'" + s + (token.size() > 32 ? "...'" : "'");
}

std::vector<double> parseDoubles(const Origin& origin, const char* text, const std::string& what) {
  std::vector<double> values;
  for (std::string_view tok : tokens(text)) {
    if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
    double v = 0.0;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || end != tok.data() + tok.size() || !std::isfinite(v)) {
      origin.fail(what + " value " + std::to_string(values.size()) + " " + shown(tok) +
                  " is not a finite number" + std::string(kRetry));
    }
    values.push_back(v);
  }
  return values;
}

std::vector<long long> parseInts(const Origin& origin, const char* text, const std::string& what) {
  std::vector<long long> values;
  for (std::string_view tok : tokens(text)) {
    long long v = 0;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || end != tok.data() + tok.size()) {
      origin.fail(what + " entry " + std::to_string(values.size()) + " " + shown(tok) +
                  " is not an integer" + std::string(kRetry));
    }
    values.push_back(v);
  }
  return values;
}

/// A non-negative integer attribute that must be present.
long long requiredCount(const Origin& origin, pugi::xml_node node, const char* attribute) {
  pugi::xml_attribute a = node.attribute(attribute);
  const std::string text = a.value();
  long long v = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (a.empty() || ec != std::errc() || end != text.data() + text.size() || v < 0) {
    origin.fail("<" + std::string(node.name()) + "> has no valid " + attribute + " attribute" +
                std::string(kRetry));
  }
  return v;
}

/// The id an url such as "#human-base-Position" points to.
std::string_view urlTarget(const char* url) {
  std::string_view s(url);
  if (!s.empty() && s.front() == '#') s.remove_prefix(1);
  return s;
}

pugi::xml_node childWithId(pugi::xml_node parent, const char* tag, std::string_view id) {
  for (pugi::xml_node n : parent.children(tag)) {
    if (id == n.attribute("id").value()) return n;
  }
  return {};
}

std::string readWholeFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw Error("template not found at " + path +
                ": install the Debian package assimp-testmodels (apt-get install "
                "assimp-testmodels)");
  }
  return readFileBytes(path, "human.zae or human.dae");
}

bool endsWithNoCase(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  return std::equal(suffix.begin(), suffix.end(), s.end() - static_cast<long>(suffix.size()),
                    [](char x, char y) {
                      return std::tolower(static_cast<unsigned char>(x)) ==
                             std::tolower(static_cast<unsigned char>(y));
                    });
}

std::string readEntry(const std::string& path, zip_t* archive, zip_int64_t index) {
  const std::string name = zip_get_name(archive, static_cast<zip_uint64_t>(index), 0);
  const Origin origin{path, name};
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(archive, static_cast<zip_uint64_t>(index), 0, &st) != 0 ||
      !(st.valid & ZIP_STAT_SIZE)) {
    origin.fail("cannot read the entry's size (" + std::string(zip_strerror(archive)) + ")" +
                std::string(kRetry));
  }
  if (st.size > kMaxDaeBytes) {
    origin.fail("entry is larger than 1 GiB, which no template is" + std::string(kRetry));
  }
  std::unique_ptr<zip_file_t, decltype(&zip_fclose)> file(
      zip_fopen_index(archive, static_cast<zip_uint64_t>(index), 0), &zip_fclose);
  if (!file) {
    origin.fail("cannot open the entry (" + std::string(zip_strerror(archive)) + ")" +
                std::string(kRetry));
  }
  std::string data(static_cast<std::size_t>(st.size), '\0');
  zip_uint64_t done = 0;
  while (done < st.size) {
    const zip_int64_t got = zip_fread(file.get(), data.data() + done, st.size - done);
    if (got <= 0) {
      origin.fail("cannot decompress the entry (" + std::string(zip_file_strerror(file.get())) +
                  ")" + std::string(kRetry));
    }
    done += static_cast<zip_uint64_t>(got);
  }
  char extra = 0;
  if (zip_fread(file.get(), &extra, 1) != 0) {  // also runs the CRC check at the end
    origin.fail("entry is corrupt (" + std::string(zip_file_strerror(file.get())) + ")" +
                std::string(kRetry));
  }
  return data;
}

/// The .dae inside a .zae: the one manifest.xml names, else the only .dae in the archive.
std::pair<std::string, std::string> extractDae(const std::string& path) {
  int code = 0;
  zip_t* raw = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (raw == nullptr) {
    zip_error_t error;
    zip_error_init_with_code(&error, code);
    const std::string reason = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw Error(path + ": is not a readable zip archive (" + reason + ")" + std::string(kRetry));
  }
  std::unique_ptr<zip_t, decltype(&zip_discard)> archive(raw, &zip_discard);

  std::string daeName;
  const zip_int64_t manifest = zip_name_locate(archive.get(), "manifest.xml", ZIP_FL_NOCASE);
  if (manifest >= 0) {
    const std::string text = readEntry(path, archive.get(), manifest);
    pugi::xml_document doc;
    const pugi::xml_parse_result parsed = doc.load_buffer(text.data(), text.size());
    const Origin origin{path, "manifest.xml"};
    if (!parsed) {
      origin.fail("XML parse error at byte " + std::to_string(parsed.offset) + " (" +
                  parsed.description() + ")" + std::string(kRetry));
    }
    std::string_view root = doc.child("dae_root").child_value();
    while (!root.empty() && isSpace(root.front())) root.remove_prefix(1);
    while (!root.empty() && isSpace(root.back())) root.remove_suffix(1);
    if (root.starts_with("./")) root.remove_prefix(2);
    if (root.empty()) origin.fail("has no <dae_root>" + std::string(kRetry));
    daeName = root;
  } else {
    const zip_int64_t n = zip_get_num_entries(archive.get(), 0);
    std::vector<std::string> found;
    for (zip_int64_t i = 0; i < n; ++i) {
      const char* name = zip_get_name(archive.get(), static_cast<zip_uint64_t>(i), 0);
      if (name != nullptr && endsWithNoCase(name, ".dae")) found.emplace_back(name);
    }
    if (found.empty()) {
      throw Error(path + ": the archive holds no .dae file" + std::string(kRetry));
    }
    if (found.size() > 1) {
      throw Error(path + ": the archive holds " + std::to_string(found.size()) +
                  " .dae files and no manifest.xml naming the root one; pass the .dae itself");
    }
    daeName = found.front();
  }
  const zip_int64_t index = zip_name_locate(archive.get(), daeName.c_str(), 0);
  if (index < 0) {
    throw Error(path + ": manifest.xml names " + shown(daeName) +
                " but the archive has no such entry" + std::string(kRetry));
  }
  return {readEntry(path, archive.get(), index), daeName};
}

/// The transform a node's <matrix>, <translate>, <rotate> and <scale> children make, in order.
Eigen::Matrix4d localTransform(const Origin& origin, pugi::xml_node node) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (pugi::xml_node t : node.children()) {
    const std::string_view tag = t.name();
    auto values = [&](std::size_t n) {
      std::vector<double> v = parseDoubles(origin, t.child_value(), "<" + std::string(tag) + ">");
      if (v.size() != n) {
        origin.fail("<" + std::string(tag) + "> of node " + shown(node.attribute("id").value()) +
                    " has " + std::to_string(v.size()) + " values instead of " + std::to_string(n) +
                    std::string(kRetry));
      }
      return v;
    };
    Eigen::Matrix4d L = Eigen::Matrix4d::Identity();
    if (tag == "matrix") {
      const std::vector<double> v = values(16);
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) L(r, c) = v[static_cast<std::size_t>(4 * r + c)];
      }
    } else if (tag == "translate") {
      const std::vector<double> v = values(3);
      L.block<3, 1>(0, 3) << v[0], v[1], v[2];
    } else if (tag == "scale") {
      const std::vector<double> v = values(3);
      L.diagonal().head<3>() << v[0], v[1], v[2];
    } else if (tag == "rotate") {
      const std::vector<double> v = values(4);
      const Eigen::Vector3d axis(v[0], v[1], v[2]);
      if (axis.norm() == 0.0) origin.fail("<rotate> has a zero axis" + std::string(kRetry));
      L.block<3, 3>(0, 0) =
          Eigen::AngleAxisd(v[3] * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
    } else if (tag == "lookat" || tag == "skew") {
      origin.fail("node transform <" + std::string(tag) + "> is not supported" +
                  std::string(kRetry));
    } else {
      continue;
    }
    M = M * L;
  }
  return M;
}

/// Depth-first search for the node instancing `geometryId`; its world transform goes in `out`.
bool findInstance(const Origin& origin, pugi::xml_node node, const Eigen::Matrix4d& parent,
                  std::string_view geometryId, Eigen::Matrix4d& out) {
  const Eigen::Matrix4d M = parent * localTransform(origin, node);
  for (pugi::xml_node g : node.children("instance_geometry")) {
    if (urlTarget(g.attribute("url").value()) == geometryId) {
      out = M;
      return true;
    }
  }
  for (pugi::xml_node child : node.children("node")) {
    if (findInstance(origin, child, M, geometryId, out)) return true;
  }
  return false;
}

/// World transform of the geometry: the first node of the scene's visual scene instancing it,
/// identity if no node does.
Eigen::Matrix4d geometryTransform(const Origin& origin, pugi::xml_node collada) {
  pugi::xml_node scenes = collada.child("library_visual_scenes");
  pugi::xml_node scene = scenes.child("visual_scene");
  const std::string_view wanted =
      urlTarget(collada.child("scene").child("instance_visual_scene").attribute("url").value());
  if (!wanted.empty()) {
    pugi::xml_node named = childWithId(scenes, "visual_scene", wanted);
    if (named) scene = named;
  }
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (pugi::xml_node node : scene.children("node")) {
    if (findInstance(origin, node, Eigen::Matrix4d::Identity(), kGeometryId, M)) break;
  }
  return M;
}

/// The positions of the <vertices> element `verticesId`, in file order.
Points readPositions(const Origin& origin, pugi::xml_node mesh, std::string_view verticesId) {
  pugi::xml_node vertices = childWithId(mesh, "vertices", verticesId);
  if (!vertices) {
    origin.fail("geometry " + std::string(kGeometryId) + " has no <vertices id=\"" +
                std::string(verticesId) + "\">" + std::string(kRetry));
  }
  std::string_view sourceId;
  for (pugi::xml_node input : vertices.children("input")) {
    if (std::string_view(input.attribute("semantic").value()) == "POSITION") {
      sourceId = urlTarget(input.attribute("source").value());
    }
  }
  pugi::xml_node source = childWithId(mesh, "source", sourceId);
  if (sourceId.empty() || !source) {
    origin.fail("<vertices> has no POSITION input naming a <source> of the geometry" +
                std::string(kRetry));
  }
  pugi::xml_node array = source.child("float_array");
  if (!array) origin.fail("position source has no <float_array>" + std::string(kRetry));
  const std::string arrayName = "float_array " + std::string(array.attribute("id").value());
  const std::vector<double> values = parseDoubles(origin, array.child_value(), arrayName);
  const long long declared = requiredCount(origin, array, "count");
  if (declared != static_cast<long long>(values.size())) {
    origin.fail(arrayName + " declares count=" + std::to_string(declared) + " but holds " +
                std::to_string(values.size()) + " values" + std::string(kRetry));
  }

  pugi::xml_node accessor = source.child("technique_common").child("accessor");
  if (!accessor) origin.fail("position source has no <accessor>" + std::string(kRetry));
  if (urlTarget(accessor.attribute("source").value()) != array.attribute("id").value()) {
    origin.fail("position accessor does not read " + arrayName + std::string(kRetry));
  }
  const long long count = requiredCount(origin, accessor, "count");
  const long long stride =
      accessor.attribute("stride") ? requiredCount(origin, accessor, "stride") : 1;
  const long long offset =
      accessor.attribute("offset") ? requiredCount(origin, accessor, "offset") : 0;
  if (stride < 3) {
    origin.fail("position accessor has stride " + std::to_string(stride) +
                "; positions need 3 values (X Y Z)" + std::string(kRetry));
  }
  if (count > std::numeric_limits<int>::max() ||
      (count > 0 && offset + (count - 1) * stride + 3 > declared)) {
    origin.fail("position accessor reads " + std::to_string(count) + " positions of stride " +
                std::to_string(stride) + " but " + arrayName + " holds only " +
                std::to_string(declared) + " values" + std::string(kRetry));
  }
  Points V(count, 3);
  for (long long i = 0; i < count; ++i) {
    for (int k = 0; k < 3; ++k) V(i, k) = values[static_cast<std::size_t>(offset + i * stride + k)];
  }
  return V;
}

TriMesh parseCollada(const Origin& origin, const std::string& xml) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(xml.data(), xml.size());
  if (!parsed) {
    origin.fail("XML parse error at byte " + std::to_string(parsed.offset) + " (" +
                parsed.description() + "); the file is not a valid COLLADA .dae" +
                std::string(kRetry));
  }
  pugi::xml_node collada = doc.child("COLLADA");
  if (!collada) {
    origin.fail("is not a COLLADA document (no <COLLADA> root element)" + std::string(kRetry));
  }

  const pugi::xml_node asset = collada.child("asset");
  const double metres = asset.child("unit").attribute("meter").as_double(1.0);
  if (!(metres > 0.0) || !std::isfinite(metres)) {
    origin.fail("<unit meter> is not a positive number" + std::string(kRetry));
  }
  const std::string_view up = asset.child_value("up_axis");
  if (!up.empty() && up.find("Y_UP") == std::string_view::npos) {
    origin.fail("up axis " + shown(up) + " is not supported; the template is Y_UP" +
                std::string(kRetry));
  }

  pugi::xml_node geometry;
  for (pugi::xml_node library : collada.children("library_geometries")) {
    geometry = childWithId(library, "geometry", kGeometryId);
    if (geometry) break;
  }
  if (!geometry) {
    origin.fail("has no geometry '" + std::string(kGeometryId) +
                "'; pass the MakeHuman template human.zae from assimp-testmodels");
  }
  pugi::xml_node mesh = geometry.child("mesh");
  if (!mesh) origin.fail("geometry " + std::string(kGeometryId) + " has no <mesh>");

  Points V;
  std::string verticesId;
  std::vector<std::vector<int>> polygons;
  int primitives = 0;
  for (pugi::xml_node prim : mesh.children()) {
    const std::string_view tag = prim.name();
    if (tag == "source" || tag == "vertices" || tag == "extra") continue;
    if (tag != "polylist" && tag != "triangles") {
      origin.fail("geometry " + std::string(kGeometryId) + " uses <" + std::string(tag) +
                  ">, which is not supported (only <polylist> and <triangles>)" +
                  std::string(kRetry));
    }
    ++primitives;
    const std::string what = "<" + std::string(tag) + "> " + std::to_string(primitives);

    long long vertexOffset = -1;
    long long stride = 0;
    for (pugi::xml_node input : prim.children("input")) {
      const long long offset = requiredCount(origin, input, "offset");
      if (offset > 1000) {
        origin.fail(what + " has an input offset of " + std::to_string(offset) +
                    ", more than any COLLADA exporter writes" + std::string(kRetry));
      }
      stride = std::max(stride, offset + 1);
      if (std::string_view(input.attribute("semantic").value()) == "VERTEX") {
        vertexOffset = offset;
        const std::string_view id = urlTarget(input.attribute("source").value());
        if (verticesId.empty()) {
          verticesId = id;
          V = readPositions(origin, mesh, verticesId);
        } else if (verticesId != id) {
          origin.fail(what + " reads other <vertices> than the first primitive" +
                      std::string(kRetry));
        }
      }
    }
    if (vertexOffset < 0) origin.fail(what + " has no VERTEX input" + std::string(kRetry));

    const long long count = requiredCount(origin, prim, "count");
    const std::vector<long long> p = parseInts(origin, prim.child_value("p"), what + " <p>");
    const auto available = static_cast<long long>(p.size()) / stride;  // corners <p> can hold
    auto mismatch = [&] {
      origin.fail(what + " <p> holds " + std::to_string(p.size()) +
                  " indices, which is not the number of corners listed by " +
                  (tag == "polylist" ? "<vcount>" : "count") + " times " + std::to_string(stride) +
                  " inputs" + std::string(kRetry));
    };
    std::vector<long long> vcount;
    if (tag == "polylist") {
      vcount = parseInts(origin, prim.child_value("vcount"), what + " <vcount>");
      if (static_cast<long long>(vcount.size()) != count) {
        origin.fail(what + " declares count=" + std::to_string(count) + " but <vcount> lists " +
                    std::to_string(vcount.size()) + " polygons" + std::string(kRetry));
      }
    } else {
      if (count > available / 3) mismatch();
      vcount.assign(static_cast<std::size_t>(count), 3);
    }
    long long corners = 0;
    for (std::size_t k = 0; k < vcount.size(); ++k) {
      if (vcount[k] < 3) {
        origin.fail(what + " polygon " + std::to_string(k) + " has " + std::to_string(vcount[k]) +
                    " corners; a polygon needs at least 3" + std::string(kRetry));
      }
      if (vcount[k] > available - corners) mismatch();  // checked so the sum cannot overflow
      corners += vcount[k];
    }
    if (static_cast<long long>(p.size()) != corners * stride) mismatch();
    std::size_t corner = 0;
    for (long long n : vcount) {
      std::vector<int> poly(static_cast<std::size_t>(n));
      for (int& v : poly) {
        const long long index =
            p[corner * static_cast<std::size_t>(stride) + static_cast<std::size_t>(vertexOffset)];
        if (index < 0 || index >= V.rows()) {
          origin.fail(what + " corner " + std::to_string(corner) + " uses vertex " +
                      std::to_string(index) + " outside [0, " + std::to_string(V.rows()) + ")" +
                      std::string(kRetry));
        }
        v = static_cast<int>(index);
        ++corner;
      }
      polygons.push_back(std::move(poly));
    }
  }
  if (polygons.empty()) {
    origin.fail("geometry " + std::string(kGeometryId) + " has no polygons" + std::string(kRetry));
  }

  const Eigen::Matrix4d M = geometryTransform(origin, collada);
  if (M != Eigen::Matrix4d::Identity() || metres != 1.0) {
    const Eigen::Matrix3d A = metres * M.block<3, 3>(0, 0);
    const Eigen::RowVector3d b = metres * M.block<3, 1>(0, 3).transpose();
    V = (V * A.transpose()).rowwise() + b;
    if (A.determinant() < 0.0) {  // a mirroring transform turns the surface inside out
      for (std::vector<int>& poly : polygons) std::reverse(poly.begin(), poly.end());
    }
  }
  return TriMesh{V, triangulatePolygons(V, polygons)};
}

}  // namespace

TriMesh loadTemplate(const std::string& path) {
  const std::string data = readWholeFile(path);
  const bool isZip = data.starts_with(std::string_view("PK\x03\x04", 4)) ||
                     data.starts_with(std::string_view("PK\x05\x06", 4));
  if (isZip) {
    const auto [xml, entry] = extractDae(path);
    return parseCollada(Origin{path, entry}, xml);
  }
  if (endsWithNoCase(path, ".zae")) {
    throw Error(path + ": is not a zip archive, though a .zae must be one" + std::string(kRetry));
  }
  return parseCollada(Origin{path, ""}, data);
}

}  // namespace panoman
