#include "core/io/openmesh_formats.h"

// MeshIO.hh first: OpenMesh registers its readers and writers only if it precedes the mesh
// kernel headers.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

#include "core/base/error.h"
#include "core/base/text.h"

namespace panoman {
namespace {

/// Double positions, as TriMesh holds them (OpenMesh's OFF and STL readers and writers round
/// them to float32 all the same).
struct Traits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<Traits>;

/// OpenMesh prints warnings (a dropped face, "write ascii file") to stderr and stdout; the
/// programs print one line per error, so its streams are switched off once.
void silenceOpenMesh() {
  static const bool silenced = [] {
    omerr().disable();
    omlog().disable();
    omout().disable();
    return true;
  }();
  (void)silenced;
}

/// A token for a one-line message: quoted, cut to 24 characters, unprintables as '?'.
std::string shownToken(std::string_view token) {
  std::string s = "'";
  for (char c : token.substr(0, 24)) {
    const auto u = static_cast<unsigned char>(c);
    s += (u < 0x20 || u > 0x7e) ? '?' : c;
  }
  s += token.size() > 24 ? "...'" : "'";
  return s;
}

/// The whole token as a T (from_chars: locale-free, no leading '+'); false otherwise.
template <class T>
bool wholeToken(std::string_view tok, T& value) {
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), value);
  return ec == std::errc() && end == tok.data() + tok.size();
}

/// The lines of a text file, numbered from 1, '\r' before '\n' dropped.
class Lines {
 public:
  explicit Lines(std::string_view text) : text_(text) {}
  /// The next non-blank line's tokens; false at the end of the text.
  bool next(std::vector<std::string_view>& tok) {
    while (pos_ < text_.size()) {
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      const std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++number_;
      tok = tokens(line);
      if (tok.empty()) continue;
      return true;
    }
    return false;
  }
  long long number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  long long number_ = 0;
};

/// Runs OpenMesh's reader for `extension` on `bytes` into a PolyMesh.
PolyMesh readWithOpenMesh(const std::string& path, const std::string& bytes, const char* extension,
                          bool binary) {
  silenceOpenMesh();
  PolyMesh mesh;
  OpenMesh::IO::Options options;
  if (binary) options += OpenMesh::IO::Options::Binary;
  std::istringstream in(bytes, std::ios::in | std::ios::binary);
  bool ok = false;
  try {
    ok = OpenMesh::IO::read_mesh(mesh, in, extension, options);
  } catch (const std::bad_alloc&) {
    throw Error(path + ": not enough memory to read the mesh");
  } catch (const std::exception& e) {
    throw Error(path + ": OpenMesh could not read the file: " + shownToken(e.what()));
  }
  if (!ok) throw Error(path + ": OpenMesh could not read the file; it is not a valid mesh");
  return mesh;
}

/// OpenMesh's mesh as arrays, refused unless it has the file's counts: OpenMesh drops a face
/// whose corners repeat or are out of range, and copies the vertices of a non-manifold face,
/// instead of refusing them.
PolygonMesh polygonsOf(const std::string& path, const PolyMesh& mesh, std::size_t vertices,
                       std::size_t faces) {
  if (mesh.n_faces() != faces) {
    throw Error(path + ": " + std::to_string(faces - std::min(faces, mesh.n_faces())) + " of " +
                std::to_string(faces) +
                " faces could not be built (a face repeats a vertex or makes an edge or vertex "
                "non-manifold); the mesh is refused");
  }
  if (mesh.n_vertices() != vertices) {
    throw Error(path + ": " + std::to_string(mesh.n_vertices()) +
                " vertices built for the file's " + std::to_string(vertices) +
                " (a face makes an edge or vertex non-manifold); the mesh is refused");
  }
  PolygonMesh out;
  out.V.resize(static_cast<Eigen::Index>(vertices), 3);
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    for (int k = 0; k < 3; ++k) out.V(v.idx(), k) = p[k];
    if (!out.V.row(v.idx()).allFinite()) {
      throw Error(path + ": vertex " + std::to_string(v.idx()) +
                  " has a coordinate that is not finite or beyond the float32 range");
    }
  }
  out.polygons.reserve(faces);
  for (const auto f : mesh.faces()) {
    std::vector<int>& corners = out.polygons.emplace_back();
    for (const auto v : mesh.fv_range(f)) corners.push_back(v.idx());
  }
  return out;
}

constexpr long long kMaxCount = std::numeric_limits<int>::max();

// ---------------------------------------------------------------------------------------------
// OFF

PolygonMesh readOff(const std::string& path, const std::string& bytes) {
  Lines lines(bytes);
  std::vector<std::string_view> tok;
  auto fail = [&](const std::string& problem) -> void {
    throw Error(path + ":" + std::to_string(lines.number()) + ": " + problem);
  };
  // OpenMesh's OFF reader does not skip comments: it reads them as numbers.
  auto nextOffLine = [&] {
    if (!lines.next(tok)) return false;
    for (const std::string_view t : tok) {
      if (t.find('#') != std::string_view::npos) fail("comments ('#') are not read in OFF files");
    }
    return true;
  };
  if (!nextOffLine()) throw Error(path + ": empty file; an OFF mesh starts with 'OFF'");
  if (tok[0] != "OFF") {
    fail("not a plain OFF file: the first line is " + shownToken(tok[0]) +
         ", not 'OFF' (COFF, NOFF, 4OFF, nOFF and binary OFF are not read)");
  }
  if (tok.size() != 1) fail("'OFF' must stand alone on the first line, the counts on the next");
  long long counts[3] = {-1, -1, -1};
  if (!nextOffLine() || tok.size() != 3 || !wholeToken(tok[0], counts[0]) ||
      !wholeToken(tok[1], counts[1]) || !wholeToken(tok[2], counts[2]) || counts[0] < 0 ||
      counts[1] < 0 || counts[2] < 0) {
    fail("the line after 'OFF' must hold the counts '#vertices #faces #edges'");
  }
  const long long nv = counts[0];
  const long long nf = counts[1];
  // Each vertex and face takes at least 6 bytes ("0 0 0\n"): bounds what OpenMesh reserves.
  if (nv > kMaxCount || nf > kMaxCount || (nv + nf) * 6 > static_cast<long long>(bytes.size())) {
    fail("the counts " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
         " faces cannot fit in the file's " + std::to_string(bytes.size()) + " bytes");
  }
  if (nf == 0) throw Error(path + ": no faces (a count of 0); a mesh file needs at least one face");
  for (long long i = 0; i < nv; ++i) {
    if (!nextOffLine())
      fail("the file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices");
    if (tok.size() != 3) fail("a vertex line needs exactly 3 coordinates (x y z)");
    for (const std::string_view t : tok) {
      double x = 0.0;
      if (!wholeToken(t, x)) fail("cannot read " + shownToken(t) + " as a number");
      if (!std::isfinite(x) || std::abs(x) > std::numeric_limits<float>::max()) {
        fail("vertex coordinate " + shownToken(t) + " is not finite as a float32");
      }
    }
  }
  for (long long f = 0; f < nf; ++f) {
    if (!nextOffLine())
      fail("the file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    long long n = 0;
    if (!wholeToken(tok[0], n) || n < 3) {
      fail("a face line starts with its corner count, at least 3, not " + shownToken(tok[0]));
    }
    if (static_cast<long long>(tok.size()) != n + 1) {
      fail("the face has " + std::to_string(tok.size() - 1) + " indices after its count " +
           std::to_string(n) + " (colours after a face are not read)");
    }
    for (std::size_t k = 1; k < tok.size(); ++k) {
      long long index = -1;
      if (!wholeToken(tok[k], index)) fail("cannot read " + shownToken(tok[k]) + " as an index");
      if (index < 0 || index >= nv) {
        fail("face index " + std::to_string(index) + " out of range: the file has " +
             std::to_string(nv) + " vertices (0-based)");
      }
    }
  }
  if (nextOffLine()) fail("data after the last face: the counts do not match the data");
  const PolyMesh mesh = readWithOpenMesh(path, bytes, ".off", false);
  return polygonsOf(path, mesh, static_cast<std::size_t>(nv), static_cast<std::size_t>(nf));
}

// ---------------------------------------------------------------------------------------------
// STL

constexpr std::size_t kStlHeader = 84;    // 80 bytes of text, then the uint32 triangle count
constexpr std::size_t kStlTriangle = 50;  // normal, 3 corners (12 float32), uint16 attributes

/// The triangle count of a binary STL if `bytes` is one (its size is exactly the count's), else
/// -1.
long long binaryStlCount(const std::string& bytes) {
  if (bytes.size() < kStlHeader) return -1;
  std::uint32_t n = 0;
  for (int i = 3; i >= 0; --i) {
    n = (n << 8) | static_cast<unsigned char>(bytes[80 + static_cast<std::size_t>(i)]);
  }
  if (bytes.size() - kStlHeader != static_cast<std::uint64_t>(n) * kStlTriangle) return -1;
  return n;
}

/// Checks an ASCII STL's syntax; returns its number of facets.
long long asciiStlFacets(const std::string& path, const std::string& bytes) {
  Lines lines(bytes);
  std::vector<std::string_view> tok;
  auto fail = [&](const std::string& problem) -> void {
    throw Error(path + ":" + std::to_string(lines.number()) + ": " + problem);
  };
  auto expect = [&](std::string_view a, std::string_view b, std::size_t numbers) {
    const std::size_t words = b.empty() ? 1 : 2;
    if (!lines.next(tok)) fail("the file ends inside a facet; the STL is incomplete");
    if (tok[0] != a || (words == 2 && (tok.size() < 2 || tok[1] != b)) ||
        tok.size() != words + numbers) {
      fail("expected '" + std::string(a) + (words == 2 ? " " + std::string(b) : "") + "'" +
           (numbers > 0 ? " and 3 numbers" : "") + ", not " + shownToken(tok[0]));
    }
    for (std::size_t k = words; k < tok.size(); ++k) {
      double x = 0.0;
      if (!wholeToken(tok[k], x)) fail("cannot read " + shownToken(tok[k]) + " as a number");
      if (!std::isfinite(x) || std::abs(x) > std::numeric_limits<float>::max()) {
        fail("coordinate " + shownToken(tok[k]) + " is not finite as a float32");
      }
    }
  };
  if (!lines.next(tok) || tok[0] != "solid") {
    throw Error(path +
                ": not an STL file: neither binary (84 header bytes and 50 per triangle) nor "
                "ASCII (starting with 'solid')");
  }
  long long facets = 0;
  for (;;) {
    if (!lines.next(tok)) fail("the file ends without 'endsolid'");
    if (tok[0] == "endsolid") break;
    if (tok[0] != "facet" || tok.size() != 5 || tok[1] != "normal") {
      fail("expected 'facet normal' and 3 numbers or 'endsolid', not " + shownToken(tok[0]));
    }
    for (std::size_t k = 2; k < 5; ++k) {
      double x = 0.0;
      if (!wholeToken(tok[k], x)) fail("cannot read " + shownToken(tok[k]) + " as a number");
    }
    expect("outer", "loop", 0);
    for (int corner = 0; corner < 3; ++corner) expect("vertex", "", 3);
    expect("endloop", "", 0);
    expect("endfacet", "", 0);
    if (++facets > kMaxCount) fail("more than 2^31 - 1 facets; the mesh is too large");
  }
  if (lines.next(tok)) fail("data after 'endsolid'");
  return facets;
}

PolygonMesh readStl(const std::string& path, const std::string& bytes) {
  long long facets = binaryStlCount(bytes);
  const bool binary = facets >= 0;
  if (binary) {
    for (long long t = 0; t < facets; ++t) {
      for (std::size_t k = 0; k < 12; ++k) {
        float x = 0.0f;
        std::memcpy(
            &x, bytes.data() + kStlHeader + static_cast<std::size_t>(t) * kStlTriangle + 4 * k, 4);
        if (!std::isfinite(x)) {
          throw Error(path + ": triangle " + std::to_string(t) + " has a NaN or infinite number");
        }
      }
    }
  } else {
    facets = asciiStlFacets(path, bytes);
  }
  if (facets == 0) throw Error(path + ": no triangles; a mesh file needs at least one face");
  const PolyMesh mesh = readWithOpenMesh(path, bytes, ".stl", binary);
  // Welding makes one vertex per distinct position; OpenMesh copies a position to get around a
  // non-manifold edge or vertex, so a repeated position means such a face.
  std::vector<std::array<double, 3>> positions;
  positions.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    positions.push_back({p[0], p[1], p[2]});
  }
  std::sort(positions.begin(), positions.end());
  const auto distinct =
      static_cast<std::size_t>(std::unique(positions.begin(), positions.end()) - positions.begin());
  return polygonsOf(path, mesh, distinct, static_cast<std::size_t>(facets));
}

// ---------------------------------------------------------------------------------------------
// Writing

PolyMesh polyMeshOf(const std::string& path, const TriMesh& mesh) {
  silenceOpenMesh();
  PolyMesh out;
  out.reserve(static_cast<std::size_t>(mesh.V.rows()), static_cast<std::size_t>(mesh.F.rows()) * 2,
              static_cast<std::size_t>(mesh.F.rows()));
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    if (mesh.V.row(i).cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()) {
      throw Error(path + ": not written: vertex " + std::to_string(i) +
                  " has a coordinate beyond the float32 range of the format");
    }
    out.add_vertex(PolyMesh::Point(mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2)));
  }
  for (Eigen::Index t = 0; t < mesh.F.rows(); ++t) {
    const int a = mesh.F(t, 0), b = mesh.F(t, 1), c = mesh.F(t, 2);
    if (a == b || b == c || c == a) {
      throw Error(path + ": not written: triangle " + std::to_string(t) +
                  " repeats a vertex; OpenMesh's mesh, which writes this format, cannot hold it");
    }
    if (!out.add_face(out.vertex_handle(static_cast<unsigned>(a)),
                      out.vertex_handle(static_cast<unsigned>(b)),
                      out.vertex_handle(static_cast<unsigned>(c)))
             .is_valid()) {
      throw Error(path + ": not written: triangle " + std::to_string(t) +
                  " makes an edge or vertex non-manifold; OpenMesh's mesh, which writes this "
                  "format, cannot hold it");
    }
  }
  return out;
}

}  // namespace

PolygonMesh readOffPolygons(const std::string& path, const std::string& bytes) {
  return readOff(path, bytes);
}

PolygonMesh readStlPolygons(const std::string& path, const std::string& bytes) {
  return readStl(path, bytes);
}

std::string openMeshBytes(const std::string& path, const std::string& extension,
                          const TriMesh& mesh) {
  const PolyMesh poly = polyMeshOf(path, mesh);
  OpenMesh::IO::Options options;
  if (extension != ".off") options += OpenMesh::IO::Options::Binary;
  std::ostringstream out(std::ios::out | std::ios::binary);
  // 9 significant digits print every float32 exactly (OpenMesh's OFF writer writes floats).
  if (!OpenMesh::IO::write_mesh(poly, out, extension, options, 9)) {
    throw Error(path + ": not written: OpenMesh's " + extension + " writer failed");
  }
  return out.str();
}

}  // namespace panoman
