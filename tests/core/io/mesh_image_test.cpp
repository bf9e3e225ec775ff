#include "core/io/mesh_image.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "tests/support/files.h"
#include "tests/support/test_meshes.h"

// The test decodes PNGs with its own static copy of stb_image (Debian's libstb-dev headers).
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>

namespace {

using panoman::testfiles::expectError;
using panoman::testfiles::readFile;
using panoman::testfiles::writeFile;

namespace fs = std::filesystem;
using panoman::contactSheet;
using panoman::Error;
using panoman::Image;
using panoman::Points;
using panoman::renderMesh;
using panoman::RenderView;
using panoman::Triangles;
using panoman::TriMesh;
using panoman::VertexColours;
using panoman::writePng;

fs::path scratch() {
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "mesh_image" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

struct Rgb {
  int r, g, b;
};

Rgb pixel(const Image& im, int x, int y) {
  const std::size_t p = (static_cast<std::size_t>(y) * im.width + x) * 3;
  return {im.rgb[p], im.rgb[p + 1], im.rgb[p + 2]};
}

TriMesh translatedScaled(const TriMesh& m, double s, const Eigen::Vector3d& t) {
  TriMesh out = m;
  for (Eigen::Index i = 0; i < out.V.rows(); ++i) {
    out.V.row(i) = (s * m.V.row(i).transpose() + t).transpose();
  }
  return out;
}

/// Two meshes in one: b's vertices follow a's.
TriMesh joined(const TriMesh& a, const TriMesh& b) {
  TriMesh out;
  out.V.resize(a.V.rows() + b.V.rows(), 3);
  out.V << a.V, b.V;
  out.F.resize(a.F.rows() + b.F.rows(), 3);
  out.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return out;
}

VertexColours constantColours(Eigen::Index n, float r, float g, float b) {
  VertexColours c(n, 3);
  c.col(0).setConstant(r);
  c.col(1).setConstant(g);
  c.col(2).setConstant(b);
  return c;
}

RenderView unitFrameView(int size = 256) {
  RenderView v;
  v.width = v.height = size;
  v.frame = Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1));
  return v;
}

/// Pixel radius of a unit sphere fitted through unitFrameView.
double unitRadiusPx(int size) { return 0.5 * (size - 2 * panoman::kRenderMargin * size); }

// ---------------------------------------------------------------------------------------------

TEST(MeshImage, SphereCoversItsDiscAndNothingElse) {
  const TriMesh s = panoman::testmesh::icosphere(4);
  const RenderView view = unitFrameView(256);
  // Black albedo: each pixel's darkness is its covered fraction.
  const VertexColours black = constantColours(s.V.rows(), 0, 0, 0);
  const Image im = renderMesh(s.V, s.F, view, &black);
  ASSERT_EQ(im.width, 256);
  ASSERT_EQ(im.height, 256);
  ASSERT_EQ(im.rgb.size(), 256u * 256u * 3u);
  const double r = unitRadiusPx(256), c = 128.0;
  double area = 0;
  int outsideChanged = 0;
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) {
      const Rgb p = pixel(im, x, y);
      area += (255.0 - p.r) / 255.0;
      const double d = std::hypot(x + 0.5 - c, y + 0.5 - c);
      if (d > r + 1.0 && (p.r != 255 || p.g != 255 || p.b != 255)) ++outsideChanged;
      if (d < r - 1.5) {
        EXPECT_EQ(p.r, 0) << x << "," << y;
      }
    }
  }
  const double expected = M_PI * r * r;
  EXPECT_NEAR(area / expected, 1.0, 0.02) << area << " vs " << expected;
  EXPECT_EQ(outsideChanged, 0);
}

TEST(MeshImage, FitsTheMeshWithAMarginKeepingAspect) {
  // A 4 x 1 x 1 box-like ellipsoid fills the width but for the margin, keeping its aspect.
  const TriMesh s = panoman::testmesh::limb(3, 2.0);  // x in [-2, 2], y and z in [-1, 1]
  RenderView view;
  view.width = 200;
  view.height = 100;
  view.supersample = 1;
  const Image im = renderMesh(s.V, s.F, view);
  int minX = 1000, maxX = -1, minY = 1000, maxY = -1;
  for (int y = 0; y < im.height; ++y) {
    for (int x = 0; x < im.width; ++x) {
      const Rgb p = pixel(im, x, y);
      if (p.r == 255 && p.g == 255 && p.b == 255) continue;
      minX = std::min(minX, x), maxX = std::max(maxX, x);
      minY = std::min(minY, y), maxY = std::max(maxY, y);
    }
  }
  // Margin 5 px; available 190 x 90 for a 4 x 2 extent: scale 45 px/m (height-bound), so the
  // width is 180 px centred and the height 90 px.
  EXPECT_NEAR(maxX - minX + 1, 180, 2);
  EXPECT_NEAR(maxY - minY + 1, 90, 2);
  EXPECT_NEAR(0.5 * (minX + maxX + 1), 100, 1);
  EXPECT_NEAR(0.5 * (minY + maxY + 1), 50, 1);
}

TEST(MeshImage, NearerSphereHidesFartherOne) {
  const TriMesh big = panoman::testmesh::icosphere(3);
  const TriMesh small = translatedScaled(big, 0.2, Eigen::Vector3d(0, 0, 0));
  const RenderView view = unitFrameView(128);
  for (const double z : {1.5, -1.5}) {
    const TriMesh m = joined(big, translatedScaled(small, 1.0, Eigen::Vector3d(0, 0, z)));
    VertexColours c(m.V.rows(), 3);
    c.topRows(big.V.rows()) = constantColours(big.V.rows(), 1, 0, 0);         // big: red
    c.bottomRows(small.V.rows()) = constantColours(small.V.rows(), 0, 1, 0);  // small: green
    const Image im = renderMesh(m.V, m.F, view, &c);
    const Rgb centre = pixel(im, 64, 64);
    if (z > 0) {
      EXPECT_GT(centre.g, 100) << "small sphere in front must be visible";
      EXPECT_EQ(centre.r, 0);
    } else {
      EXPECT_GT(centre.r, 100) << "small sphere behind must be hidden";
      EXPECT_EQ(centre.g, 0);
    }
  }
}

TEST(MeshImage, YawPiShowsTheBack) {
  // An asymmetric, coloured blob: colours follow position, so the front (z > 0) is reddish and
  // the back bluish, with a left-right gradient in green.
  const TriMesh sphere = panoman::testmesh::icosphere(4);
  TriMesh m = sphere;
  m.V = panoman::testmesh::smoothNoise(m.V, 0.15, 7);
  VertexColours c(m.V.rows(), 3);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d p = sphere.V.row(i).transpose();
    c.row(i) << static_cast<float>(0.5 + 0.45 * p.z()), static_cast<float>(0.5 + 0.45 * p.x()),
        static_cast<float>(0.5 - 0.45 * p.z());
  }
  // The same blob mirrored in z (triangles flipped to stay outward): its front is m's back.
  TriMesh mirrored = m;
  mirrored.V.col(2) *= -1;
  mirrored.F.col(1).swap(mirrored.F.col(2));

  RenderView back = unitFrameView(128);
  back.frame = Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1.5), Eigen::Vector3d::Constant(1.5));
  back.yaw_rad = M_PI;
  RenderView front = back;
  front.yaw_rad = 0;
  const Image a = renderMesh(m.V, m.F, back, &c);
  const Image b = renderMesh(mirrored.V, mirrored.F, front, &c);
  const Image f = renderMesh(m.V, m.F, front, &c);
  // Yaw pi = mirroring in z and in x: a is b mirrored left-right. Lighting is not mirrored, so
  // compare chromaticity (lighting scales all channels alike) on well-covered pixels.
  int compared = 0, comparedFront = 0, bluer = 0, redderFront = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      const Rgb pa = pixel(a, x, y), pb = pixel(b, 127 - x, y), pf = pixel(f, x, y);
      const bool bgA = pa.r == 255 && pa.g == 255 && pa.b == 255;
      const bool bgB = pb.r == 255 && pb.g == 255 && pb.b == 255;
      EXPECT_EQ(bgA, bgB) << x << "," << y;
      const int sa = pa.r + pa.g + pa.b, sb = pb.r + pb.g + pb.b;
      if (bgA || bgB || sa < 150 || sb < 150) continue;
      // Skip silhouette pixels, which mix in background.
      bool interior = true;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const Rgb q = pixel(a, std::clamp(x + dx, 0, 127), std::clamp(y + dy, 0, 127));
          if (q.r == 255 && q.g == 255 && q.b == 255) interior = false;
        }
      }
      if (!interior) continue;
      ++compared;
      EXPECT_NEAR(double(pa.r) / sa, double(pb.r) / sb, 0.03) << x << "," << y;
      EXPECT_NEAR(double(pa.g) / sa, double(pb.g) / sb, 0.03) << x << "," << y;
      if (pa.b > pa.r) ++bluer;
      // The front view's own silhouette differs from the back view's (the blob is not
      // symmetric), and near it the surface turns to z ~ 0, where red ~ blue: count the front
      // view's pixels three or more pixels inside its own silhouette.
      bool deepInFront = true;
      for (int dy = -3; dy <= 3 && deepInFront; ++dy) {
        for (int dx = -3; dx <= 3; ++dx) {
          const Rgb q = pixel(f, std::clamp(x + dx, 0, 127), std::clamp(y + dy, 0, 127));
          if (q.r == 255 && q.g == 255 && q.b == 255) deepInFront = false;
        }
      }
      if (!deepInFront) continue;
      ++comparedFront;
      if (pf.r > pf.b) ++redderFront;
    }
  }
  EXPECT_GT(compared, 3000);
  EXPECT_GT(comparedFront, compared / 2);
  EXPECT_GT(bluer, compared * 9 / 10) << "the back is the bluish side";
  EXPECT_GT(redderFront, comparedFront * 9 / 10) << "the front view shows the reddish side";
}

TEST(MeshImage, InsideOutMeshRendersTheSame) {
  const TriMesh s = panoman::testmesh::icosphere(3);
  TriMesh flipped = s;
  flipped.F.col(1).swap(flipped.F.col(2));
  RenderView view = unitFrameView(96);
  view.yaw_rad = 0.4;
  view.pitch_rad = 0.3;
  const Image a = renderMesh(s.V, s.F, view), b = renderMesh(flipped.V, flipped.F, view);
  EXPECT_EQ(a.rgb, b.rgb);
}

TEST(MeshImage, InvertedTrianglesAreLitNotBlack) {
  // A sphere with a band of triangles flipped: where they are seen the picture is still lit.
  TriMesh s = panoman::testmesh::icosphere(3);
  for (Eigen::Index t = 0; t < s.F.rows(); ++t) {
    const Eigen::Vector3d centre =
        (s.V.row(s.F(t, 0)) + s.V.row(s.F(t, 1)) + s.V.row(s.F(t, 2))).transpose() / 3.0;
    if (std::abs(centre.y()) < 0.3) std::swap(s.F(t, 1), s.F(t, 2));
  }
  const Image im = renderMesh(s.V, s.F, unitFrameView(128));
  for (int x = 20; x < 108; ++x) {
    const Rgb p = pixel(im, x, 64);
    EXPECT_GT(p.r + p.g + p.b, 3 * 60) << x;
  }
}

TEST(MeshImage, ShadingFollowsTheLights) {
  // The headlight makes the middle of a sphere brighter than its rim; the key light from the
  // upper left makes that side brighter than the lower right.
  const TriMesh s = panoman::testmesh::icosphere(4);
  const Image im = renderMesh(s.V, s.F, unitFrameView(128));
  auto lum = [&](int x, int y) {
    const Rgb p = pixel(im, x, y);
    return p.r + p.g + p.b;
  };
  EXPECT_GT(lum(64, 64), lum(64 + 55, 64) + 60);
  EXPECT_GT(lum(40, 40), lum(88, 88) + 60);
  // Clay, not grey: red above green above blue.
  const Rgb mid = pixel(im, 64, 64);
  EXPECT_GT(mid.r, mid.g);
  EXPECT_GT(mid.g, mid.b);
}

TEST(MeshImage, BackgroundAndEmptyMeshes) {
  RenderView view;
  view.width = 7;
  view.height = 5;
  view.background = Eigen::Vector3f(0.2f, 0.4f, 0.6f);
  const Image im = renderMesh(Points(0, 3), Triangles(0, 3), view);
  ASSERT_EQ(im.rgb.size(), 7u * 5u * 3u);
  for (std::size_t p = 0; p < im.rgb.size(); p += 3) {
    EXPECT_EQ(im.rgb[p], 51);
    EXPECT_EQ(im.rgb[p + 1], 102);
    EXPECT_EQ(im.rgb[p + 2], 153);
  }
  // A degenerate (zero-area) triangle draws nothing.
  Points V(3, 3);
  V << 0, 0, 0, 1, 1, 1, 2, 2, 2;
  Triangles F(1, 3);
  F << 0, 1, 2;
  EXPECT_EQ(renderMesh(V, F, view).rgb, im.rgb);
}

TEST(MeshImage, SharedEdgesLeaveNoGaps) {
  // A disc made of many thin triangles fanned around a point near its centre, one sample per
  // pixel: every pixel of its interior is covered.
  const int n = 97;
  Points V(n + 1, 3);
  Triangles F(n, 3);
  V.row(0) << 0.01, 0.003, 0;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    V.row(k + 1) << std::cos(a), std::sin(a), 0;
    F.row(k) << 0, k + 1, (k + 1) % n + 1;
  }
  RenderView view = unitFrameView(64);
  view.supersample = 1;
  const VertexColours black = constantColours(V.rows(), 0, 0, 0);
  const Image im = renderMesh(V, F, view, &black);
  for (int y = 16; y < 48; ++y) {
    for (int x = 16; x < 48; ++x) EXPECT_EQ(pixel(im, x, y).r, 0) << x << "," << y;
  }
}

TEST(MeshImage, FarOffscreenTrianglesStillDraw) {
  // One huge triangle whose corners lie far outside the picture covers all of it: 1e4 m stays
  // within the exact 64-bit edge functions, 1e6 m (about 7e9 sub-sample units) takes the
  // double-precision path.
  for (const double reach : {1e4, 1e6}) {
    Points V(3, 3);
    V << -reach, -reach, 0, reach, -reach, 0, 0, reach, 0;
    Triangles F(1, 3);
    F << 0, 1, 2;
    const RenderView view = unitFrameView(32);
    const VertexColours black = constantColours(3, 0, 0, 0);
    const Image im = renderMesh(V, F, view, &black);
    for (std::size_t p = 0; p < im.rgb.size(); ++p) EXPECT_EQ(im.rgb[p], 0) << reach << " " << p;
  }
}

TEST(MeshImage, RejectsBadInput) {
  const TriMesh s = panoman::testmesh::icosphere(1);
  RenderView view;
  view.width = 0;
  expectError([&] { renderMesh(s.V, s.F, view); }, {"renderMesh:", "0x256"});
  view = RenderView();
  view.supersample = 0;
  expectError([&] { renderMesh(s.V, s.F, view); }, {"renderMesh:", "supersample 0"});
  view = RenderView();
  Triangles F = s.F;
  F(3, 1) = static_cast<int>(s.V.rows());
  expectError([&] { renderMesh(s.V, F, view); }, {"renderMesh:", "triangle 3", "outside"});
  Points V = s.V;
  V(2, 1) = std::nan("");
  expectError([&] { renderMesh(V, s.F, view); }, {"renderMesh:", "vertex 2"});
  const VertexColours few = constantColours(3, 0, 0, 0);
  expectError([&] { renderMesh(s.V, s.F, view, &few); }, {"renderMesh:", "3 vertex colours"});
  view.frame = Eigen::AlignedBox3d();
  expectError([&] { renderMesh(s.V, s.F, view); }, {"renderMesh:", "frame"});
}

// ---------------------------------------------------------------------------------------------

Image solidTile(int w, int h, std::uint8_t v) {
  Image t;
  t.width = w;
  t.height = h;
  t.rgb.assign(static_cast<std::size_t>(w) * h * 3, v);
  return t;
}

TEST(MeshImage, ContactSheetLayout) {
  std::vector<Image> tiles;
  for (int k = 0; k < 5; ++k) tiles.push_back(solidTile(10, 6, static_cast<std::uint8_t>(k)));
  const Image sheet = contactSheet(tiles, 3, 4);
  EXPECT_EQ(sheet.width, 3 * 10 + 2 * 4);
  EXPECT_EQ(sheet.height, 2 * 6 + 1 * 4);
  ASSERT_EQ(sheet.rgb.size(), static_cast<std::size_t>(sheet.width) * sheet.height * 3);
  EXPECT_EQ(pixel(sheet, 0, 0).r, 0);
  EXPECT_EQ(pixel(sheet, 14 + 9, 5).g, 1);  // tile 1: x 14..23
  EXPECT_EQ(pixel(sheet, 28, 0).b, 2);      // tile 2: x 28..37
  EXPECT_EQ(pixel(sheet, 0, 10).r, 3);      // tile 3: second row, y 10..15
  EXPECT_EQ(pixel(sheet, 14, 15).r, 4);     // tile 4
  EXPECT_EQ(pixel(sheet, 11, 0).r, 200);    // gap
  EXPECT_EQ(pixel(sheet, 30, 12).r, 200);   // empty cell
  // Fewer tiles than columns: one row of them; no gap: tiles touch.
  const Image row = contactSheet({tiles[0], tiles[1]}, 8, 0);
  EXPECT_EQ(row.width, 20);
  EXPECT_EQ(row.height, 6);
  EXPECT_EQ(pixel(row, 10, 0).r, 1);
}

TEST(MeshImage, ContactSheetRejectsUnequalTiles) {
  expectError(
      [] {
        contactSheet({solidTile(4, 4, 0), solidTile(4, 5, 0)}, 2);
      },
      {"contactSheet:", "tile 1", "4x5", "4x4"});
  expectError([] { contactSheet({}, 2); }, {"contactSheet:", "no tiles"});
  expectError([] { contactSheet({solidTile(4, 4, 0)}, 0); }, {"contactSheet:", "columns"});
  Image broken = solidTile(4, 4, 0);
  broken.rgb.pop_back();
  expectError([&] { contactSheet({solidTile(4, 4, 0), broken}, 2); }, {"contactSheet:", "tile 1"});
}

// ---------------------------------------------------------------------------------------------

TEST(MeshImage, PngDecodesToTheSamePixels) {
  const fs::path dir = scratch();
  const TriMesh s = panoman::testmesh::icosphere(3);
  RenderView view;
  view.width = 61;  // odd sizes: rows are not padded
  view.height = 47;
  view.yaw_rad = 0.7;
  const Image im = renderMesh(s.V, s.F, view);
  const std::string path = (dir / "sphere.png").string();
  writePng(path, im);
  int w = 0, h = 0, comp = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &comp, 3);
  ASSERT_NE(data, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, 61);
  EXPECT_EQ(h, 47);
  EXPECT_EQ(comp, 3);
  const std::vector<std::uint8_t> decoded(data, data + static_cast<std::size_t>(w) * h * 3);
  stbi_image_free(data);
  EXPECT_EQ(decoded, im.rgb);
  // Rewriting replaces the file and leaves no temporary behind.
  writePng(path, solidTile(3, 2, 9));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  data = stbi_load(path.c_str(), &w, &h, &comp, 3);
  ASSERT_NE(data, nullptr);
  EXPECT_EQ(w, 3);
  EXPECT_EQ(data[0], 9);
  stbi_image_free(data);
}

TEST(MeshImage, UnwritablePathRejectedOldFileKept) {
  const fs::path dir = scratch();
  const Image im = solidTile(4, 4, 128);
  // A missing folder.
  const std::string missing = (dir / "no such folder" / "x.png").string();
  expectError([&] { writePng(missing, im); }, {missing, "not written"});
  // A target that cannot be replaced (a non-empty folder, which stops root too).
  const fs::path occupied = dir / "occupied.png";
  fs::create_directories(occupied / "child");
  expectError([&] { writePng(occupied.string(), im); },
              {occupied.string(), "cannot replace", "unchanged"});
  EXPECT_TRUE(fs::is_directory(occupied / "child"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  // A read-only folder holding an old file (root ignores folder permissions).
  const fs::path locked = dir / "locked";
  fs::create_directories(locked);
  writeFile(locked / "old.png", "old bytes");
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  if (::geteuid() != 0) {
    const std::string target = (locked / "old.png").string();
    expectError([&] { writePng(target, im); }, {target, "not written"});
    EXPECT_EQ(readFile(locked / "old.png"), "old bytes");
    EXPECT_EQ(std::distance(fs::directory_iterator(locked), fs::directory_iterator()), 1);
  }
  fs::permissions(locked, fs::perms::owner_all);
  // A malformed picture is rejected before anything is written.
  Image broken = im;
  broken.rgb.resize(5);
  const std::string target = (locked / "old.png").string();
  expectError([&] { writePng(target, broken); }, {target, "not written", "5 bytes"});
  EXPECT_EQ(readFile(locked / "old.png"), "old bytes");
}

// ---------------------------------------------------------------------------------------------

double luminance(const VertexColours& c, Eigen::Index i) {
  auto lin = [](double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); };
  return 0.2126 * lin(c(i, 0)) + 0.7152 * lin(c(i, 1)) + 0.0722 * lin(c(i, 2));
}

TEST(MeshImage, ColourMapIsMonotoneInLuminanceAndClamps) {
  const int n = 2001;
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = -3.0 + 7.0 * i / (n - 1);  // range [-3, 4] over lo..hi
  const VertexColours c = panoman::colourMap(v, -3.0, 4.0);
  ASSERT_EQ(c.rows(), n);
  for (int i = 1; i < n; ++i) {
    EXPECT_GT(luminance(c, i), luminance(c, i - 1)) << i;
  }
  EXPECT_GE(c.minCoeff(), 0.0f);
  EXPECT_LE(c.maxCoeff(), 1.0f);
  // Dark violet at the bottom, yellow at the top.
  EXPECT_LT(luminance(c, 0), 0.05);
  EXPECT_GT(c(0, 2), c(0, 1));
  EXPECT_GT(c(0, 0), c(0, 1));
  EXPECT_GT(luminance(c, n - 1), 0.75);
  EXPECT_GT(c(n - 1, 0), c(n - 1, 2));
  EXPECT_GT(c(n - 1, 1), c(n - 1, 2));
  // Out-of-range values clamp to the ends; NaN is grey.
  Eigen::VectorXd e(5);
  e << -1e300, -3.0, 4.0, 1e300, std::nan("");
  const VertexColours ce = panoman::colourMap(e, -3.0, 4.0);
  EXPECT_EQ(ce.row(0), c.row(0));
  EXPECT_EQ(ce.row(1), c.row(0));
  EXPECT_EQ(ce.row(2), c.row(n - 1));
  EXPECT_EQ(ce.row(3), c.row(n - 1));
  EXPECT_EQ(ce.row(4), Eigen::RowVector3f::Constant(0.5f));
  Eigen::VectorXd inf(2);
  inf << -HUGE_VAL, HUGE_VAL;
  const VertexColours ci = panoman::colourMap(inf, -3.0, 4.0);
  EXPECT_EQ(ci.row(0), c.row(0));
  EXPECT_EQ(ci.row(1), c.row(n - 1));
  expectError([&] { panoman::colourMap(v, 1.0, 1.0); }, {"colourMap:", "lo < hi"});
  expectError([&] { panoman::colourMap(v, 0.0, HUGE_VAL); }, {"colourMap:"});
}

// ---------------------------------------------------------------------------------------------

TEST(MeshImage, TemplateFrontAndSideViews) {
  const TriMesh t = panoman::loadTemplate();
  RenderView front;
  RenderView side;
  side.yaw_rad = M_PI / 2;
  // Warm up, then time a few renders (single thread); the figure goes to the test log.
  Image im = renderMesh(t.V, t.F, front);
  std::vector<double> ms;
  for (int k = 0; k < 7; ++k) {
    const auto start = std::chrono::steady_clock::now();
    im = renderMesh(t.V, t.F, front);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("renderMesh: template 256x256, supersample 2: median %.2f ms\n", ms[ms.size() / 2]);
  RecordProperty("render_template_ms", std::to_string(ms[ms.size() / 2]));

  const Image sideIm = renderMesh(t.V, t.F, side);
  const fs::path dir = scratch();
  writePng((dir / "template_front.png").string(), im);
  writePng((dir / "template_side.png").string(), sideIm);
  writePng((dir / "template_sheet.png").string(), contactSheet({im, sideIm}, 2));

  // The figure is lit (no black inside), upright and fills the height but for the margin; seen
  // from the front its arms spread, from the side it is narrow.
  for (const Image* p : {static_cast<const Image*>(&im), static_cast<const Image*>(&sideIm)}) {
    int covered = 0, dark = 0, minY = 1000, maxY = -1, minX = 1000, maxX = -1;
    double sum = 0;
    for (int y = 0; y < p->height; ++y) {
      for (int x = 0; x < p->width; ++x) {
        const Rgb q = pixel(*p, x, y);
        if (q.r == 255 && q.g == 255 && q.b == 255) continue;
        ++covered;
        sum += q.r + q.g + q.b;
        if (q.r + q.g + q.b < 3 * 40) ++dark;
        minX = std::min(minX, x), maxX = std::max(maxX, x);
        minY = std::min(minY, y), maxY = std::max(maxY, y);
      }
    }
    EXPECT_GT(covered, 3000);
    EXPECT_EQ(dark, 0);
    EXPECT_GT(sum / covered / 3, 110);
    if (p == &im) {
      EXPECT_GT(maxY - minY, 1.2 * (maxX - minX));
    } else {
      EXPECT_GT(maxY - minY, 3 * (maxX - minX));
    }
    EXPECT_NEAR(maxY - minY + 1, 256 * (1 - 2 * panoman::kRenderMargin), 2);
  }
}

}  // namespace
