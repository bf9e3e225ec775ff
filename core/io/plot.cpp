#include "core/io/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/base/error.h"

// stb_easy_font is header-only with static functions: nothing to link, nothing that can clash.
#include <stb_easy_font.h>

namespace panoman {
namespace {

const Rgb8 kWhite{255, 255, 255};
const Rgb8 kInk{20, 20, 20};      // titles and tick labels
const Rgb8 kFrame{70, 70, 70};    // axes frame and ticks
const Rgb8 kGrid{228, 228, 228};  // grid lines behind the data
const Rgb8 kLegendEdge{170, 170, 170};

constexpr double kLineHalfWidth_px = 1.25;
constexpr double kMarkerRadius_px = 3.5;
/// stb_easy_font's cap height in font units (one unit = `scale` pixels).
constexpr int kCapHeight = 7;

struct Canvas {
  Image im;

  void set(int x, int y, const Rgb8& c) {
    if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
    const std::size_t p = (static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) +
                           static_cast<std::size_t>(x)) *
                          3;
    for (int k = 0; k < 3; ++k)
      im.rgb[p + static_cast<std::size_t>(k)] = c[static_cast<std::size_t>(k)];
  }

  /// Mixes `c` into the pixel with weight `coverage` in [0, 1].
  void blend(int x, int y, const Rgb8& c, double coverage) {
    if (x < 0 || y < 0 || x >= im.width || y >= im.height || coverage <= 0) return;
    if (coverage >= 1) return set(x, y, c);
    const std::size_t p = (static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) +
                           static_cast<std::size_t>(x)) *
                          3;
    for (std::size_t k = 0; k < 3; ++k) {
      const double v = (1 - coverage) * im.rgb[p + k] + coverage * c[k];
      im.rgb[p + k] = static_cast<std::uint8_t>(std::lround(v));
    }
  }

  /// Pixels [x0, x1) by [y0, y1).
  void fill(int x0, int y0, int x1, int y1, const Rgb8& c) {
    for (int y = std::max(0, y0); y < std::min(im.height, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(im.width, x1); ++x) set(x, y, c);
  }

  /// A round-capped segment of half-width hw (px) between points in pixel coordinates (pixel
  /// (i, j) covers [i, i + 1) by [j, j + 1)), antialiased by distance to the segment.
  void segment(double ax, double ay, double bx, double by, double hw, const Rgb8& c) {
    const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const int x0 = static_cast<int>(std::floor(std::min(ax, bx) - hw - 1));
    const int x1 = static_cast<int>(std::ceil(std::max(ax, bx) + hw + 1));
    const int y0 = static_cast<int>(std::floor(std::min(ay, by) - hw - 1));
    const int y1 = static_cast<int>(std::ceil(std::max(ay, by) + hw + 1));
    for (int y = std::max(0, y0); y <= std::min(im.height - 1, y1); ++y)
      for (int x = std::max(0, x0); x <= std::min(im.width - 1, x1); ++x) {
        const double px = x + 0.5 - ax, py = y + 0.5 - ay;
        const double t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
        const double d = std::hypot(px - t * dx, py - t * dy);
        blend(x, y, c, std::clamp(hw + 0.5 - d, 0.0, 1.0));
      }
  }
};

/// Printable ASCII only (stb_easy_font indexes its tables by c - 32).
std::string printable(const std::string& s) {
  std::string out = s;
  for (char& c : out)
    if (c < 32 || c > 126) c = '?';
  return out;
}

int textWidth(const std::string& s, int scale) {
  std::string t = printable(s);
  return scale * stb_easy_font_width(t.data());
}

enum class Align { Start, Centre, End };

/// Draws one line of text scaled by `scale` px per font unit. Horizontal text: (x, y) is the
/// anchor on the cap line's vertical middle, `align` placing the text's start, centre or end
/// there. Upward text (the y-axis title) turns the same layout by 90 degrees anticlockwise.
void drawText(Canvas& cv, const std::string& s, double x, double y, int scale, Align align,
              const Rgb8& colour, bool upward = false) {
  if (s.empty()) return;
  std::string t = printable(s);
  // 64 bytes a quad; the busiest glyphs take up to 14 quads, and a full buffer truncates.
  std::vector<char> quads(t.size() * 16 * 64 + 64);
  const int n =
      stb_easy_font_print(0, 0, t.data(), nullptr, quads.data(), static_cast<int>(quads.size()));
  const double w = scale * stb_easy_font_width(t.data());
  const double along = align == Align::Start ? 0 : align == Align::Centre ? -w / 2 : -w;
  const double across = -0.5 * scale * kCapHeight;
  for (int q = 0; q < n; ++q) {
    // Four vertices of 16 bytes (x, y, z as float, then colour); the quad is axis-aligned.
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    for (int k = 0; k < 4; ++k) {
      float uv[2];
      std::memcpy(uv, quads.data() + (4 * q + k) * 16, sizeof uv);
      u0 = std::min(u0, static_cast<double>(uv[0]));
      u1 = std::max(u1, static_cast<double>(uv[0]));
      v0 = std::min(v0, static_cast<double>(uv[1]));
      v1 = std::max(v1, static_cast<double>(uv[1]));
    }
    const double a0 = along + scale * u0, a1 = along + scale * u1;    // along the text
    const double b0 = across + scale * v0, b1 = across + scale * v1;  // down the glyphs
    if (upward)
      cv.fill(static_cast<int>(std::lround(x + b0)), static_cast<int>(std::lround(y - a1)),
              static_cast<int>(std::lround(x + b1)), static_cast<int>(std::lround(y - a0)), colour);
    else
      cv.fill(static_cast<int>(std::lround(x + a0)), static_cast<int>(std::lround(y + b0)),
              static_cast<int>(std::lround(x + a1)), static_cast<int>(std::lround(y + b1)), colour);
  }
}

/// Tick positions of an axis: [lo, hi] widened to multiples of a 1-2-5 step.
struct Ticks {
  double lo = 0, hi = 1, step = 1;
  int decimals = 0;
};

Ticks niceTicks(double lo, double hi) {
  if (!(hi > lo)) {
    lo -= 1;
    hi += 1;
  }
  const double raw = (hi - lo) / 5;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  Ticks t;
  t.step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
  t.lo = std::floor(lo / t.step + 1e-9) * t.step;
  t.hi = std::ceil(hi / t.step - 1e-9) * t.step;
  t.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(t.step) + 1e-9)));
  return t;
}

std::string tickLabel(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v + 0.0);  // + 0.0: no "-0"
  const std::string s = buf;
  return s.find_first_not_of("-0.") == std::string::npos ? std::string(1, '0') : s;
}

std::vector<double> tickValues(const Ticks& t) {
  std::vector<double> v;
  const int n = static_cast<int>(std::lround((t.hi - t.lo) / t.step));
  for (int i = 0; i <= n; ++i) v.push_back(t.lo + i * t.step);
  return v;
}

void checkSpec(const PlotSpec& s) {
  if (s.width < 200 || s.width > 8192 || s.height < 150 || s.height > 8192)
    throw Error("linePlot: picture size " + std::to_string(s.width) + " x " +
                std::to_string(s.height) + " is outside [200, 8192] x [150, 8192]");
  if (s.series.empty()) throw Error("linePlot: no series to draw");
  for (std::size_t k = 0; k < s.series.size(); ++k) {
    const PlotSeries& p = s.series[k];
    const std::string what =
        "linePlot: series " + std::to_string(k) + (p.name.empty() ? "" : " ('" + p.name + "')");
    if (p.x.empty() || p.x.size() != p.y.size())
      throw Error(what + " has " + std::to_string(p.x.size()) + " x and " +
                  std::to_string(p.y.size()) + " y values; give the same number, at least 1");
    for (std::size_t i = 0; i < p.x.size(); ++i)
      if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i]))
        throw Error(what + ": point " + std::to_string(i) + " is not finite");
  }
}

}  // namespace

Rgb8 plotSeriesColour(int index) {
  static constexpr Rgb8 kPalette[8] = {{31, 119, 180},  {214, 39, 40},  {44, 160, 44},
                                       {148, 103, 189}, {255, 127, 14}, {23, 190, 207},
                                       {140, 86, 75},   {227, 119, 194}};
  return kPalette[static_cast<std::size_t>(std::max(0, index) % 8)];
}

Image linePlot(const PlotSpec& spec) {
  checkSpec(spec);
  Canvas cv;
  cv.im.width = spec.width;
  cv.im.height = spec.height;
  cv.im.rgb.assign(static_cast<std::size_t>(spec.width) * static_cast<std::size_t>(spec.height) * 3,
                   255);

  double xmin = spec.series[0].x[0], xmax = xmin, ymin = spec.series[0].y[0], ymax = ymin;
  for (const PlotSeries& s : spec.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i]);
      ymax = std::max(ymax, s.y[i]);
    }
  if (spec.yFromZero) {
    ymin = std::min(ymin, 0.0);
    ymax = std::max(ymax, 0.0);
  }
  const Ticks tx = niceTicks(xmin, xmax), ty = niceTicks(ymin, ymax);
  const std::vector<double> xs = tickValues(tx), ys = tickValues(ty);

  // Layout (px): text scales grow with the picture; the plot area is what the margins leave.
  const int scale = std::max(1, std::min(spec.width, spec.height * 8 / 5) / 400);
  int titleScale = scale + 1;  // shrunk until the title fits
  while (titleScale > 1 && textWidth(spec.title, titleScale) > spec.width - 12 * scale)
    --titleScale;
  const int pad = 6 * scale, tickLen = 4 * scale, capPx = kCapHeight * scale;
  int yLabelWidth = 0;
  for (double v : ys)
    yLabelWidth = std::max(yLabelWidth, textWidth(tickLabel(v, ty.decimals), scale));
  const int left = pad + (spec.yLabel.empty() ? 0 : capPx + 2 * pad) + yLabelWidth + tickLen + pad;
  const int top = pad + (spec.title.empty() ? pad : kCapHeight * titleScale + 2 * pad);
  const int bottom =
      spec.height - (tickLen + pad + capPx + pad + (spec.xLabel.empty() ? 0 : capPx + pad) + pad);
  const int right = spec.width - pad - textWidth(tickLabel(tx.hi, tx.decimals), scale) / 2;
  if (right - left < 40 || bottom - top < 40)
    throw Error("linePlot: picture " + std::to_string(spec.width) + " x " +
                std::to_string(spec.height) + " leaves no room for the plot; make it larger");

  auto px = [&](double x) { return left + (x - tx.lo) / (tx.hi - tx.lo) * (right - left); };
  auto py = [&](double y) { return bottom - (y - ty.lo) / (ty.hi - ty.lo) * (bottom - top); };

  // Grid, frame, ticks and tick labels.
  for (double v : xs) {
    const int x = static_cast<int>(std::lround(px(v)));
    cv.fill(x, top, x + 1, bottom, kGrid);
    cv.fill(x, bottom, x + 1, bottom + tickLen, kFrame);
    drawText(cv, tickLabel(v, tx.decimals), x, bottom + tickLen + pad + capPx / 2.0, scale,
             Align::Centre, kInk);
  }
  for (double v : ys) {
    const int y = static_cast<int>(std::lround(py(v)));
    cv.fill(left, y, right, y + 1, kGrid);
    cv.fill(left - tickLen, y, left, y + 1, kFrame);
    drawText(cv, tickLabel(v, ty.decimals), left - tickLen - pad, y + 0.5, scale, Align::End, kInk);
  }
  cv.fill(left, top, right + 1, top + 1, kFrame);
  cv.fill(left, bottom, right + 1, bottom + 1, kFrame);
  cv.fill(left, top, left + 1, bottom + 1, kFrame);
  cv.fill(right, top, right + 1, bottom + 1, kFrame);

  // Titles.
  drawText(cv, spec.title, (left + right) / 2.0, pad + kCapHeight * titleScale / 2.0, titleScale,
           Align::Centre, kInk);
  drawText(cv, spec.xLabel, (left + right) / 2.0, spec.height - pad - capPx / 2.0, scale,
           Align::Centre, kInk);
  drawText(cv, spec.yLabel, pad, (top + bottom) / 2.0, scale, Align::Centre, kInk, true);

  // Series: polylines, then markers on top.
  for (std::size_t k = 0; k < spec.series.size(); ++k) {
    const PlotSeries& s = spec.series[k];
    const Rgb8 c = plotSeriesColour(static_cast<int>(k));
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const std::size_t j = i + 1 < s.x.size() ? i + 1 : i;
      cv.segment(px(s.x[i]), py(s.y[i]), px(s.x[j]), py(s.y[j]), kLineHalfWidth_px * scale, c);
      cv.segment(px(s.x[i]), py(s.y[i]), px(s.x[i]), py(s.y[i]), kMarkerRadius_px * scale, c);
    }
  }

  // Legend in the top-right corner of the plot area.
  int named = 0, nameWidth = 0;
  for (const PlotSeries& s : spec.series)
    if (!s.name.empty()) {
      ++named;
      nameWidth = std::max(nameWidth, textWidth(s.name, scale));
    }
  if (named > 0) {
    const int sample = 24 * scale, row = capPx + pad;
    const int w = pad + sample + pad + nameWidth + pad, h = named * row + pad;
    const int x0 = right - pad - w, y0 = top + pad;
    cv.fill(x0, y0, x0 + w, y0 + h, kLegendEdge);
    cv.fill(x0 + 1, y0 + 1, x0 + w - 1, y0 + h - 1, kWhite);
    int r = 0;
    for (std::size_t k = 0; k < spec.series.size(); ++k) {
      if (spec.series[k].name.empty()) continue;
      const Rgb8 c = plotSeriesColour(static_cast<int>(k));
      const double cy = y0 + pad + r * row + capPx / 2.0;
      cv.segment(x0 + pad, cy, x0 + pad + sample, cy, kLineHalfWidth_px * scale, c);
      cv.segment(x0 + pad + sample / 2.0, cy, x0 + pad + sample / 2.0, cy, kMarkerRadius_px * scale,
                 c);
      drawText(cv, spec.series[k].name, x0 + 2 * pad + sample, cy, scale, Align::Start, kInk);
      ++r;
    }
  }
  return std::move(cv.im);
}

}  // namespace panoman
