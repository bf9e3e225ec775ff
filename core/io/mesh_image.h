#pragma once
// A small software renderer for contact sheets and reports: orthographic, z-buffered, smooth
// shaded, antialiased, and PNG output. CPU only (core/ never includes GL); one thread.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// An 8-bit sRGB picture.
struct Image {
  int width = 0;                  ///< pixels per row
  int height = 0;                 ///< rows
  std::vector<std::uint8_t> rgb;  ///< width * height * 3 bytes: row-major, top row first, R G B
};

/// Per-vertex colours: #V by 3 display (sRGB-encoded) values in [0, 1], one row per vertex.
using VertexColours = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// Fraction of the smaller image side left free on every side when the mesh or frame is fitted.
inline constexpr double kRenderMargin = 0.05;

/// What renderMesh looks at and how large the picture is.
///
/// Camera: orthographic, looking along -z at the mesh, +y up on screen and +x to the right
/// (the template's convention: Y up, the character faces +z, so yaw = pitch = 0 is the front
/// view). The mesh is first rotated by yaw_rad about +y, then by pitch_rad about +x (right-hand
/// rule), then projected: p_view = Rx(pitch) * Ry(yaw) * p. So yaw = pi/2 turns the character's
/// right side (-x) towards the viewer with the face pointing to the right of the picture, yaw = pi
/// shows the back, and pitch > 0 tilts the top towards the viewer (a view from above).
///
/// Fitting: the x-y bounding rectangle (in view space) of the vertices, or of the 8 corners of
/// `frame` when it is set, is centred and scaled uniformly (aspect ratio kept) so that it fills
/// the picture but for kRenderMargin * min(width, height) pixels on every side. With a frame, the
/// scale depends only on the frame, the angles and the picture size, so a grid of samples
/// rendered with one frame shares one scale; parts of the mesh outside the frame are cut off at
/// the picture's edge.
struct RenderView {
  double yaw_rad = 0;    ///< rotation about +y (rad), applied first
  double pitch_rad = 0;  ///< rotation about +x (rad), applied second
  int width = 256;       ///< output pixels per row, >= 1
  int height = 256;      ///< output rows, >= 1
  /// Samples per pixel along each axis, >= 1, box-filtered down; width * supersample and
  /// height * supersample must not exceed 16384.
  int supersample = 2;
  Eigen::Vector3f background{1, 1, 1};  ///< sRGB in [0, 1] where no triangle covers a pixel
  /// Fit this box (world coordinates, m) instead of the mesh's own bounds, so a grid of samples
  /// shares one scale. Must not be empty.
  std::optional<Eigen::AlignedBox3d> frame;
};

/// The neutral clay tone (sRGB, [0, 1]) of meshes rendered without vertex colours.
inline const Eigen::Vector3f kClayColour{0.80f, 0.72f, 0.64f};

/// Render a triangle mesh.
///
/// Inputs:
///   V              #V by 3 positions (m); every coordinate finite
///   F              #F by 3 vertex indices in [0, #V); either orientation (shading is two-sided);
///                  degenerate triangles draw nothing
///   view           camera, picture size, background and fitting (see RenderView)
///   vertexColours  nullptr for the clay tone kClayColour, else #V by 3 sRGB colours in [0, 1]
///                  (finite; clamped), interpolated barycentrically across each triangle
/// Returns a view.width by view.height picture.
///
/// Rasterisation: every sample point (the centres of a supersample-times-finer grid) inside a
/// triangle is covered (top-left fill rule, vertices snapped to 1/256 sample, so a closed mesh
/// has neither gaps nor double hits along shared edges); the nearest triangle wins (z-buffer).
/// Shading: area-weighted vertex normals interpolated barycentrically; lights fixed to the
/// camera: a headlight along the view direction and a soft (wrapped) key light from the upper
/// left, plus a little ambient, applied in approximately linear light (gamma 2). Two-sided: a
/// triangle seen from its back uses the negated normal, and the normal is then turned to face
/// the viewer, so inverted triangles and inside-out meshes are lit, never black (a whole
/// inside-out mesh renders exactly like the same mesh with correct orientation). Each output
/// pixel is the mean of its supersample^2 samples; a pixel no sample of which is covered is
/// exactly the background colour.
/// Throws panoman::Error (message starting "renderMesh:") for a picture size or supersample out
/// of range, non-finite angles or positions, an index outside [0, #V), colours of the wrong
/// size or not finite, or an empty frame.
Image renderMesh(const Points& V, const Triangles& F, const RenderView& view,
                 const VertexColours* vertexColours = nullptr);

/// Lay tiles out in a grid, row by row (tile k at row k / columns, column k % columns).
///
/// Inputs:
///   tiles    one or more pictures, all of the same width and height (and rgb of that size)
///   columns  tiles per row, >= 1; with fewer tiles than columns the sheet is one row of them
///   gap_px   pixels between neighbouring tiles (>= 0); no border around the sheet
/// Returns a picture of c * w + (c - 1) * gap_px by r * h + (r - 1) * gap_px pixels, with
/// c = min(columns, #tiles) and r = ceil(#tiles / c). Gaps and the empty cells of the last row
/// are light grey (200, 200, 200).
/// Throws panoman::Error (message starting "contactSheet:") for no tiles, columns < 1,
/// gap_px < 0, a tile whose size differs from the first tile's, or rgb of the wrong length.
Image contactSheet(const std::vector<Image>& tiles, int columns, int gap_px = 4);

/// Write a picture as an 8-bit RGB PNG file.
///
/// Inputs:
///   path   the file to write (any name; the folder must exist)
///   image  width, height >= 1 and rgb of width * height * 3 bytes
/// Written atomically: the PNG is encoded in memory, written to a temporary file in the same
/// folder, flushed and renamed over `path`; on any failure the temporary is removed and an
/// existing file at `path` is left as it was.
/// Throws panoman::Error naming `path` if the picture is malformed or the file cannot be written.
void writePng(const std::string& path, const Image& image);

/// A sequential colour map for magnitudes (errors, weights), perceptually ordered like viridis
/// but our own construction: a path through CIELAB whose lightness L* rises linearly from 18
/// (dark violet) to 92 (yellow) while the hue turns through blue, teal and green, the chroma
/// kept inside the sRGB gamut. Luminance therefore increases strictly with the value, and
/// the map reads in grey scale too.
///
/// Inputs:
///   values  #N values (any units); NaN maps to mid grey (0.5, 0.5, 0.5)
///   lo, hi  the values mapped to the two ends (finite, lo < hi); values outside clamp to the
///           nearest end
/// Returns #N by 3 sRGB colours in [0, 1], ready for renderMesh's vertexColours.
/// Throws panoman::Error (message starting "colourMap:") unless lo and hi are finite and lo < hi.
VertexColours colourMap(const Eigen::VectorXd& values, double lo, double hi);

}  // namespace panoman
