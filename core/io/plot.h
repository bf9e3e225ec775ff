#pragma once
// A small line chart rasterised on the CPU for reports (the component curves of Fig. 7): white
// background, framed axes with ticks at "nice" numbers and their labels, axis titles, a chart
// title, and one polyline with round markers per series in a colour of its own, named in a
// legend. Text is stb_easy_font's segment font, scaled by whole pixels. One thread.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/io/mesh_image.h"

namespace panoman {

/// 8-bit sRGB colour.
using Rgb8 = std::array<std::uint8_t, 3>;

/// Colour of the series with this index (0-based, any value >= 0): eight distinct, saturated
/// colours readable on white, repeating after the eighth.
Rgb8 plotSeriesColour(int index);

struct PlotSeries {
  std::string name;       ///< legend entry; a chart whose series are all unnamed has no legend
  std::vector<double> x;  ///< #P abscissae, finite, in any order (drawn in the order given)
  std::vector<double> y;  ///< #P ordinates, finite
};

struct PlotSpec {
  int width = 800;                    ///< pixels, in [200, 8192]
  int height = 500;                   ///< pixels, in [150, 8192]
  std::string title, xLabel, yLabel;  ///< printable ASCII; empty: not drawn
  /// One or more series, each with at least one point; series k is drawn in plotSeriesColour(k).
  std::vector<PlotSeries> series;
  /// Extend the y range to include 0 (errors, residuals: the distance from zero is the point).
  bool yFromZero = true;
};

/// Rasterises `spec` into a spec.width by spec.height picture.
///
/// The axes span the data's range widened to tick multiples (1, 2 or 5 times a power of ten,
/// about five intervals per axis); a range of zero width is widened by one unit about its value.
/// Lines are 2.5 px wide and antialiased; their centre pixels and the markers' cores are exactly
/// the series colour. Labels and titles are black or dark grey; the y-axis title reads upwards.
/// Throws panoman::Error (message starting "linePlot:") for a size out of range, no series, a
/// series with no points or with x and y of different lengths, or a non-finite value.
Image linePlot(const PlotSpec& spec);

}  // namespace panoman
