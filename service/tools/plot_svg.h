// rimodo plot's drawing: a figure of stacked panels (lines, step lines, dots, std bands, shaded
// time spans) with a legend wrapped into rows that fit the width, as one SVG; and the same SVG
// rendered to PNG with librsvg. Knows nothing of CAN or rimodo: plot.cc fills the figure.
//
// Each panel is a <g id='PANEL-panel'> carrying its data-to-pixel mapping (data-left, data-top,
// data-width, data-height in pixels, data-x0..data-y1 in data units), so a test can read a
// drawn series back in data units. Each drawn element carries class (the panel's id) and
// data-series (the series' id).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "common/expected.h"

namespace rimodo::service::plot {

struct Point {
  double x = 0.0, y = 0.0;
};
using Line = std::vector<Point>;  // one unbroken stretch

struct LineSeries {
  std::string id{};      // data-series
  std::string colour{};  // "#rrggbb"
  std::vector<Line> lines{};
  double width_px = 1.2;
  double opacity = 1.0;
  std::string dash{};  // stroke-dasharray, "" solid
  bool dots = false;  // each point a dot, no line (GNSS fixes)
  bool steps = false;  // a step line: each value held until the next point (the speedometer)
};

// A band about a centre: at each x, [y - half_width, y + half_width].
struct BandPoint {
  double x = 0.0, lo = 0.0, hi = 0.0;
};
struct Band {
  std::string id{};  // data-series
  std::string colour{};
  double opacity = 0.2;
  double sigma = 1.0;  // data-sigma: how many stds the half-width is
  std::vector<std::vector<BandPoint>> stretches{};
};

// A shaded x span (e.g. while RIMODO_SPEED had VALID=0).
struct Span {
  double x0 = 0.0, x1 = 0.0;
};
struct Shading {
  std::string id{};  // data-series
  std::string colour = "#f4c7c3";
  std::vector<Span> spans{};
};

struct Panel {
  std::string id{};     // "path", "speed", "speed-error", "position-error", "signal-1", ...
  std::string title{};  // "(a) path"
  std::string x_label{}, y_label{};
  double height_px = 240;
  bool equal_scales = false;  // the path: metres on both axes, the same scale
  bool include_zero = false;  // the y range includes 0
  // > 0: the y range is [-y_limit, y_limit] (what lies beyond is clipped), e.g. the speed error's,
  // so that a start-up transient does not flatten the mm/s the panel is for
  double y_limit = 0.0;
  std::vector<Shading> shadings{};  // drawn first
  std::vector<Band> bands{};        // then the bands
  std::vector<LineSeries> series{};  // then the lines, in order
  bool empty() const;
};

struct LegendEntry {
  std::string id{};  // data-series
  std::string text{};
  std::string colour{};
  enum class Kind { kLine, kDashed, kDots, kBox } kind = Kind::kLine;
};

struct Figure {
  std::string title{}, subtitle{};
  double width_px = 1180;
  std::vector<LegendEntry> legend{};
  std::vector<Panel> panels{};  // drawn top to bottom; empty panels are left out
};

// Layout constants the tests check against.
inline constexpr double kLeftMarginPx = 80, kRightMarginPx = 30, kFontPx = 12;
// An estimate of a text's width in the SVG's sans-serif at font_px, per character class, no
// narrower than DejaVu Sans draws it (the widest common sans-serif, librsvg's usual choice on
// Debian: lower case and digits up to 0.64 em, capitals up to 0.79, W 0.99), so that a legend laid
// out with it is never cut off (narrower fonts leave some space).
double TextWidthPx(std::string_view text, double font_px = kFontPx);

// The legend's items laid out in rows within [kLeftMarginPx, width_px - kRightMarginPx].
struct LegendBox {
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;  // the item's box: swatch and text
};
std::vector<LegendBox> LayoutLegend(const std::vector<LegendEntry>& legend, double width_px, double top_px);

std::string XmlEscape(std::string_view s);

// The figure as one SVG document.
std::string RenderSvg(const Figure& figure);

// Renders an SVG document to a PNG file of its own width and height (librsvg and cairo).
Status WritePng(const std::string& svg, const std::filesystem::path& png);

}  // namespace rimodo::service::plot
