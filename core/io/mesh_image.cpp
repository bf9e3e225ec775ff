#include "core/io/mesh_image.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <system_error>
#include <type_traits>

#include "core/base/error.h"
#include "core/geometry/vertex_normals.h"
#include "core/io/atomic_file.h"

// The one translation unit that compiles stb_image_write's implementation. STATIC keeps its
// functions local to this file, so nothing clashes with Debian's libstb or another copy.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>

namespace panoman {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Rasterisation

/// Sub-sample precision of snapped vertex positions: 1 / kSubUnits of a sample.
constexpr std::int64_t kSubBits = 8;
constexpr std::int64_t kSubUnits = std::int64_t{1} << kSubBits;
constexpr std::int64_t kHalfUnit = kSubUnits / 2;
/// Largest sample grid side; with kSubBits it keeps on-screen coordinates below 2^22.
constexpr int kMaxSamplesPerSide = 16384;
/// Snapped coordinates up to this magnitude use exact 64-bit edge functions (products stay
/// below 2^62); triangles reaching further use the same code in double precision.
constexpr double kExactLimit = static_cast<double>(std::int64_t{1} << 30);

/// One sample of the z-buffer: the nearest triangle so far and where on it the sample lies.
struct Sample {
  float depth;  ///< view-space z (m), larger is nearer
  int tri;      ///< triangle index, -1 where nothing is drawn
  float wb;     ///< barycentric weight of the triangle's second corner in raster order
  float wc;     ///< barycentric weight of its third corner in raster order
};

struct SampleGrid {
  int w = 0;
  int h = 0;
  std::vector<Sample> s;
};

template <typename T>
T floorDiv(T a, T b) {
  if constexpr (std::is_integral_v<T>) {
    const T q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
  } else {
    return std::floor(a / b);
  }
}

/// Rasterise one triangle whose corners a, b, c (snapped sample coordinates, y down) run so
/// that the edge functions are positive inside. T is std::int64_t (exact) or double.
template <typename T>
void rasterTriangle(SampleGrid& grid, int tri, T ax, T ay, T bx, T by, T cx, T cy, float za,
                    float zb, float zc) {
  const T area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  if (!(area > 0)) return;
  const T unit = static_cast<T>(kSubUnits), half = static_cast<T>(kHalfUnit);
  // Sample centres (i * unit + half) inside the bounding box, clipped to the grid.
  const T minX = std::min({ax, bx, cx}), maxX = std::max({ax, bx, cx});
  const T minY = std::min({ay, by, cy}), maxY = std::max({ay, by, cy});
  const T lastX = static_cast<T>(grid.w - 1), lastY = static_cast<T>(grid.h - 1);
  const T i0 = std::max(T(0), -floorDiv(half - minX, unit));  // ceil((minX - half) / unit)
  const T i1 = std::min(lastX, floorDiv(maxX - half, unit));
  const T j0 = std::max(T(0), -floorDiv(half - minY, unit));
  const T j1 = std::min(lastY, floorDiv(maxY - half, unit));
  if (i0 > i1 || j0 > j1) return;

  // Edge u -> v: E(p) = (vx - ux) (py - uy) - (vy - uy) (px - ux). Top-left rule: a sample
  // exactly on an edge is inside only for a top edge (horizontal, interior below) or a left
  // edge (interior to the right); values are integers, so "> 0" is ">= 0" with a bias of -1.
  auto bias = [](T dx, T dy) { return (dy < 0 || (dy == 0 && dx > 0)) ? T(0) : T(-1); };
  const T bias0 = bias(cx - bx, cy - by), bias1 = bias(ax - cx, ay - cy),
          bias2 = bias(bx - ax, by - ay);
  const T px0 = i0 * unit + half, py0 = j0 * unit + half;
  T row0 = (cx - bx) * (py0 - by) - (cy - by) * (px0 - bx);  // weight of a
  T row1 = (ax - cx) * (py0 - cy) - (ay - cy) * (px0 - cx);  // weight of b
  T row2 = (bx - ax) * (py0 - ay) - (by - ay) * (px0 - ax);  // weight of c
  const T stepX0 = -(cy - by) * unit, stepX1 = -(ay - cy) * unit, stepX2 = -(by - ay) * unit;
  const T stepY0 = (cx - bx) * unit, stepY1 = (ax - cx) * unit, stepY2 = (bx - ax) * unit;

  const double inv = 1.0 / static_cast<double>(area);
  const float invArea = static_cast<float>(inv);
  const float dzb = static_cast<float>((zb - za) * inv), dzc = static_cast<float>((zc - za) * inv);
  const int iBegin = static_cast<int>(i0), iEnd = static_cast<int>(i1);
  for (int j = static_cast<int>(j0); j <= static_cast<int>(j1); ++j) {
    T w0 = row0, w1 = row1, w2 = row2;
    Sample* line = grid.s.data() + static_cast<std::ptrdiff_t>(j) * grid.w;
    for (int i = iBegin; i <= iEnd; ++i) {
      if (w0 + bias0 >= 0 && w1 + bias1 >= 0 && w2 + bias2 >= 0) {
        const float fb = static_cast<float>(w1), fc = static_cast<float>(w2);
        const float z = za + fb * dzb + fc * dzc;
        Sample& s = line[i];
        if (z > s.depth) s = {z, tri, fb * invArea, fc * invArea};
      }
      w0 += stepX0;
      w1 += stepX1;
      w2 += stepX2;
    }
    row0 += stepY0;
    row1 += stepY1;
    row2 += stepY2;
  }
}

// ---------------------------------------------------------------------------------------------
// Shading

// Lights in view space (+z towards the viewer). Intensities add up to about 1 where the
// surface faces both lights; grazing surfaces keep the ambient part.
constexpr float kAmbient = 0.10f;
constexpr float kHeadlight = 0.58f;
constexpr float kKey = 0.45f;
constexpr float kKeyWrap = 0.35f;  ///< wrap lighting: the key light reaches a little past 90°

Eigen::Vector3f keyLight() { return Eigen::Vector3f(-0.45f, 0.62f, 0.64f).normalized(); }

float toUnit(std::uint8_t b) { return static_cast<float>(b) / 255.0f; }

std::uint8_t toByte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

void checkFinite(double x, const char* what) {
  if (!std::isfinite(x)) throw Error(std::string("renderMesh: ") + what + " is not finite");
}

}  // namespace

Image renderMesh(const Points& V, const Triangles& F, const RenderView& view,
                 const VertexColours* vertexColours) {
  // --- checks
  if (view.width < 1 || view.height < 1) {
    throw Error("renderMesh: picture size " + std::to_string(view.width) + "x" +
                std::to_string(view.height) + " must be at least 1x1");
  }
  if (view.supersample < 1 || view.width > kMaxSamplesPerSide / view.supersample ||
      view.height > kMaxSamplesPerSide / view.supersample) {
    throw Error("renderMesh: supersample " + std::to_string(view.supersample) + " at " +
                std::to_string(view.width) + "x" + std::to_string(view.height) +
                " must be >= 1 and give at most " + std::to_string(kMaxSamplesPerSide) +
                " samples per side");
  }
  checkFinite(view.yaw_rad, "yaw_rad");
  checkFinite(view.pitch_rad, "pitch_rad");
  for (int k = 0; k < 3; ++k) checkFinite(view.background[k], "the background colour");
  if (!V.allFinite()) {
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      if (!V.row(i).allFinite()) {
        throw Error("renderMesh: vertex " + std::to_string(i) + " has a non-finite coordinate");
      }
    }
  }
  const Eigen::Index nv = V.rows();
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (F(t, k) < 0 || F(t, k) >= nv) {
        throw Error("renderMesh: triangle " + std::to_string(t) + " uses vertex " +
                    std::to_string(F(t, k)) + " outside [0, " + std::to_string(nv) + ")");
      }
    }
  }
  if (vertexColours != nullptr) {
    if (vertexColours->rows() != nv) {
      throw Error("renderMesh: " + std::to_string(vertexColours->rows()) + " vertex colours for " +
                  std::to_string(nv) + " vertices");
    }
    if (!vertexColours->allFinite()) throw Error("renderMesh: a vertex colour is not finite");
  }
  if (view.frame &&
      (view.frame->isEmpty() || !view.frame->min().allFinite() || !view.frame->max().allFinite())) {
    throw Error("renderMesh: the frame box is empty or not finite");
  }

  const int ss = view.supersample;
  const int W = view.width * ss, H = view.height * ss;
  std::array<std::uint8_t, 3> bgBytes{};
  for (int k = 0; k < 3; ++k) bgBytes[static_cast<std::size_t>(k)] = toByte(view.background[k]);

  // --- view transform and fit
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(view.pitch_rad, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(view.yaw_rad, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  Points P(nv, 3);  // view-space positions
  for (Eigen::Index i = 0; i < nv; ++i) P.row(i) = (R * V.row(i).transpose()).transpose();
  Eigen::AlignedBox2d box;
  if (view.frame) {
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner =
          view.frame->corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
      box.extend((R * corner).head<2>());
    }
  } else {
    for (Eigen::Index i = 0; i < nv; ++i) box.extend(P.row(i).head<2>().transpose());
  }

  Image out;
  out.width = view.width;
  out.height = view.height;
  out.rgb.resize(static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height) * 3);
  if (nv == 0 || F.rows() == 0) {
    for (std::size_t p = 0; p < out.rgb.size(); p += 3) {
      std::copy(bgBytes.begin(), bgBytes.end(), out.rgb.begin() + static_cast<std::ptrdiff_t>(p));
    }
    return out;
  }

  const double margin = kRenderMargin * std::min(W, H);
  const Eigen::Vector2d extent = box.sizes(), centre = box.center();
  const double availX = W - 2 * margin, availY = H - 2 * margin;
  double scale = std::numeric_limits<double>::infinity();
  if (extent.x() > 0) scale = std::min(scale, availX / extent.x());
  if (extent.y() > 0) scale = std::min(scale, availY / extent.y());
  if (!std::isfinite(scale)) scale = 1.0;  // a point: any scale draws it at the centre

  // Snapped screen positions (sub-sample units, y down) and depths.
  const std::size_t n = static_cast<std::size_t>(nv);
  std::vector<double> sx(n), sy(n);
  std::vector<float> sz(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    sx[i] = std::round((0.5 * W + scale * (P(r, 0) - centre.x())) * kSubUnits);
    sy[i] = std::round((0.5 * H - scale * (P(r, 1) - centre.y())) * kSubUnits);
    sz[i] = static_cast<float>(P(r, 2));
  }

  // --- visibility: z-buffer of triangle ids and barycentric weights
  SampleGrid grid;
  grid.w = W;
  grid.h = H;
  grid.s.assign(static_cast<std::size_t>(W) * static_cast<std::size_t>(H),
                Sample{-std::numeric_limits<float>::infinity(), -1, 0.0f, 0.0f});
  // swapped[t]: raster order is (F0, F2, F1). Front-facing triangles (counter-clockwise seen
  // from the viewer) are clockwise on the y-down screen and are the ones swapped.
  std::vector<std::uint8_t> swapped(static_cast<std::size_t>(F.rows()), 0);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const auto a = static_cast<std::size_t>(F(t, 0));
    auto b = static_cast<std::size_t>(F(t, 1)), c = static_cast<std::size_t>(F(t, 2));
    const double area = (sx[b] - sx[a]) * (sy[c] - sy[a]) - (sy[b] - sy[a]) * (sx[c] - sx[a]);
    if (area == 0) continue;
    if (area < 0) {
      std::swap(b, c);
      swapped[static_cast<std::size_t>(t)] = 1;
    }
    const bool exact = std::max({std::abs(sx[a]), std::abs(sx[b]), std::abs(sx[c]), std::abs(sy[a]),
                                 std::abs(sy[b]), std::abs(sy[c])}) < kExactLimit;
    const int tri = static_cast<int>(t);
    if (exact) {
      auto q = [](double v) { return static_cast<std::int64_t>(v); };
      rasterTriangle<std::int64_t>(grid, tri, q(sx[a]), q(sy[a]), q(sx[b]), q(sy[b]), q(sx[c]),
                                   q(sy[c]), sz[a], sz[b], sz[c]);
    } else {
      rasterTriangle<double>(grid, tri, sx[a], sy[a], sx[b], sy[b], sx[c], sy[c], sz[a], sz[b],
                             sz[c]);
    }
  }

  // --- area-weighted vertex normals in view space
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> N =
      vertexNormals(P, F).cast<float>();

  // --- shade the visible samples and box-filter them down
  const Eigen::Vector3f key = keyLight();
  const Eigen::Vector3f bg(toUnit(bgBytes[0]), toUnit(bgBytes[1]), toUnit(bgBytes[2]));
  const float invSamples = 1.0f / static_cast<float>(ss * ss);
  auto shade = [&](const Sample& s) -> Eigen::Vector3f {
    const auto t = static_cast<Eigen::Index>(s.tri);
    const bool front = swapped[static_cast<std::size_t>(s.tri)] != 0;
    const int i0 = F(t, 0), i1 = front ? F(t, 2) : F(t, 1), i2 = front ? F(t, 1) : F(t, 2);
    const float wa = 1.0f - s.wb - s.wc;
    Eigen::Vector3f nrm =
        wa * N.row(i0).transpose() + s.wb * N.row(i1).transpose() + s.wc * N.row(i2).transpose();
    if (!front) nrm = -nrm;       // seen from its back: the other side's normal
    nrm.z() = std::abs(nrm.z());  // and always towards the viewer
    const float len = nrm.norm();
    nrm = len > 0 ? Eigen::Vector3f(nrm / len) : Eigen::Vector3f::UnitZ();
    const float keyTerm = std::max(0.0f, (nrm.dot(key) + kKeyWrap) / (1.0f + kKeyWrap));
    const float light = std::min(1.0f, kAmbient + kHeadlight * nrm.z() + kKey * keyTerm);
    Eigen::Vector3f albedo = kClayColour;
    if (vertexColours != nullptr) {
      const auto& C = *vertexColours;
      albedo =
          wa * C.row(i0).transpose() + s.wb * C.row(i1).transpose() + s.wc * C.row(i2).transpose();
      albedo = albedo.cwiseMax(0.0f).cwiseMin(1.0f);
    }
    return albedo * std::sqrt(light);  // (albedo^2 * light)^(1/2): lit in gamma-2 linear light
  };

  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int covered = 0;
      for (int j = 0; j < ss; ++j) {
        const Sample* line = grid.s.data() + static_cast<std::ptrdiff_t>(y * ss + j) * W + x * ss;
        for (int i = 0; i < ss; ++i) {
          if (line[i].tri < 0) continue;
          sum += shade(line[i]);
          ++covered;
        }
      }
      std::uint8_t* px = out.rgb.data() + (static_cast<std::ptrdiff_t>(y) * view.width + x) * 3;
      if (covered == 0) {
        std::copy(bgBytes.begin(), bgBytes.end(), px);
        continue;
      }
      const Eigen::Vector3f mean = (sum + static_cast<float>(ss * ss - covered) * bg) * invSamples;
      for (int k = 0; k < 3; ++k) px[k] = toByte(mean[k]);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

Image contactSheet(const std::vector<Image>& tiles, int columns, int gap_px) {
  if (tiles.empty()) throw Error("contactSheet: no tiles");
  if (columns < 1) throw Error("contactSheet: columns " + std::to_string(columns) + " < 1");
  if (gap_px < 0) throw Error("contactSheet: gap_px " + std::to_string(gap_px) + " < 0");
  const int w = tiles[0].width, h = tiles[0].height;
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    const Image& t = tiles[k];
    if (t.width != w || t.height != h) {
      throw Error("contactSheet: tile " + std::to_string(k) + " is " + std::to_string(t.width) +
                  "x" + std::to_string(t.height) + " but tile 0 is " + std::to_string(w) + "x" +
                  std::to_string(h) + "; all tiles must have the same size");
    }
    if (w < 0 || h < 0 ||
        t.rgb.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3) {
      throw Error("contactSheet: tile " + std::to_string(k) + " has " +
                  std::to_string(t.rgb.size()) + " bytes, not " + std::to_string(w) + "x" +
                  std::to_string(h) + "x3");
    }
  }
  const int count = static_cast<int>(tiles.size());
  const int cols = std::min(columns, count), rows = (count + cols - 1) / cols;
  Image sheet;
  sheet.width = cols * w + (cols - 1) * gap_px;
  sheet.height = rows * h + (rows - 1) * gap_px;
  sheet.rgb.assign(
      static_cast<std::size_t>(sheet.width) * static_cast<std::size_t>(sheet.height) * 3, 200);
  const auto rowBytes = static_cast<std::size_t>(w) * 3;
  for (int k = 0; k < count; ++k) {
    const int x0 = (k % cols) * (w + gap_px), y0 = (k / cols) * (h + gap_px);
    const Image& t = tiles[static_cast<std::size_t>(k)];
    for (int y = 0; y < h; ++y) {
      std::copy_n(
          t.rgb.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(y) * rowBytes),
          rowBytes,
          sheet.rgb.begin() + (static_cast<std::ptrdiff_t>(y0 + y) * sheet.width + x0) * 3);
    }
  }
  return sheet;
}

// ---------------------------------------------------------------------------------------------
// PNG output

namespace {

void appendBytes(void* context, void* data, int size) {
  auto* bytes = static_cast<std::string*>(context);
  bytes->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
}

}  // namespace

void writePng(const std::string& path, const Image& image) {
  if (image.width < 1 || image.height < 1) {
    throw Error(path + ": not written: the image is " + std::to_string(image.width) + "x" +
                std::to_string(image.height));
  }
  const std::size_t expected =
      static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3;
  if (image.rgb.size() != expected) {
    throw Error(path + ": not written: the image has " + std::to_string(image.rgb.size()) +
                " bytes, not " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                "x3");
  }
  if (image.width > std::numeric_limits<int>::max() / 3) {
    throw Error(path + ": not written: the image is too wide for PNG encoding");
  }
  std::string bytes;
  if (stbi_write_png_to_func(appendBytes, &bytes, image.width, image.height, 3, image.rgb.data(),
                             image.width * 3) == 0) {
    throw Error(path + ": not written: PNG encoding failed");
  }
  writeFileAtomically(path, bytes);
}

// ---------------------------------------------------------------------------------------------
// Colour map

namespace {

constexpr int kMapNodes = 256;
constexpr double kMapLightness0 = 18.0, kMapLightness1 = 92.0;  // CIE L*
constexpr double kMapHue0 = 310.0, kMapHue1 = 100.0;            // CIELAB hue angle (degrees)

/// Linear-light sRGB of a CIELAB colour (D65 white).
Eigen::Vector3d labToLinearSrgb(double L, double a, double b) {
  auto finv = [](double t) {
    constexpr double d = 6.0 / 29.0;
    return t > d ? t * t * t : 3.0 * d * d * (t - 4.0 / 29.0);
  };
  const double fy = (L + 16.0) / 116.0;
  const Eigen::Vector3d xyz(0.95047 * finv(fy + a / 500.0), finv(fy),
                            1.08883 * finv(fy - b / 200.0));
  Eigen::Matrix3d m;
  m << 3.2404542, -1.5371385, -0.4985314,  //
      -0.9692660, 1.8760108, 0.0415560,    //
      0.0556434, -0.2040259, 1.0572252;
  return m * xyz;
}

double encodeSrgb(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

/// The map's nodes in linear light: L* linear in t, hue turning linearly from kMapHue0 (violet)
/// to kMapHue1 (yellow), chroma 45 + 40 t^3 - 20 sin(pi t) (moderate at the dark end, lowest in
/// the teal middle, strong at the yellow end) but at most 95 % of what the sRGB gamut allows at
/// that lightness and hue.
const std::vector<Eigen::Vector3d>& mapNodes() {
  static const std::vector<Eigen::Vector3d> nodes = [] {
    std::vector<Eigen::Vector3d> out;
    const double pi = std::acos(-1.0);
    for (int k = 0; k < kMapNodes; ++k) {
      const double t = k / double(kMapNodes - 1);
      const double L = kMapLightness0 + (kMapLightness1 - kMapLightness0) * t;
      const double h = (kMapHue0 + (kMapHue1 - kMapHue0) * t) * pi / 180.0;
      auto inside = [&](double C) {
        const Eigen::Vector3d rgb = labToLinearSrgb(L, C * std::cos(h), C * std::sin(h));
        return rgb.minCoeff() >= 0.0 && rgb.maxCoeff() <= 1.0;
      };
      double lo = 0.0, hi = 150.0;
      for (int it = 0; it < 40; ++it) {
        const double mid = 0.5 * (lo + hi);
        (inside(mid) ? lo : hi) = mid;
      }
      const double wanted = 45.0 + 40.0 * t * t * t - 20.0 * std::sin(pi * t);
      const double C = std::min(wanted, 0.95 * lo);
      out.push_back(
          labToLinearSrgb(L, C * std::cos(h), C * std::sin(h)).cwiseMax(0.0).cwiseMin(1.0));
    }
    return out;
  }();
  return nodes;
}

}  // namespace

VertexColours colourMap(const Eigen::VectorXd& values, double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi)) {
    throw Error("colourMap: the range [" + std::to_string(lo) + ", " + std::to_string(hi) +
                "] must be finite with lo < hi");
  }
  const std::vector<Eigen::Vector3d>& nodes = mapNodes();
  VertexColours out(values.size(), 3);
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    const double v = values[i];
    if (std::isnan(v)) {
      out.row(i).setConstant(0.5f);
      continue;
    }
    // Halves first, so that a range wider than the largest double does not overflow.
    const double t = v <= lo ? 0.0 : v >= hi ? 1.0 : (0.5 * v - 0.5 * lo) / (0.5 * hi - 0.5 * lo);
    const double u = std::clamp(t, 0.0, 1.0) * (kMapNodes - 1);
    const int k = std::min(static_cast<int>(u), kMapNodes - 2);
    const double f = u - k;
    const Eigen::Vector3d linear =
        (1.0 - f) * nodes[static_cast<std::size_t>(k)] + f * nodes[static_cast<std::size_t>(k) + 1];
    for (int c = 0; c < 3; ++c) out(i, c) = static_cast<float>(encodeSrgb(linear[c]));
  }
  return out;
}

}  // namespace panoman
