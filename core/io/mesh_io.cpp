#include "core/io/file_bytes.h"
#include "core/io/mesh_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <limits>
#include <string_view>
#include <system_error>
#include <vector>

#include "core/base/error.h"
#include "core/base/text.h"
#include "core/io/atomic_file.h"
#include "core/io/gltf_io.h"
#include "core/io/openmesh_formats.h"
#include "core/io/template_mesh.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;

// OBJ and PLY: our own readers and writers; OFF and STL: OpenMesh (core/io/openmesh_formats.h).
enum class Format { Obj, Ply, Off, Stl, Glb };

constexpr long long kMaxIndex = std::numeric_limits<int>::max();

Format formatOf(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".obj") return Format::Obj;
  if (ext == ".ply") return Format::Ply;
  if (ext == ".off") return Format::Off;
  if (ext == ".stl") return Format::Stl;
  if (ext == ".om") {
    // OpenMesh's OM reader copies the file's halfedge connectivity into the mesh unchecked: a
    // damaged file fails an assertion inside OpenMesh (docs/formats.md).
    throw Error(path + ": OpenMesh's .om files are not read or written (a damaged one crashes "
                       "OpenMesh's reader); save the mesh as .off, .ply or .obj");
  }
  if (ext == ".glb") return Format::Glb;
  if (ext.empty()) {
    throw Error(path + ": has no extension; name the mesh file .obj, .ply, .off, .stl or .glb");
  }
  throw Error(path + ": unknown mesh extension '" + ext + "'; use .obj, .ply, .off, .stl or .glb");
}

/// A token quoted for a one-line message: at most 32 characters, unprintables as '?'.
std::string shown(std::string_view token) {
  std::string s(token.substr(0, 32));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  return "'" + s + (token.size() > 32 ? "...'" : "'");
}


/// The whole token as a double (a leading '+' is allowed); false if it is not a number.
bool parseReal(std::string_view tok, double& v) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && end == tok.data() + tok.size();
}

/// The whole token as an integer (a leading '+' is allowed); false if it is not an integer.
bool parseInteger(std::string_view tok, long long& v) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && end == tok.data() + tok.size();
}


TriMesh assemble(const std::vector<double>& xyz, const std::vector<std::vector<int>>& polygons) {
  const auto n = static_cast<Eigen::Index>(xyz.size() / 3);
  TriMesh mesh;
  mesh.V = Eigen::Map<const Points>(xyz.data(), n, 3);
  mesh.F = triangulatePolygons(mesh.V, polygons);
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// OBJ

TriMesh readObj(const std::string& path, const std::string& text) {
  std::vector<double> xyz;
  std::vector<std::vector<int>> polygons;
  std::vector<long long> polygonLines;  // positive indices may point forward: checked at the end

  long long line = 0;
  auto fail = [&](long long at, const std::string& problem) -> void {
    throw Error(path + ":" + std::to_string(at) + ": " + problem);
  };

  std::size_t pos = 0;
  std::string statement;
  while (pos < text.size()) {
    const long long first = line + 1;
    statement.clear();
    for (;;) {  // one statement: a line, plus the lines a trailing backslash continues it with
      std::size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      std::string_view piece(text.data() + pos, end - pos);
      pos = end < text.size() ? end + 1 : end;
      ++line;
      if (!piece.empty() && piece.back() == '\r') piece.remove_suffix(1);
      if (!piece.empty() && piece.back() == '\\') {
        statement.append(piece.substr(0, piece.size() - 1)).push_back(' ');
        if (pos < text.size()) continue;
      } else {
        statement.append(piece);
      }
      break;
    }
    if (const std::size_t hash = statement.find('#'); hash != std::string::npos) {
      statement.resize(hash);
    }
    const std::vector<std::string_view> tok = tokens(statement);
    if (tok.empty()) continue;
    const std::string_view keyword = tok[0];

    if (keyword == "v") {
      if (tok.size() < 4) fail(first, "vertex needs 3 coordinates (v x y z)");
      double p[3] = {0.0, 0.0, 0.0};
      for (std::size_t i = 1; i < tok.size(); ++i) {
        double v = 0.0;
        if (!parseReal(tok[i], v)) fail(first, "cannot read " + shown(tok[i]) + " as a number");
        if (i <= 3) {
          if (!std::isfinite(v))
            fail(first, "vertex coordinate " + shown(tok[i]) + " is not finite");
          p[i - 1] = v;
        }
      }
      if (static_cast<long long>(xyz.size() / 3) >= kMaxIndex) {
        fail(first, "more than 2^31 - 1 vertices; the mesh is too large");
      }
      xyz.insert(xyz.end(), p, p + 3);
    } else if (keyword == "f") {
      if (tok.size() < 4) fail(first, "face needs at least 3 corners (f a b c)");
      const auto defined = static_cast<long long>(xyz.size() / 3);
      std::vector<int> poly;
      poly.reserve(tok.size() - 1);
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const std::string_view corner = tok[i];
        std::string_view parts[3];
        std::size_t nparts = 0;
        std::size_t start = 0;
        for (;;) {
          const std::size_t slash = corner.find('/', start);
          if (nparts == 3) fail(first, "face corner " + shown(corner) + " has more than 3 parts");
          parts[nparts++] = corner.substr(
              start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
          if (slash == std::string_view::npos) break;
          start = slash + 1;
        }
        long long k = 0;
        if (!parseInteger(parts[0], k) || k == 0) {
          fail(first, "face corner " + shown(corner) +
                          " does not start with a vertex index (1-based, or negative)");
        }
        for (std::size_t j = 1; j < nparts; ++j) {
          long long ignored = 0;
          if (!parts[j].empty() && !parseInteger(parts[j], ignored)) {
            fail(first, "face corner " + shown(corner) + " has a non-integer texture/normal index");
          }
        }
        const long long index = k > 0 ? k - 1 : defined + k;
        if (index < 0) {
          fail(first, "face index " + std::to_string(k) + " points before the first vertex: " +
                          std::to_string(defined) + " vertices are defined so far");
        }
        if (index >= kMaxIndex) {
          fail(first, "face index " + std::to_string(k) + " out of range: more than 2^31 - 1");
        }
        poly.push_back(static_cast<int>(index));
      }
      polygons.push_back(std::move(poly));
      polygonLines.push_back(first);
    } else if (keyword == "vt" || keyword == "vn" || keyword == "vp" || keyword == "g" ||
               keyword == "o" || keyword == "s" || keyword == "l" || keyword == "p" ||
               keyword == "mtllib" || keyword == "usemtl") {
      continue;
    } else {
      fail(first, "unknown statement " + shown(keyword) +
                      "; only v and f lines (and vt, vn, vp, g, o, s, l, p, mtllib, usemtl) are "
                      "read");
    }
  }

  const auto count = static_cast<long long>(xyz.size() / 3);
  for (std::size_t k = 0; k < polygons.size(); ++k) {
    for (int index : polygons[k]) {
      if (index >= count) {
        fail(polygonLines[k], "face index " + std::to_string(index + 1) +
                                  " out of range: the file has " + std::to_string(count) +
                                  " vertices");
      }
    }
  }
  if (polygons.empty()) {
    throw Error(path + ": no faces (no f lines); a mesh file needs at least one face");
  }
  return assemble(xyz, polygons);
}

std::string objText(const TriMesh& mesh, const UvCorners* uv = nullptr) {
  std::string out = "# PanoMan Studio mesh: " + std::to_string(mesh.V.rows()) + " vertices, " +
                    std::to_string(mesh.F.rows()) + " triangles\n";
  out.reserve(out.size() + static_cast<std::size_t>(mesh.V.rows()) * 64 +
              static_cast<std::size_t>(mesh.F.rows()) * 24);
  char buffer[64];
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    out += 'v';
    for (int k = 0; k < 3; ++k) {
      // Shortest text that reads back to the same double, whatever the C locale.
      const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, mesh.V(i, k));
      out += ' ';
      out.append(buffer, end);
    }
    out += '\n';
  }
  for (Eigen::Index i = 0; uv && i < uv->uv.rows(); ++i) {
    out += "vt";
    for (int k = 0; k < 2; ++k) out.append(" ").append(buffer, std::to_chars(buffer, buffer + sizeof buffer, uv->uv(i, k)).ptr);
    out += '\n';
  }
  for (Eigen::Index t = 0; t < mesh.F.rows(); ++t) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, mesh.F(t, k) + 1);
      out += ' ';
      out.append(buffer, end);
      if (uv) out.append("/").append(buffer, std::to_chars(buffer, buffer + sizeof buffer, uv->corner(t, k) + 1).ptr);
    }
    out += '\n';
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// PLY

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool typeNamed(std::string_view name, Type& type) {
  struct Named {
    std::string_view name;
    Type type;
  };
  static constexpr Named kTypes[] = {
      {"char", Type::Int8},      {"int8", Type::Int8},       {"uchar", Type::UInt8},
      {"uint8", Type::UInt8},    {"short", Type::Int16},     {"int16", Type::Int16},
      {"ushort", Type::UInt16},  {"uint16", Type::UInt16},   {"int", Type::Int32},
      {"int32", Type::Int32},    {"uint", Type::UInt32},     {"uint32", Type::UInt32},
      {"float", Type::Float32},  {"float32", Type::Float32}, {"double", Type::Float64},
      {"float64", Type::Float64}};
  for (const Named& t : kTypes) {
    if (t.name == name) {
      type = t.type;
      return true;
    }
  }
  return false;
}

std::size_t sizeOf(Type t) {
  switch (t) {
    case Type::Int8:
    case Type::UInt8:
      return 1;
    case Type::Int16:
    case Type::UInt16:
      return 2;
    case Type::Int32:
    case Type::UInt32:
    case Type::Float32:
      return 4;
    case Type::Float64:
      return 8;
  }
  return 8;
}

bool isInteger(Type t) { return t != Type::Float32 && t != Type::Float64; }

struct Property {
  std::string name;
  bool list = false;
  Type count = Type::UInt8;  // lists only
  Type value = Type::Float32;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

enum class Encoding { Ascii, LittleEndian, BigEndian };

struct Header {
  Encoding encoding = Encoding::Ascii;
  std::vector<Element> elements;
  std::size_t bodyOffset = 0;  // first byte after the end_header line
  long long bodyLine = 0;      // line number of the first body line (ASCII)
};

Header parsePlyHeader(const std::string& path, const std::string& data) {
  Header header;
  std::size_t pos = 0;
  long long line = 0;
  bool sawFormat = false;
  auto fail = [&](const std::string& problem) -> void {
    throw Error(path + ":" + std::to_string(line) + ": " + problem);
  };
  for (;;) {
    if (pos >= data.size()) {
      ++line;
      fail("the PLY header has no end_header line");
    }
    std::size_t end = data.find('\n', pos);
    if (end == std::string::npos) end = data.size();
    std::string_view text(data.data() + pos, end - pos);
    pos = end < data.size() ? end + 1 : end;
    ++line;
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    const std::vector<std::string_view> tok = tokens(text);

    if (line == 1) {
      if (tok.size() != 1 || tok[0] != "ply") fail("not a PLY file: the first line is not 'ply'");
      continue;
    }
    if (tok.empty()) fail("empty line in the PLY header");
    const std::string_view keyword = tok[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      if (tok.size() != 1) fail("end_header line has extra text");
      break;
    }
    if (keyword == "format") {
      if (tok.size() != 3 || tok[2] != "1.0") fail("format line must read 'format <type> 1.0'");
      if (tok[1] == "ascii") {
        header.encoding = Encoding::Ascii;
      } else if (tok[1] == "binary_little_endian") {
        header.encoding = Encoding::LittleEndian;
      } else if (tok[1] == "binary_big_endian") {
        header.encoding = Encoding::BigEndian;
      } else {
        fail("unknown PLY format " + shown(tok[1]));
      }
      sawFormat = true;
    } else if (keyword == "element") {
      long long count = -1;
      if (tok.size() != 3 || !parseInteger(tok[2], count) || count < 0) {
        fail("element line must read 'element <name> <count>'");
      }
      header.elements.push_back(
          Element{std::string(tok[1]), static_cast<std::uint64_t>(count), {}});
    } else if (keyword == "property") {
      if (header.elements.empty()) fail("property line before any element line");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.list = true;
        if (!typeNamed(tok[2], p.count) || !isInteger(p.count)) {
          fail("list length type " + shown(tok[2]) + " is not an integer PLY type");
        }
        if (!typeNamed(tok[3], p.value)) fail("unknown PLY type " + shown(tok[3]));
        p.name = tok[4];
      } else if (tok.size() == 3) {
        if (!typeNamed(tok[1], p.value)) fail("unknown PLY type " + shown(tok[1]));
        p.name = tok[2];
      } else {
        fail(
            "property line must read 'property <type> <name>' or "
            "'property list <type> <type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(p));
    } else {
      fail("unknown PLY header line " + shown(keyword));
    }
  }
  if (!sawFormat) {
    throw Error(path + ": the PLY header has no format line");
  }
  header.bodyOffset = pos;
  header.bodyLine = line + 1;
  return header;
}

/// Reads PLY values from binary data, in either byte order.
class BinaryReader {
 public:
  BinaryReader(const std::string& path, std::string_view data, bool bigEndian)
      : path_(path), data_(data), big_(bigEndian) {}

  void at(const Element& element, std::uint64_t index) {
    element_ = &element;
    index_ = index;
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(path_ + ": element '" + element_->name + "' " + std::to_string(index_) + ": " +
                problem);
  }
  long long integer(Type t) {
    const std::uint64_t u = raw(sizeOf(t));
    switch (t) {
      case Type::Int8:
        return static_cast<std::int8_t>(static_cast<std::uint8_t>(u));
      case Type::Int16:
        return static_cast<std::int16_t>(static_cast<std::uint16_t>(u));
      case Type::Int32:
        return static_cast<std::int32_t>(static_cast<std::uint32_t>(u));
      case Type::UInt8:
      case Type::UInt16:
      case Type::UInt32:
        return static_cast<long long>(u);
      case Type::Float32:
      case Type::Float64:
        break;
    }
    fail("expected an integer property");
  }
  double real(Type t) {
    if (t == Type::Float32) {
      return std::bit_cast<float>(static_cast<std::uint32_t>(raw(4)));
    }
    if (t == Type::Float64) return std::bit_cast<double>(raw(8));
    return static_cast<double>(integer(t));
  }
  void skip(Type t) { raw(sizeOf(t)); }
  /// Throws unless the rest of the data can hold a list of n values of type t (checked before
  /// allocating for the list).
  void requireList(long long n, Type t) const {
    if (static_cast<std::uint64_t>(n) > (data_.size() - pos_) / sizeOf(t)) truncated();
  }
  void finish() const {
    if (pos_ != data_.size()) {
      throw Error(path_ + ": " + std::to_string(data_.size() - pos_) +
                  " bytes after the last element: the header's counts do not match the data");
    }
  }

 private:
  std::uint64_t raw(std::size_t n) {
    if (data_.size() - pos_ < n) truncated();
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto byte = static_cast<std::uint64_t>(static_cast<unsigned char>(data_[pos_ + i]));
      u = big_ ? (u << 8) | byte : u | (byte << (8 * i));
    }
    pos_ += n;
    return u;
  }

  [[noreturn]] void truncated() const {
    throw Error(path_ + ": truncated binary PLY: the data ends inside element '" + element_->name +
                "' " + std::to_string(index_) + " of " + std::to_string(element_->count) +
                "; the file is incomplete, write it again");
  }

  const std::string& path_;
  std::string_view data_;
  bool big_;
  std::size_t pos_ = 0;
  const Element* element_ = nullptr;
  std::uint64_t index_ = 0;
};

/// Reads PLY values from ASCII data, one whitespace-separated token each.
class AsciiReader {
 public:
  AsciiReader(const std::string& path, std::string_view data, long long firstLine)
      : path_(path), data_(data), line_(firstLine), tokenLine_(firstLine) {}

  void at(const Element& element, std::uint64_t index) {
    element_ = &element;
    index_ = index;
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(path_ + ":" + std::to_string(tokenLine_) + ": " + problem);
  }
  long long integer(Type) {
    const std::string_view tok = token();
    long long v = 0;
    if (!parseInteger(tok, v)) fail("cannot read " + shown(tok) + " as an integer");
    return v;
  }
  double real(Type) {
    const std::string_view tok = token();
    double v = 0.0;
    if (!parseReal(tok, v)) fail("cannot read " + shown(tok) + " as a number");
    return v;
  }
  void skip(Type t) {
    if (isInteger(t)) {
      integer(t);
    } else {
      real(t);
    }
  }
  /// Throws unless the rest of the data can hold a list of n values (each at least a character).
  void requireList(long long n, Type) const {
    if (static_cast<std::uint64_t>(n) > data_.size() - pos_) {
      fail("list length " + std::to_string(n) + " exceeds the rest of the file");
    }
  }
  void finish() {
    skipSpace();
    if (pos_ != data_.size()) {
      tokenLine_ = line_;
      fail("data after the last element: the header's counts do not match the data");
    }
  }

 private:
  void skipSpace() {
    while (pos_ < data_.size() && isSpace(data_[pos_])) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  std::string_view token() {
    skipSpace();
    tokenLine_ = line_;
    if (pos_ == data_.size()) {
      fail("the data ends inside element '" + element_->name + "' " + std::to_string(index_) +
           " of " + std::to_string(element_->count) + "; the file is incomplete");
    }
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !isSpace(data_[pos_])) ++pos_;
    return data_.substr(start, pos_ - start);
  }

  const std::string& path_;
  std::string_view data_;
  std::size_t pos_ = 0;
  long long line_;
  long long tokenLine_;
  const Element* element_ = nullptr;
  std::uint64_t index_ = 0;
};

template <class Reader>
TriMesh readPlyBody(const std::string& path, const Header& header, Reader& in) {
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : header.elements) {
    if (e.name == "vertex" && vertex == nullptr) vertex = &e;
    if (e.name == "face" && face == nullptr) face = &e;
  }
  if (vertex == nullptr) throw Error(path + ": the PLY header has no 'element vertex'");
  int axis[3] = {-1, -1, -1};
  for (std::size_t j = 0; j < vertex->properties.size(); ++j) {
    const Property& p = vertex->properties[j];
    for (int k = 0; k < 3; ++k) {
      if (p.name == std::string(1, static_cast<char>('x' + k)) && !p.list && axis[k] < 0) {
        axis[k] = static_cast<int>(j);
      }
    }
  }
  if (axis[0] < 0 || axis[1] < 0 || axis[2] < 0) {
    throw Error(path + ": the PLY vertex element lacks scalar properties x, y and z");
  }
  if (face == nullptr || face->count == 0) {
    throw Error(path +
                ": no faces (no 'element face' or a count of 0); a mesh file needs at "
                "least one face");
  }
  int indices = -1;
  for (std::size_t j = 0; j < face->properties.size(); ++j) {
    const Property& p = face->properties[j];
    if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index") && indices < 0) {
      indices = static_cast<int>(j);
    }
  }
  if (indices < 0) {
    throw Error(path + ": the PLY face element has no list property vertex_indices");
  }
  if (!isInteger(face->properties[static_cast<std::size_t>(indices)].value)) {
    throw Error(path + ": the PLY face vertex_indices are not of an integer type");
  }
  if (vertex->count > static_cast<std::uint64_t>(kMaxIndex)) {
    throw Error(path + ": more than 2^31 - 1 vertices; the mesh is too large");
  }
  const auto vertexCount = static_cast<long long>(vertex->count);

  std::vector<double> xyz;
  std::vector<std::vector<int>> polygons;
  for (const Element& e : header.elements) {
    const bool isVertex = &e == vertex;
    const bool isFace = &e == face;
    // An element without properties holds no data, whatever its count claims (looping over a
    // count of 10^18 would hang).
    if (e.properties.empty()) continue;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      in.at(e, i);
      double p[3] = {0.0, 0.0, 0.0};
      for (std::size_t j = 0; j < e.properties.size(); ++j) {
        const Property& prop = e.properties[j];
        if (prop.list) {
          const long long n = in.integer(prop.count);
          if (n < 0) in.fail("list length " + std::to_string(n) + " is negative");
          in.requireList(n, prop.value);
          if (isFace && static_cast<int>(j) == indices) {
            if (n < 3) {
              in.fail("face has " + std::to_string(n) + " corners; a face needs at least 3");
            }
            std::vector<int> poly(static_cast<std::size_t>(n));
            for (int& v : poly) {
              const long long index = in.integer(prop.value);
              if (index < 0 || index >= vertexCount) {
                in.fail("face index " + std::to_string(index) + " out of range: the file has " +
                        std::to_string(vertexCount) + " vertices");
              }
              v = static_cast<int>(index);
            }
            polygons.push_back(std::move(poly));
          } else {
            for (long long k = 0; k < n; ++k) in.skip(prop.value);
          }
        } else if (isVertex && (static_cast<int>(j) == axis[0] || static_cast<int>(j) == axis[1] ||
                                static_cast<int>(j) == axis[2])) {
          const int k = static_cast<int>(j) == axis[0] ? 0 : static_cast<int>(j) == axis[1] ? 1 : 2;
          p[k] = in.real(prop.value);
          if (!std::isfinite(p[k])) {
            in.fail(std::string("vertex coordinate ") + static_cast<char>('x' + k) +
                    " is not finite (NaN or Inf)");
          }
        } else {
          in.skip(prop.value);
        }
      }
      if (isVertex) xyz.insert(xyz.end(), p, p + 3);
    }
  }
  in.finish();
  return assemble(xyz, polygons);
}

TriMesh readPly(const std::string& path, const std::string& data) {
  const Header header = parsePlyHeader(path, data);
  const std::string_view body = std::string_view(data).substr(header.bodyOffset);
  if (header.encoding == Encoding::Ascii) {
    AsciiReader in(path, body, header.bodyLine);
    return readPlyBody(path, header, in);
  }
  BinaryReader in(path, body, header.encoding == Encoding::BigEndian);
  return readPlyBody(path, header, in);
}

void putLittleEndian(std::string& out, std::uint64_t bits, std::size_t bytes) {
  for (std::size_t i = 0; i < bytes; ++i)
    out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}

std::string plyBytes(const TriMesh& mesh) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment PanoMan Studio mesh\n";
  out += "element vertex " + std::to_string(mesh.V.rows()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(mesh.F.rows()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + static_cast<std::size_t>(mesh.V.rows()) * 24 +
              static_cast<std::size_t>(mesh.F.rows()) * 13);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) putLittleEndian(out, std::bit_cast<std::uint64_t>(mesh.V(i, k)), 8);
  }
  for (Eigen::Index t = 0; t < mesh.F.rows(); ++t) {
    out.push_back(3);
    for (int k = 0; k < 3; ++k) {
      putLittleEndian(out, static_cast<std::uint32_t>(mesh.F(t, k)), 4);
    }
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Writing

void checkWritableMesh(const std::string& path, const Points& V, const Triangles& F) {
  if (F.rows() == 0) {
    throw Error(path + ": not written: the mesh has no faces; a mesh file needs at least one");
  }
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    if (!V.row(i).allFinite()) {
      throw Error(path + ": not written: vertex " + std::to_string(i) +
                  " has a NaN or infinite coordinate");
    }
  }
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (F(t, k) < 0 || F(t, k) >= V.rows()) {
        throw Error(path + ": not written: triangle " + std::to_string(t) + " uses vertex " +
                    std::to_string(F(t, k)) + " outside [0, " + std::to_string(V.rows()) +
                    ")");
      }
    }
  }
}

TriMesh readMesh(const std::string& path) {
  const Format format = formatOf(path);
  if (format == Format::Glb) {
    GlbMesh glb = readGlb(path);
    return TriMesh{std::move(glb.V), std::move(glb.F)};
  }
  return parseMesh(readFileBytes(path, "a .obj, .ply, .off or .stl mesh"), path);
}

TriMesh parseMesh(const std::string& bytes, const std::string& name) {
  PolygonMesh polygons;
  switch (formatOf(name)) {
    case Format::Obj:
      return readObj(name, bytes);
    case Format::Ply:
      return readPly(name, bytes);
    case Format::Glb: {
      GlbMesh glb = parseGlb(
          std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()), name);
      return TriMesh{std::move(glb.V), std::move(glb.F)};
    }
    case Format::Off:
      polygons = readOffPolygons(name, bytes);
      break;
    case Format::Stl:
      polygons = readStlPolygons(name, bytes);
      break;
  }
  // OpenMesh's PolyMesh keeps polygons whole; they are split by our rule (the shorter
  // diagonal), not OpenMesh's fan.
  return TriMesh{polygons.V, triangulatePolygons(polygons.V, polygons.polygons)};
}

void writeMesh(const std::string& path, const TriMesh& mesh) {
  const Format format = formatOf(path);
  if (format == Format::Glb) {
    writeGlb(path, mesh.V, mesh.F);
    return;
  }
  checkWritableMesh(path, mesh.V, mesh.F);
  switch (format) {
    case Format::Obj:
      writeFileAtomically(path, objText(mesh));
      return;
    case Format::Ply:
      writeFileAtomically(path, plyBytes(mesh));
      return;
    case Format::Off:
      writeFileAtomically(path, openMeshBytes(path, ".off", mesh));
      return;
    case Format::Stl:
      writeFileAtomically(path, openMeshBytes(path, ".stl", mesh));
      return;
    case Format::Glb:
      return;
  }
}

void writeObjWithUvs(const std::string& path, const TriMesh& mesh, const UvCorners& uv) {
  checkWritableMesh(path, mesh.V, mesh.F);
  if (uv.corner.rows() != mesh.F.rows() || !uv.uv.allFinite() ||
      (uv.corner.size() > 0 && (uv.corner.minCoeff() < 0 || uv.corner.maxCoeff() >= uv.uv.rows())))
    throw Error(path + ": not written: the UVs need one row of 3 corner indices into them per triangle");
  writeFileAtomically(path, objText(mesh, &uv));
}

}  // namespace panoman
