#include "service/tools/plot_svg.h"

#include <cairo.h>
#include <dlfcn.h>
#include <librsvg/rsvg.h>

#include <type_traits>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

namespace rimodo::service::plot {

namespace {

struct Box {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  void AddX(double x) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
  }
  void AddY(double y) {
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  void Add(const Point& p) {
    AddX(p.x);
    AddY(p.y);
  }
  bool empty_x() const { return !(x0 <= x1); }
  bool empty_y() const { return !(y0 <= y1); }
};

// One panel's mapping from data to pixels.
struct Axes {
  double left, top, width, height;  // pixels
  double x0, x1, y0, y1;            // data
  double X(double x) const { return left + (x - x0) / (x1 - x0) * width; }
  double Y(double y) const { return top + (y1 - y) / (y1 - y0) * height; }
};

// A tick step of 1, 2 or 5 times a power of ten giving about `target` intervals over `range`.
double NiceStep(double range, int target) {
  const double raw = range / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

// Pads a degenerate or tight range to something plottable.
void Pad(double* lo, double* hi, double min_span, double fraction) {
  if (!(*hi - *lo >= min_span)) {
    const double mid = 0.5 * (*lo + *hi);
    *lo = mid - 0.5 * min_span;
    *hi = mid + 0.5 * min_span;
  }
  const double pad = fraction * (*hi - *lo);
  *lo -= pad;
  *hi += pad;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

// Data values in attributes: enough digits to read a drawn series back.
std::string Exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string TickLabel(double v, double step) {
  if (std::abs(v) < 1e-9 * step) v = 0.0;
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

void DrawAxes(std::ostringstream& o, const Axes& a, const std::string& xlabel, const std::string& ylabel) {
  o << "<rect x='" << Num(a.left) << "' y='" << Num(a.top) << "' width='" << Num(a.width) << "' height='"
    << Num(a.height) << "' fill='none' stroke='#444'/>\n";
  const double xs = NiceStep(a.x1 - a.x0, 10), ys = NiceStep(a.y1 - a.y0, a.height > 300 ? 8 : 5);
  o << "<g stroke='#ddd' stroke-width='1'>\n";
  for (double x = std::ceil(a.x0 / xs) * xs; x <= a.x1; x += xs) {
    o << "<line x1='" << Num(a.X(x)) << "' y1='" << Num(a.top) << "' x2='" << Num(a.X(x)) << "' y2='"
      << Num(a.top + a.height) << "'/>\n";
  }
  for (double y = std::ceil(a.y0 / ys) * ys; y <= a.y1; y += ys) {
    o << "<line x1='" << Num(a.left) << "' y1='" << Num(a.Y(y)) << "' x2='" << Num(a.left + a.width) << "' y2='"
      << Num(a.Y(y)) << "'/>\n";
  }
  o << "</g>\n<g fill='#222' font-size='11'>\n";
  for (double x = std::ceil(a.x0 / xs) * xs; x <= a.x1; x += xs) {
    o << "<text x='" << Num(a.X(x)) << "' y='" << Num(a.top + a.height + 14) << "' text-anchor='middle'>"
      << TickLabel(x, xs) << "</text>\n";
  }
  for (double y = std::ceil(a.y0 / ys) * ys; y <= a.y1; y += ys) {
    o << "<text x='" << Num(a.left - 5) << "' y='" << Num(a.Y(y) + 4) << "' text-anchor='end'>" << TickLabel(y, ys)
      << "</text>\n";
  }
  o << "</g>\n";
  o << "<text x='" << Num(a.left + 0.5 * a.width) << "' y='" << Num(a.top + a.height + 32)
    << "' text-anchor='middle'>" << XmlEscape(xlabel) << "</text>\n";
  o << "<text transform='translate(" << Num(a.left - 52) << "," << Num(a.top + 0.5 * a.height)
    << ") rotate(-90)' text-anchor='middle'>" << XmlEscape(ylabel) << "</text>\n";
}

void DrawLines(std::ostringstream& o, const Axes& a, const LineSeries& s, const std::string& panel, bool time_axis) {
  if (s.dots) {
    o << "<path class='" << panel << "' data-series='" << XmlEscape(s.id) << "' fill='none' stroke='" << s.colour
      << "' stroke-width='3' stroke-linecap='round' d='";
    for (const Line& l : s.lines) {
      for (const Point& p : l) o << "M" << Num(a.X(p.x)) << " " << Num(a.Y(p.y)) << "h0";
    }
    o << "'/>\n";
    return;
  }
  for (const Line& l : s.lines) {
    if (l.empty()) continue;
    o << "<polyline class='" << panel << "' data-series='" << XmlEscape(s.id) << "' fill='none' stroke='" << s.colour
      << "' stroke-width='" << s.width_px << "'";
    if (s.opacity < 1.0) o << " stroke-opacity='" << s.opacity << "'";
    if (!s.dash.empty()) o << " stroke-dasharray='" << s.dash << "'";
    o << " stroke-linejoin='round' points='";
    std::string last;
    bool first = true;
    auto put = [&](double x, double y, bool keep) {
      std::string xy = Num(a.X(x)) + "," + Num(a.Y(y));
      if (xy == last && !keep) return;  // the same pixel: standing still
      o << (first ? "" : " ") << xy;
      first = false;
      last = std::move(xy);
    };
    if (!time_axis || s.steps) {
      for (size_t i = 0; i < l.size(); ++i) {
        if (s.steps && i > 0) put(l[i].x, l[i - 1].y, false);
        put(l[i].x, l[i].y, i + 1 == l.size());
      }
    } else {
      // Against time: of the points falling in one pixel column, the first, the lowest, the
      // highest and the last, in their order, so that no spike is lost and a smooth line costs
      // about one point a column.
      for (size_t i = 0; i < l.size();) {
        const double column = std::floor(a.X(l[i].x));
        size_t j = i, lo = i, hi = i;
        while (j < l.size() && std::floor(a.X(l[j].x)) == column) {
          if (l[j].y < l[lo].y) lo = j;
          if (l[j].y > l[hi].y) hi = j;
          ++j;
        }
        size_t keep[4] = {i, std::min(lo, hi), std::max(lo, hi), j - 1};
        for (size_t k = 0; k < 4; ++k) {
          if (k > 0 && keep[k] == keep[k - 1]) continue;
          put(l[keep[k]].x, l[keep[k]].y, keep[k] + 1 == l.size());
        }
        i = j;
      }
    }
    o << "'/>\n";
  }
}

void DrawBand(std::ostringstream& o, const Axes& a, const Band& b, const std::string& panel) {
  for (const auto& stretch : b.stretches) {
    if (stretch.size() < 2) continue;
    o << "<polygon class='" << panel << "' data-series='" << XmlEscape(b.id) << "' data-sigma='" << b.sigma
      << "' fill='" << b.colour << "' fill-opacity='" << b.opacity << "' stroke='none' points='";
    // Of the points in one pixel column, the widest (and each stretch's ends).
    std::vector<BandPoint> kept;
    for (size_t i = 0; i < stretch.size(); ++i) {
      const bool same_column = !kept.empty() && i + 1 != stretch.size() && kept.size() > 1 &&
                               std::floor(a.X(stretch[i].x)) == std::floor(a.X(kept.back().x));
      if (!same_column) {
        kept.push_back(stretch[i]);
      } else if (stretch[i].hi - stretch[i].lo > kept.back().hi - kept.back().lo) {
        kept.back() = stretch[i];
      }
    }
    for (size_t i = 0; i < kept.size(); ++i) {
      o << (i ? " " : "") << Num(a.X(kept[i].x)) << "," << Num(a.Y(kept[i].hi));
    }
    for (size_t i = kept.size(); i-- > 0;) o << " " << Num(a.X(kept[i].x)) << "," << Num(a.Y(kept[i].lo));
    o << "'/>\n";
  }
}

void DrawShading(std::ostringstream& o, const Axes& a, const Shading& s, const std::string& panel) {
  for (const Span& span : s.spans) {
    const double x0 = std::max(a.X(span.x0), a.left), x1 = std::min(a.X(span.x1), a.left + a.width);
    if (!(x1 > x0)) continue;
    o << "<rect class='" << panel << "' data-series='" << XmlEscape(s.id) << "' x='" << Num(x0) << "' y='"
      << Num(a.top) << "' width='" << Num(std::max(x1 - x0, 0.5)) << "' height='" << Num(a.height) << "' fill='"
      << s.colour << "' stroke='none'/>\n";
  }
}

Box DataBox(const Panel& p) {
  Box b;
  for (const LineSeries& s : p.series) {
    for (const Line& l : s.lines) {
      for (const Point& q : l) b.Add(q);
    }
  }
  for (const Band& band : p.bands) {
    for (const auto& stretch : band.stretches) {
      for (const BandPoint& q : stretch) {
        b.AddX(q.x);
        b.AddY(q.lo);
        b.AddY(q.hi);
      }
    }
  }
  return b;
}

void DrawLegendSwatch(std::ostringstream& o, const LegendEntry& e, double x, double y) {
  switch (e.kind) {
    case LegendEntry::Kind::kDots:
      o << "<circle cx='" << Num(x + 12) << "' cy='" << Num(y - 4) << "' r='2.5' fill='" << e.colour << "'/>\n";
      break;
    case LegendEntry::Kind::kBox:
      o << "<rect x='" << Num(x) << "' y='" << Num(y - 10) << "' width='24' height='12' fill='" << e.colour
        << "' fill-opacity='0.35'/>\n";
      break;
    case LegendEntry::Kind::kLine:
    case LegendEntry::Kind::kDashed:
      o << "<line x1='" << Num(x) << "' y1='" << Num(y - 4) << "' x2='" << Num(x + 24) << "' y2='" << Num(y - 4)
        << "' stroke='" << e.colour << "' stroke-width='2'"
        << (e.kind == LegendEntry::Kind::kDashed ? " stroke-dasharray='5,3'" : "") << "/>\n";
      break;
  }
}

constexpr double kSwatchPx = 24, kSwatchGapPx = 6, kItemGapPx = 18, kRowPx = 18;

}  // namespace

bool Panel::empty() const {
  const Box b = DataBox(*this);
  return b.empty_x() || b.empty_y();
}

double TextWidthPx(std::string_view text, double font_px) {
  double em = 0.0;
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if ((c & 0xC0) == 0x80) continue;  // a UTF-8 continuation byte: one character
    if (c >= 0x80) em += 0.9;            // the lead byte of a non-ASCII character (±, σ, ·)
    else if (std::string_view("MWmw%").find(static_cast<char>(c)) != std::string_view::npos) em += 1.0;
    else if (std::string_view("=+<>#~&@").find(static_cast<char>(c)) != std::string_view::npos) em += 0.85;
    else if (c >= 'A' && c <= 'Z') em += 0.8;
    else if (std::string_view(" .,:;'|!ijlI").find(static_cast<char>(c)) != std::string_view::npos) em += 0.34;
    else em += 0.65;  // lower case, digits, the rest
  }
  return em * font_px;
}

std::vector<LegendBox> LayoutLegend(const std::vector<LegendEntry>& legend, double width_px, double top_px) {
  std::vector<LegendBox> boxes;
  const double x_min = kLeftMarginPx, x_max = width_px - kRightMarginPx;
  double x = x_min, y = top_px;
  for (const LegendEntry& e : legend) {
    const double w = std::min(kSwatchPx + kSwatchGapPx + TextWidthPx(e.text), x_max - x_min);
    if (x > x_min && x + w > x_max) {  // a new row
      x = x_min;
      y += kRowPx;
    }
    boxes.push_back({x, y, w, kRowPx});
    x += w + kItemGapPx;
  }
  return boxes;
}

std::string XmlEscape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '\'': out += "&apos;"; break;
      case '"': out += "&quot;"; break;
      default:
        // Control characters are not allowed in XML 1.0 text.
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
    }
  }
  return out;
}

std::string RenderSvg(const Figure& figure) {
  const double W = figure.width_px, L = kLeftMarginPx, plot_w = W - kLeftMarginPx - kRightMarginPx;
  const std::vector<LegendBox> legend = LayoutLegend(figure.legend, W, 70);
  double top = (legend.empty() ? 60 : legend.back().y + legend.back().height) + 40;

  // The time panels share their x range, so that one instant is one column of pixels in each.
  Box time;
  for (const Panel& p : figure.panels) {
    if (p.equal_scales || p.empty()) continue;
    const Box b = DataBox(p);
    time.AddX(b.x0);
    time.AddX(b.x1);
  }
  std::ostringstream body;
  for (const Panel& p : figure.panels) {
    if (p.empty()) continue;
    const Box b = DataBox(p);
    Axes a{L, top, plot_w, p.height_px, 0, 0, 0, 0};
    if (p.equal_scales) {
      double x0 = b.x0, x1 = b.x1, y0 = b.y0, y1 = b.y1;
      Pad(&x0, &x1, 2.0, 0.04);
      Pad(&y0, &y1, 2.0, 0.04);
      const double m_per_px = std::max((x1 - x0) / plot_w, (y1 - y0) / p.height_px);
      const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
      a.x0 = cx - 0.5 * plot_w * m_per_px;
      a.x1 = cx + 0.5 * plot_w * m_per_px;
      a.y0 = cy - 0.5 * p.height_px * m_per_px;
      a.y1 = cy + 0.5 * p.height_px * m_per_px;
    } else {
      a.x0 = time.x0;
      a.x1 = time.x1;
      Pad(&a.x0, &a.x1, 1.0, 0.0);
      a.y0 = p.include_zero ? std::min(b.y0, 0.0) : b.y0;
      a.y1 = p.include_zero ? std::max(b.y1, 0.0) : b.y1;
      Pad(&a.y0, &a.y1, 1e-3, 0.06);
      if (p.y_limit > 0.0) {
        a.y0 = -p.y_limit;
        a.y1 = p.y_limit;
      }
    }
    body << "<g id='" << XmlEscape(p.id) << "-panel' data-left='" << Exact(a.left) << "' data-top='" << Exact(a.top)
         << "' data-width='" << Exact(a.width) << "' data-height='" << Exact(a.height) << "' data-x0='" << Exact(a.x0)
         << "' data-x1='" << Exact(a.x1) << "' data-y0='" << Exact(a.y0) << "' data-y1='" << Exact(a.y1) << "'>\n";
    body << "<text x='" << Num(L) << "' y='" << Num(top - 8) << "' font-weight='bold'>" << XmlEscape(p.title)
         << "</text>\n";
    DrawAxes(body, a, p.x_label, p.y_label);
    body << "<svg x='" << Num(a.left) << "' y='" << Num(a.top) << "' width='" << Num(a.width) << "' height='"
         << Num(a.height) << "' viewBox='" << Num(a.left) << " " << Num(a.top) << " " << Num(a.width) << " "
         << Num(a.height) << "' overflow='hidden'>\n";
    for (const Shading& s : p.shadings) DrawShading(body, a, s, p.id);
    for (const Band& band : p.bands) DrawBand(body, a, band, p.id);
    for (const LineSeries& s : p.series) DrawLines(body, a, s, p.id, !p.equal_scales);
    body << "</svg>\n</g>\n";
    top += p.height_px + 70;
  }
  const double H = top - 20;

  std::ostringstream o;
  o << "<?xml version='1.0' encoding='UTF-8'?>\n";
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << " "
    << H << "' font-family='sans-serif' font-size='" << kFontPx << "'>\n";
  o << "<rect width='100%' height='100%' fill='white'/>\n";
  o << "<text id='title' x='" << L << "' y='26' font-size='16' font-weight='bold'>" << XmlEscape(figure.title)
    << "</text>\n";
  o << "<text x='" << L << "' y='46' fill='#444'>" << XmlEscape(figure.subtitle) << "</text>\n";
  o << "<g id='legend'>\n";
  for (size_t i = 0; i < legend.size(); ++i) {
    const LegendEntry& e = figure.legend[i];
    const LegendBox& box = legend[i];
    const double baseline = box.y + 13;
    o << "<g class='legend-item' data-series='" << XmlEscape(e.id) << "' data-x='" << Exact(box.x) << "' data-y='"
      << Exact(box.y) << "' data-width='" << Exact(box.width) << "' data-height='" << Exact(box.height) << "'>\n";
    DrawLegendSwatch(o, e, box.x, baseline);
    o << "<text class='legend' data-series='" << XmlEscape(e.id) << "' x='" << Num(box.x + kSwatchPx + kSwatchGapPx)
      << "' y='" << Num(baseline) << "'>" << XmlEscape(e.text) << "</text>\n</g>\n";
  }
  o << "</g>\n" << body.str() << "</svg>\n";
  return o.str();
}

namespace {

// librsvg (and the cairo and GLib it brings) is opened when a PNG is asked for, not linked: its
// 50 libraries made every start of `rimodo` slower (0.45 s in user-mode Linux, where
// vcan_daemon_under_load_and_faults then saw half a second less output), and most runs draw none.
struct Rsvg {
  decltype(&rsvg_handle_new_from_data) new_from_data = nullptr;
  decltype(&rsvg_handle_get_intrinsic_size_in_pixels) intrinsic_size = nullptr;
  decltype(&rsvg_handle_render_document) render_document = nullptr;
  decltype(&g_object_unref) object_unref = nullptr;
  decltype(&g_error_free) error_free = nullptr;
  decltype(&cairo_image_surface_create) image_surface_create = nullptr;
  decltype(&cairo_create) create = nullptr;
  decltype(&cairo_destroy) destroy = nullptr;
  decltype(&cairo_surface_write_to_png) write_to_png = nullptr;
  decltype(&cairo_surface_destroy) surface_destroy = nullptr;
  decltype(&cairo_status_to_string) status_to_string = nullptr;
};

Expected<const Rsvg*> LoadRsvg() {
  static const Expected<Rsvg> loaded = []() -> Expected<Rsvg> {
    void* lib = ::dlopen("librsvg-2.so.2", RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) {
      return MakeError("plot: PNG output needs librsvg (Debian: librsvg2-2): " + std::string(::dlerror()));
    }
    Rsvg r;
    bool ok = true;
    auto get = [&](auto& fn, const char* name) {
      fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(::dlsym(lib, name));
      ok &= fn != nullptr;
    };
    get(r.new_from_data, "rsvg_handle_new_from_data");
    get(r.intrinsic_size, "rsvg_handle_get_intrinsic_size_in_pixels");
    get(r.render_document, "rsvg_handle_render_document");
    get(r.object_unref, "g_object_unref");
    get(r.error_free, "g_error_free");
    get(r.image_surface_create, "cairo_image_surface_create");
    get(r.create, "cairo_create");
    get(r.destroy, "cairo_destroy");
    get(r.write_to_png, "cairo_surface_write_to_png");
    get(r.surface_destroy, "cairo_surface_destroy");
    get(r.status_to_string, "cairo_status_to_string");
    if (!ok) return MakeError("plot: librsvg-2.so.2 lacks a function PNG output needs (librsvg 2.52 or newer)");
    return r;  // the library stays loaded for the process
  }();
  if (!loaded) return MakeError(loaded.kind(), loaded.error());
  return &*loaded;
}

}  // namespace

Status WritePng(const std::string& svg, const std::filesystem::path& png) {
  auto rsvg = LoadRsvg();
  if (!rsvg) return MakeError(rsvg.kind(), rsvg.error());
  const Rsvg& r = **rsvg;
  GError* error = nullptr;
  RsvgHandle* handle =
      r.new_from_data(reinterpret_cast<const guint8*>(svg.data()), static_cast<gsize>(svg.size()), &error);
  if (handle == nullptr) {
    std::string why = error ? error->message : "unknown error";
    if (error) r.error_free(error);
    return MakeError("plot: librsvg cannot read the SVG: " + why);
  }
  gdouble w = 0, h = 0;
  if (!r.intrinsic_size(handle, &w, &h) || !(w > 0 && h > 0)) {
    r.object_unref(handle);
    return MakeError("plot: the SVG has no size in pixels");
  }
  const int width = static_cast<int>(std::ceil(w)), height = static_cast<int>(std::ceil(h));
  cairo_surface_t* surface = r.image_surface_create(CAIRO_FORMAT_ARGB32, width, height);
  cairo_t* cr = r.create(surface);
  const RsvgRectangle viewport{0.0, 0.0, static_cast<double>(width), static_cast<double>(height)};
  const gboolean rendered = r.render_document(handle, cr, &viewport, &error);
  std::string why;
  if (!rendered) {
    why = error ? error->message : "unknown error";
    if (error) r.error_free(error);
  }
  r.destroy(cr);
  cairo_status_t written = CAIRO_STATUS_SUCCESS;
  if (rendered) written = r.write_to_png(surface, png.c_str());
  r.surface_destroy(surface);
  r.object_unref(handle);
  if (!rendered) return MakeError("plot: librsvg cannot render the SVG: " + why);
  if (written != CAIRO_STATUS_SUCCESS) {
    return MakeError("cannot write " + png.string() + ": " + r.status_to_string(written));
  }
  return Status::Ok();
}

}  // namespace rimodo::service::plot
