#include "core/io/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "tests/support/files.h"

namespace {

using panoman::Image;
using panoman::linePlot;
using panoman::PlotSeries;
using panoman::plotSeriesColour;
using panoman::PlotSpec;
using panoman::Rgb8;
using panoman::testfiles::expectError;

/// Pixels exactly of colour c.
int countColour(const Image& im, const Rgb8& c) {
  int n = 0;
  for (std::size_t p = 0; p + 2 < im.rgb.size(); p += 3)
    n += im.rgb[p] == c[0] && im.rgb[p + 1] == c[1] && im.rgb[p + 2] == c[2];
  return n;
}

PlotSpec twoSeries() {
  PlotSpec s;
  s.width = 640;
  s.height = 360;
  s.title = "error against components";
  s.xLabel = "components";
  s.yLabel = "mean error (mm)";
  s.series = {PlotSeries{"body", {50, 100, 150, 200}, {9.5, 6.1, 4.8, 4.4}},
              PlotSeries{"hand", {50, 100, 150, 200}, {3.0, 2.2, 2.0, 1.9}}};
  return s;
}

}  // namespace

TEST(Plot, ImageHasTheAskedSizeAndAWhiteBackground) {
  const Image im = linePlot(twoSeries());
  EXPECT_EQ(im.width, 640);
  EXPECT_EQ(im.height, 360);
  ASSERT_EQ(im.rgb.size(), 640u * 360u * 3u);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(im.rgb[k], 255) << "top-left corner is white";
  EXPECT_GT(countColour(im, {255, 255, 255}), 640 * 360 / 2);
}

TEST(Plot, EverySeriesIsDrawnInItsOwnColour) {
  const Image im = linePlot(twoSeries());
  const Rgb8 a = plotSeriesColour(0), b = plotSeriesColour(1);
  EXPECT_NE(a, b);
  // Polylines spanning most of the plot width plus markers and a legend sample: hundreds of
  // pixels exactly in each colour.
  EXPECT_GT(countColour(im, a), 300);
  EXPECT_GT(countColour(im, b), 300);
  EXPECT_EQ(countColour(im, plotSeriesColour(2)), 0) << "no third series";
}

TEST(Plot, TextIsDrawn) {
  PlotSpec bare = twoSeries();
  bare.title = bare.xLabel = bare.yLabel = "";
  for (auto& s : bare.series) s.name.clear();
  const Rgb8 ink{20, 20, 20};
  EXPECT_GT(countColour(linePlot(twoSeries()), ink), countColour(linePlot(bare), ink) + 200);
}

TEST(Plot, PaletteColoursAreDistinctAndRepeatAfterEight) {
  std::set<Rgb8> seen;
  for (int k = 0; k < 8; ++k) seen.insert(plotSeriesColour(k));
  EXPECT_EQ(seen.size(), 8u);
  EXPECT_EQ(plotSeriesColour(8), plotSeriesColour(0));
  EXPECT_EQ(seen.count({255, 255, 255}), 0u);
}

TEST(Plot, FlatAndSinglePointSeriesDraw) {
  PlotSpec s;
  s.series = {PlotSeries{"", {3}, {7}}};
  s.yFromZero = false;
  const Image one = linePlot(s);
  EXPECT_GT(countColour(one, plotSeriesColour(0)), 10) << "the marker";
  s.series = {PlotSeries{"flat", {1, 2, 3}, {0, 0, 0}}};
  EXPECT_GT(countColour(linePlot(s), plotSeriesColour(0)), 100);
}

TEST(Plot, LargeAndTinyValuesDraw) {
  for (double scale : {1e8, 1e-8}) {
    PlotSpec s = twoSeries();
    for (auto& series : s.series)
      for (double& y : series.y) y *= scale;
    const Image im = linePlot(s);
    EXPECT_GT(countColour(im, plotSeriesColour(0)), 300) << scale;
  }
}

TEST(Plot, RejectsNonFiniteValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  PlotSpec s = twoSeries();
  s.series[1].y[2] = nan;
  expectError([&] { linePlot(s); }, {"linePlot", "series 1", "'hand'", "point 2", "not finite"});
  s = twoSeries();
  s.series[0].x[0] = inf;
  expectError([&] { linePlot(s); }, {"linePlot", "series 0", "not finite"});
}

TEST(Plot, RejectsBadShapesAndSizes) {
  PlotSpec s = twoSeries();
  s.series.clear();
  expectError([&] { linePlot(s); }, {"linePlot", "no series"});
  s = twoSeries();
  s.series[0].y.pop_back();
  expectError([&] { linePlot(s); }, {"linePlot", "series 0", "4 x and 3 y"});
  s = twoSeries();
  s.series[1].x.clear();
  s.series[1].y.clear();
  expectError([&] { linePlot(s); }, {"linePlot", "series 1", "at least 1"});
  s = twoSeries();
  s.width = 10;
  expectError([&] { linePlot(s); }, {"linePlot", "10 x 360"});
  s = twoSeries();
  s.height = 100000;
  expectError([&] { linePlot(s); }, {"linePlot", "outside"});
}
