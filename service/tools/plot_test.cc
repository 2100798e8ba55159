// rimodo plot on a tiny simulated drive replayed through the pipeline, and on bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <utility>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "service/node/builtin_dbc.h"
#include "service/tools/plot_svg.h"
#include "service/tools/tool_commands.h"
#include "service/node/pipeline.h"
#include "sim/recording.h"

namespace rimodo::service {
namespace {

using ::testing::HasSubstr;

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Not HasSubstr: a failure would print the whole SVG.
::testing::AssertionResult Has(const std::string& svg, const std::string& what) {
  if (svg.find(what) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "the SVG (" << svg.size() << " bytes) has no \"" << what << "\"";
}

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}


// A number attribute of the first element that has `where` in it.
double Attr(const std::string& svg, const std::string& where, const std::string& name) {
  const size_t at = svg.find(where);
  if (at == std::string::npos) return NAN;
  const size_t end = svg.find('>', at);
  const size_t a = svg.find(" " + name + "='", at);
  if (a == std::string::npos || a > end) return NAN;
  return std::strtod(svg.c_str() + a + name.size() + 3, nullptr);
}

// A panel's part of the SVG, and its mapping from pixels back to data units.
struct PanelView {
  std::string text;
  double left = 0, top = 0, width = 0, height = 0, x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  double X(double px) const { return x0 + (px - left) / width * (x1 - x0); }
  double Y(double py) const { return y1 - (py - top) / height * (y1 - y0); }
  double PixelX() const { return (x1 - x0) / width; }   // one pixel in data units
  double PixelY() const { return (y1 - y0) / height; }
};
PanelView FindPanel(const std::string& svg, const std::string& id) {
  PanelView v;
  const std::string head = "<g id='" + id + "-panel'";
  const size_t at = svg.find(head);
  if (at == std::string::npos) return v;
  const size_t end = svg.find("</svg>\n</g>\n", at);
  v.text = svg.substr(at, end - at);
  v.left = Attr(v.text, head, "data-left");
  v.top = Attr(v.text, head, "data-top");
  v.width = Attr(v.text, head, "data-width");
  v.height = Attr(v.text, head, "data-height");
  v.x0 = Attr(v.text, head, "data-x0");
  v.x1 = Attr(v.text, head, "data-x1");
  v.y0 = Attr(v.text, head, "data-y0");
  v.y1 = Attr(v.text, head, "data-y1");
  return v;
}
// Every `element` of the series in the panel, its points in data units.
std::vector<std::vector<plot::Point>> ReadSeries(const PanelView& panel, const std::string& series,
                                                 const std::string& element = "polyline",
                                                 const std::string& also = "") {
  std::vector<std::vector<plot::Point>> out;
  const std::string head = "<" + element + " class='";
  for (size_t at = panel.text.find(head); at != std::string::npos; at = panel.text.find(head, at + 1)) {
    const size_t end = panel.text.find("/>", at);
    const std::string el = panel.text.substr(at, end - at);
    if (el.find("data-series='" + series + "'") == std::string::npos) continue;
    if (!also.empty() && el.find(also) == std::string::npos) continue;
    const size_t p = el.find(" points='");
    if (p == std::string::npos) continue;
    std::istringstream in(el.substr(p + 9, el.find('\'', p + 9) - p - 9));
    std::vector<plot::Point> pts;
    std::string xy;
    while (in >> xy) {
      const size_t comma = xy.find(',');
      pts.push_back({panel.X(std::stod(xy.substr(0, comma))), panel.Y(std::stod(xy.substr(comma + 1)))});
    }
    out.push_back(std::move(pts));
  }
  return out;
}

class PlotOfASimulatedDrive : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto r = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
    auto v = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
    ASSERT_TRUE(r && v);
    dir_ = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                     ("rimodo_plot_test_" + std::to_string(getpid())));
    auto scenario = sim::FindScenario("husky-straight");
    ASSERT_TRUE(scenario);
    ASSERT_TRUE(sim::WriteRecording(*scenario, sim::RecordingOptions{}, *r, *v, *dir_));
    // Replayed as `rimodo replay` does; a second copy of the output without RIMODO_ORIGIN.
    auto made = Pipeline::Create(ServiceConfig{}, *r, *v);
    ASSERT_TRUE(made) << made.error();
    Pipeline& p = **made;
    auto reader = can::CandumpReader::Open(*dir_ / "input.log");
    ASSERT_TRUE(reader);
    std::vector<can::TimedFrame> out;
    can::TimeNs last = 0;
    while (auto f = reader->Next()) {
      p.Process(*f, &out);
      last = f->t_ns;
    }
    ASSERT_FALSE(reader->failed()) << reader->status().message();
    p.AdvanceTo(last, &out);
    auto with = can::CandumpWriter::Create(*dir_ / "out.log");
    auto without = can::CandumpWriter::Create(*dir_ / "no_origin.log");
    ASSERT_TRUE(with && without);
    const uint32_t origin_id = r->FindMessage("RIMODO_ORIGIN")->id;
    for (const auto& f : out) {
      with->Write(f);
      if (f.frame.id != origin_id) without->Write(f);
    }
    ASSERT_TRUE(with->Close().ok() && without->Close().ok());
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }

  static PlotOptions Options(std::vector<std::string> tracks) {
    PlotOptions o;
    o.truth_csv = *dir_ / "truth.csv";
    o.gnss_log = *dir_ / "input.log";
    o.tracks = std::move(tracks);
    o.output_svg = *dir_ / "plot.svg";
    o.title = "husky-straight <seed 1>";
    return o;
  }

  // Every coordinate of the SVG's polylines and paths: finite and inside the drawing.
  static void ExpectFiniteCoordinatesInside(const std::string& svg) {
    int numbers = 0;
    const double limit = std::max(Attr(svg, "<svg xmlns", "width"), Attr(svg, "<svg xmlns", "height"));
    ASSERT_TRUE(std::isfinite(limit));
    for (const std::string_view attr : {std::string_view(" points='"), std::string_view(" d='")}) {
      for (size_t at = svg.find(attr); at != std::string::npos; at = svg.find(attr, at + 1)) {
        const size_t begin = at + attr.size(), end = svg.find('\'', begin);
        ASSERT_NE(end, std::string::npos);
        const std::string values = svg.substr(begin, end - begin);
        const char* p = values.c_str();
        while (*p != '\0') {
          if (std::string_view("-0123456789.nNiI").find(*p) == std::string_view::npos) {
            ++p;  // a separator or a path command (M, h)
            continue;
          }
          char* next = nullptr;
          const double v = std::strtod(p, &next);
          if (next == p) {
            ++p;
            continue;
          }
          ASSERT_TRUE(std::isfinite(v)) << std::string(p, static_cast<size_t>(next - p));
          EXPECT_GE(v, 0.0);
          EXPECT_LE(v, limit);
          ++numbers;
          p = next;
        }
      }
    }
    EXPECT_GT(numbers, 1000);
  }

  static std::filesystem::path* dir_;
};
std::filesystem::path* PlotOfASimulatedDrive::dir_ = nullptr;

TEST_F(PlotOfASimulatedDrive, DrawsTruthGnssAndTheTrackInBothPanelsWithALegend) {
  ASSERT_TRUE(WritePlot(Options({"replay=" + (*dir_ / "out.log").string()})).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_TRUE(Has(svg, "</svg>\n"));
  EXPECT_TRUE(Has(svg, "husky-straight &lt;seed 1&gt;"));  // the title, escaped
  EXPECT_TRUE(Has(svg, "frame: UTM 45n about"));            // the replay has a valid origin
  EXPECT_GE(Count(svg, "<polyline class='path' data-series='truth'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='speed' data-series='truth'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='path' data-series='track-1'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='speed' data-series='track-1'"), 1);
  EXPECT_EQ(Count(svg, "<path class='path' data-series='gnss'"), 1);
  EXPECT_TRUE(Has(svg, "data-series='truth' x="));
  EXPECT_TRUE(Has(svg, ">truth</text>"));
  EXPECT_TRUE(Has(svg, ">GNSS fixes</text>"));
  EXPECT_TRUE(Has(svg, ">replay</text>"));
  EXPECT_TRUE(Has(svg, "x, east (m)"));
  EXPECT_TRUE(Has(svg, "speed (m/s)"));
  // The GNSS fixes at 5 Hz over ~12 s: one dot each.
  EXPECT_GT(Count(svg, "h0"), 40);
  ExpectFiniteCoordinatesInside(svg);
}

TEST_F(PlotOfASimulatedDrive, SaysWhichTracksAreInTheStartFrame) {
  ASSERT_TRUE(WritePlot(Options({"replay=" + (*dir_ / "out.log").string(),
                                 "no origin=" + (*dir_ / "no_origin.log").string()}))
                  .ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  EXPECT_TRUE(Has(svg, ">replay</text>"));
  EXPECT_TRUE(Has(svg, ">no origin (start frame: no valid RIMODO_ORIGIN)</text>"));
  EXPECT_GE(Count(svg, "data-series='track-2'"), 3);
  ExpectFiniteCoordinatesInside(svg);
}

TEST_F(PlotOfASimulatedDrive, WithoutAnyOriginPlotsEverythingInTheStartFrame) {
  ASSERT_TRUE(WritePlot(Options({"dr=" + (*dir_ / "no_origin.log").string()})).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  EXPECT_TRUE(Has(svg, "frame: the start point"));
  EXPECT_TRUE(Has(svg, ">GNSS fixes</text>"));  // about the truth's start, no caveat
  ExpectFiniteCoordinatesInside(svg);
}

TEST_F(PlotOfASimulatedDrive, KeepsEachLineToAFewThousandPoints) {
  ASSERT_TRUE(WritePlot(Options({"replay=" + (*dir_ / "out.log").string()})).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  std::istringstream in(svg);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("<polyline", 0) == 0) {
      EXPECT_LE(Count(line, ","), 4001) << line.substr(0, 80);
    }
  }
  EXPECT_LT(svg.size(), 1'000'000u);
}

TEST_F(PlotOfASimulatedDrive, RefusesABadTruthRowNamingFileAndLine) {
  std::string truth = Slurp(*dir_ / "truth.csv");
  const size_t third = truth.find('\n', truth.find('\n', truth.find('\n') + 1) + 1);  // end of line 3
  truth.insert(third + 1, "1700000000.5,oops\n");
  std::ofstream(*dir_ / "bad_truth.csv") << truth;
  PlotOptions o = Options({});
  o.truth_csv = *dir_ / "bad_truth.csv";
  const Status s = WritePlot(o);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("bad_truth.csv:4:"));
}

TEST_F(PlotOfASimulatedDrive, RefusesALogWithAMalformedLineNamingFileAndLine) {
  for (const char* name : {"out.log", "input.log"}) {
    std::string log = Slurp(*dir_ / name);
    const size_t second = log.find('\n', log.find('\n') + 1);  // end of line 2
    log.insert(second + 1, "(1700000000.5000000000) can0 123#00\n");  // 10 decimals
    const std::string bad_name = std::string("bad_") + name;
    std::ofstream(*dir_ / bad_name) << log;
    PlotOptions o = Options({});
    if (std::string(name) == "out.log") o.tracks = {"replay=" + (*dir_ / bad_name).string()};
    else o.gnss_log = *dir_ / bad_name;
    const Status s = WritePlot(o);
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_THAT(s.message(), HasSubstr(bad_name + ":3: timestamp"));
    EXPECT_EQ(s.kind(), ErrorKind::kInput) << name;
    EXPECT_EQ(RunPlot(o), ExitCode(ErrorKind::kInput)) << name;
  }
  const Status missing = WritePlot(Options({"x=" + (*dir_ / "missing.log").string()}));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.kind(), ErrorKind::kRuntime) << "a missing file is not a malformed one";
  // A log that cannot be opened is the run's failure, not the input data's.
  EXPECT_EQ(RunPlot(Options({"x=" + (*dir_ / "missing.log").string()})), ExitCode(ErrorKind::kRuntime));
}

TEST_F(PlotOfASimulatedDrive, RefusesATrackWithoutALabelOrThatIsNotRimodosOutput) {
  Status s = WritePlot(Options({(*dir_ / "out.log").string()}));
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("expected LABEL=OUT.log"));
  s = WritePlot(Options({"input=" + (*dir_ / "input.log").string()}));
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("not a log of rimodo's output"));
  s = WritePlot(Options({"x=" + (*dir_ / "missing.log").string()}));
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("missing.log"));
  PlotOptions nothing;
  nothing.output_svg = *dir_ / "plot.svg";
  EXPECT_THAT(WritePlot(nothing).message(), HasSubstr("nothing to plot"));
}

TEST_F(PlotOfASimulatedDrive, DrawsEachPanelWithTheMapAndOdomTracksAndTheSpeedometer) {
  PlotOptions o = Options({"replay=" + (*dir_ / "out.log").string()});
  o.align_start_m = 5.0;  // the Husky drives ~15 m: eval's 20 m chord is longer than the drive
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  for (const char* id : {"path", "speed", "speed-error", "position-error"}) {
    EXPECT_TRUE(Has(svg, std::string("<g id='") + id + "-panel'")) << id;
  }
  EXPECT_GE(Count(svg, "<polyline class='path' data-series='track-1-odom'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='speed' data-series='speedometer'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='speed-error' data-series='track-1'"), 1);
  EXPECT_GE(Count(svg, "<polygon class='speed-error' data-series='track-1' data-sigma='1'"), 1);
  EXPECT_GE(Count(svg, "<polygon class='speed-error' data-series='track-1' data-sigma='2'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='position-error' data-series='track-1'"), 1);
  EXPECT_GE(Count(svg, "<polyline class='position-error' data-series='track-1-odom'"), 1);
  EXPECT_TRUE(Has(svg, "replay odom (RIMODO_ODOM, on the truth by its first 5 m, as eval)"));
  // The odom track, put on the truth, stays within a few metres of it on a 12 s drive.
  const PanelView pe = FindPanel(svg, "position-error");
  for (const auto& line : ReadSeries(pe, "track-1-odom")) {
    for (const plot::Point& p : line) EXPECT_LT(p.y, 3.0);
  }
}

TEST_F(PlotOfASimulatedDrive, WithoutATruthPlacesTheOdomTrackByRimodoMapOdom) {
  PlotOptions o = Options({"replay=" + (*dir_ / "out.log").string()});
  o.truth_csv.clear();
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  EXPECT_TRUE(Has(svg, "replay odom (RIMODO_ODOM, by the first RIMODO_MAP_ODOM)"));
  // In the map frame: near the map pose, here the start of a 15 m straight.
  const PanelView path = FindPanel(svg, "path");
  const auto odom = ReadSeries(path, "track-1-odom"), map = ReadSeries(path, "track-1");
  ASSERT_FALSE(odom.empty());
  ASSERT_FALSE(map.empty());
  EXPECT_LT(std::hypot(odom.front().front().x - map.front().front().x, odom.front().front().y - map.front().front().y),
            5.0);
  EXPECT_FALSE(Has(svg, "<g id='speed-error-panel'")) << "no truth, no error";
}

TEST_F(PlotOfASimulatedDrive, DrawsTheSpeedometerAsAStaircaseOfOneKilometrePerHour) {
  ASSERT_TRUE(WritePlot(Options({"replay=" + (*dir_ / "out.log").string()})).ok());
  const PanelView speed = FindPanel(Slurp(*dir_ / "plot.svg"), "speed");
  const auto lines = ReadSeries(speed, "speedometer");
  ASSERT_FALSE(lines.empty());
  std::vector<double> levels;
  int risers = 0;
  for (const auto& line : lines) {
    for (size_t i = 1; i < line.size(); ++i) {
      const bool flat = std::abs(line[i].y - line[i - 1].y) <= speed.PixelY();
      const bool riser = std::abs(line[i].x - line[i - 1].x) <= speed.PixelX();
      EXPECT_TRUE(flat || riser) << "a step line moves in x or in y, never both: point " << i;
      if (riser && !flat) ++risers;
    }
    for (const plot::Point& p : line) levels.push_back(p.y);
  }
  EXPECT_GE(risers, 3) << "the Husky speeds up through several km/h";
  for (double v_mps : levels) {
    const double kph = v_mps * 3.6;
    EXPECT_NEAR(kph, std::round(kph), 3.6 * speed.PixelY()) << "a speedometer level in whole km/h";
  }
}

TEST_F(PlotOfASimulatedDrive, MakesTheTitleFromTheData) {
  PlotOptions o = Options({"replay=" + (*dir_ / "out.log").string()});
  o.title.clear();
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  const size_t at = svg.find("<text id='title'");
  ASSERT_NE(at, std::string::npos);
  const std::string title = svg.substr(svg.find('>', at) + 1, svg.find("</text>", at) - svg.find('>', at) - 1);
  // The drive's folder, its duration and distance from the truth, the date from the log's clock
  // (the simulator starts at UNIX time 1700000000: 2023-11-14 22:13:20 UTC).
  EXPECT_THAT(title, ::testing::MatchesRegex(dir_->filename().string() +
                                             " · [0-9]+\\.[0-9] s · [0-9]+ m · 2023-11-14 22:13 UTC"));
  EXPECT_THAT(title, ::testing::Not(HasSubstr(".csv")));
}

TEST_F(PlotOfASimulatedDrive, KeepsEveryLegendItemInsideTheSvg) {
  PlotOptions o = Options({"a track with a long label, as users write them=" + (*dir_ / "out.log").string(),
                           "no origin=" + (*dir_ / "no_origin.log").string()});
  o.signals = {"RIMODO_STATUS.SPEEDO_SCALE", "RIMODO_SPEED.SPEED_STD_MPS"};
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  const double width = Attr(svg, "<svg xmlns", "width");
  int items = 0;
  double first_y = NAN, last_y = NAN;
  for (size_t at = svg.find("<g class='legend-item'"); at != std::string::npos;
       at = svg.find("<g class='legend-item'", at + 1)) {
    const std::string el = svg.substr(at, svg.find('>', at) - at + 1);
    const double x = Attr(el, "<g", "data-x"), w = Attr(el, "<g", "data-width"), y = Attr(el, "<g", "data-y");
    EXPECT_GE(x, 0.0);
    EXPECT_LE(x + w, width) << el;
    // The box is as wide as the swatch and the text measured.
    const size_t text = svg.find("'>", svg.find("<text class='legend'", at)) + 2;
    const std::string label = svg.substr(text, svg.find("</text>", text) - text);
    EXPECT_GE(w, 24 + plot::TextWidthPx(label)) << label;
    if (items == 0) first_y = y;
    last_y = y;
    ++items;
  }
  EXPECT_GE(items, 8);
  EXPECT_GT(last_y, first_y) << "so many items wrap into more than one row";
  // The panels start below the legend.
  EXPECT_GT(Attr(svg, "<g id='path-panel'", "data-top"), last_y + 18);
}

TEST(PlotLegend, WrapsIntoRowsThatFitAndMeasuresWideTextWide) {
  std::vector<plot::LegendEntry> legend;
  for (int i = 0; i < 12; ++i) legend.push_back({"s" + std::to_string(i), std::string(40, 'W'), "#000", {}});
  const auto boxes = plot::LayoutLegend(legend, 1180, 70);
  ASSERT_EQ(boxes.size(), legend.size());
  for (const auto& b : boxes) {
    EXPECT_GE(b.x, plot::kLeftMarginPx);
    EXPECT_LE(b.x + b.width, 1180 - plot::kRightMarginPx);
  }
  EXPECT_GT(boxes.back().y, boxes.front().y);
  // DejaVu Sans' W is 0.99 em wide, its lower case up to 0.64 em: measured no narrower.
  EXPECT_GE(plot::TextWidthPx("WWWW", 10), 39.6);
  EXPECT_GE(plot::TextWidthPx("bdgnpqu", 10), 7 * 6.35);
  EXPECT_LT(plot::TextWidthPx("iiii", 10), plot::TextWidthPx("WWWW", 10));
}

TEST_F(PlotOfASimulatedDrive, PlotsAnySignalOfTheLogAgainstTime) {
  PlotOptions o = Options({});
  o.truth_csv.clear();
  o.gnss_log.clear();
  o.signals = {"RIMODO_STATUS.SPEEDO_SCALE", "RIMODO_SPEED.SPEED_MPS", "RIMODO_SPEED.SPEED_STD_MPS"};
  o.signal_logs = {*dir_ / "out.log"};
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  // One panel per unit: SPEEDO_SCALE has none, the speed and its std are both m/s.
  const PanelView scale = FindPanel(svg, "signal-1"), speed = FindPanel(svg, "signal-2");
  ASSERT_FALSE(scale.text.empty());
  ASSERT_FALSE(speed.text.empty());
  EXPECT_FALSE(Has(svg, "<g id='signal-3-panel'"));
  EXPECT_TRUE(Has(scale.text, "RIMODO_STATUS.SPEEDO_SCALE"));
  const auto scales = ReadSeries(scale, "signal-RIMODO_STATUS.SPEEDO_SCALE");
  ASSERT_FALSE(scales.empty());
  for (const plot::Point& p : scales.front()) {
    EXPECT_GE(p.y, 0.5 - scale.PixelY());  // the DBC's range [0.5, 1.81]
    EXPECT_LE(p.y, 1.81 + scale.PixelY());
  }
  EXPECT_FALSE(ReadSeries(speed, "signal-RIMODO_SPEED.SPEED_MPS").empty());
  EXPECT_FALSE(ReadSeries(speed, "signal-RIMODO_SPEED.SPEED_STD_MPS").empty());
}

TEST_F(PlotOfASimulatedDrive, LooksTheSignalsUpInTheDbcGiven) {
  PlotOptions o;
  o.signals = {"RIMODO_STATUS.SPEEDO_SCALE"};
  o.signal_logs = {*dir_ / "out.log"};
  o.signal_dbcs = {std::filesystem::path(RIMODO_SOURCE_DIR) / "dbc/rimodo.dbc"};
  o.output_svg = *dir_ / "plot.svg";
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  EXPECT_FALSE(ReadSeries(FindPanel(svg, "signal-1"), "signal-RIMODO_STATUS.SPEEDO_SCALE").empty());
  EXPECT_FALSE(Has(svg, "<g id='path-panel'"));
  EXPECT_FALSE(Has(svg, "frame: ")) << "no path, no frame to name";
  EXPECT_TRUE(Has(svg, ">" + dir_->filename().string() + " · ")) << "the title names the log's folder";
  // The vehicle DBC's messages are not in rimodo.dbc.
  o.signals = {"VEHICLE_SPEED.SPEED_KPH"};
  const Status s = WritePlot(o);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("no message VEHICLE_SPEED"));
}

TEST_F(PlotOfASimulatedDrive, RefusesAnUnknownSignalNamingItAndWhatThereIs) {
  PlotOptions o = Options({"replay=" + (*dir_ / "out.log").string()});
  o.signals = {"RIMODO_SPEEED.SPEED_MPS"};
  Status s = WritePlot(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.kind(), ErrorKind::kUsage);
  EXPECT_THAT(s.message(), HasSubstr("no message RIMODO_SPEEED"));
  EXPECT_THAT(s.message(), HasSubstr("RIMODO_SPEED, "));
  EXPECT_EQ(RunPlot(o), ExitCode(ErrorKind::kUsage));
  o.signals = {"RIMODO_SPEED.SPEED_KPH"};
  s = WritePlot(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.kind(), ErrorKind::kUsage);
  EXPECT_THAT(s.message(), HasSubstr("RIMODO_SPEED has no signal SPEED_KPH"));
  EXPECT_THAT(s.message(), HasSubstr("SPEED_STD_MPS"));
  o.signals = {"SPEED_MPS"};
  EXPECT_THAT(WritePlot(o).message(), HasSubstr("expected MESSAGE.SIGNAL"));
}

TEST_F(PlotOfASimulatedDrive, WritesAPngOfTheSvgsSize) {
  PlotOptions o = Options({"replay=" + (*dir_ / "out.log").string()});
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(*dir_ / "plot.svg");
  o.output_svg = *dir_ / "plot.png";
  const Status s = WritePlot(o);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::string png = Slurp(*dir_ / "plot.png");
  ASSERT_GT(png.size(), 24u + 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(png[at + i]);
    return v;
  };
  EXPECT_EQ(be32(16), static_cast<uint32_t>(Attr(svg, "<svg xmlns", "width")));
  EXPECT_EQ(be32(20), static_cast<uint32_t>(std::ceil(Attr(svg, "<svg xmlns", "height"))));
}

// A synthetic drive: the truth at a constant 2 m/s, rimodo's RIMODO_SPEED a known 0.05 m/s too
// fast with a std of 0.02 m/s, VALID=0 from 3 s to 4 s.
class PlotOfAKnownSpeedError : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("rimodo_plot_known_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
    std::ofstream truth(dir_ / "truth.csv");
    truth << "t_s,x_m,y_m,yaw_rad,speed_mps\n" << std::fixed << std::setprecision(4);
    for (int i = 0; i <= 100; ++i) truth << 1700000000.0 + 0.1 * i << "," << 0.2 * i << ",0,0,2\n";
    truth.close();
    auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
    ASSERT_TRUE(db);
    db_ = std::make_unique<dbc::Database>(std::move(db).value());
    can::MessageCodec codec(*db_);
    auto w = can::CandumpWriter::Create(dir_ / "out.log");
    ASSERT_TRUE(w);
    for (int i = 0; i <= 1000; ++i) {
      const double t = 0.01 * i;
      const bool valid = !(t >= 3.0 && t < 4.0);
      auto f = codec.Encode("RIMODO_SPEED", {{"SOURCE", 0}, {"VALID", valid ? 1 : 0}, {"SPEED_MPS", 2.05},
                                             {"ACCEL_MPS2", 0}, {"SPEED_STD_MPS", 0.02}});
      ASSERT_TRUE(f) << f.error();
      w->Write({static_cast<can::TimeNs>(1'700'000'000'000'000'000LL + 10'000'000LL * i), "can0", *f});
    }
    ASSERT_TRUE(w->Close().ok());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::unique_ptr<dbc::Database> db_;
};

TEST_F(PlotOfAKnownSpeedError, DrawsTheSpeedErrorWithItsStdBand) {
  PlotOptions o;
  o.truth_csv = dir_ / "truth.csv";
  o.tracks = {"rimodo=" + (dir_ / "out.log").string()};
  o.output_svg = dir_ / "plot.svg";
  const Status s = WritePlot(o);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::string svg = Slurp(dir_ / "plot.svg");
  const PanelView panel = FindPanel(svg, "speed-error");
  ASSERT_FALSE(panel.text.empty());
  const auto error = ReadSeries(panel, "track-1");
  ASSERT_EQ(error.size(), 2u) << "broken where VALID=0";
  for (const auto& line : error) {
    for (const plot::Point& p : line) EXPECT_NEAR(p.y, 0.05, panel.PixelY()) << "at t " << p.x;
  }
  for (const auto& [sigma, half_width] : {std::pair{"1", 0.02}, std::pair{"2", 0.04}}) {
    const auto bands = ReadSeries(panel, "track-1", "polygon", std::string("data-sigma='") + sigma + "'");
    ASSERT_EQ(bands.size(), 2u) << sigma;
    for (const auto& band : bands) {
      // The upper edge forwards, then the lower edge backwards.
      const size_t n = band.size() / 2;
      ASSERT_EQ(band.size(), 2 * n);
      for (size_t i = 0; i < n; ++i) {
        EXPECT_NEAR(band[i].y, half_width, panel.PixelY()) << sigma;
        EXPECT_NEAR(band[2 * n - 1 - i].y, -half_width, panel.PixelY()) << sigma;
      }
    }
  }
  // VALID=0 from 3 s to 4 s, shaded.
  const std::string shade = "<rect class='speed-error' data-series='track-1-invalid'";
  ASSERT_EQ(Count(panel.text, shade), 1);
  const double x = Attr(panel.text, shade, "x"), w = Attr(panel.text, shade, "width");
  EXPECT_NEAR(panel.X(x), 3.0, 2 * panel.PixelX());
  EXPECT_NEAR(panel.X(x + w), 4.0, 2 * panel.PixelX());
  // And the --signal of the same log reads the values sent.
  o.signals = {"RIMODO_SPEED.SPEED_MPS"};
  ASSERT_TRUE(WritePlot(o).ok());
  const PanelView sig = FindPanel(Slurp(dir_ / "plot.svg"), "signal-1");
  const auto values = ReadSeries(sig, "signal-RIMODO_SPEED.SPEED_MPS");
  ASSERT_EQ(values.size(), 1u);
  for (const plot::Point& p : values.front()) EXPECT_NEAR(p.y, 2.05, sig.PixelY());
}

TEST(PlotOfALongDrive, DrawsTheLapsFadingFromEarlyToLate) {
  const auto dir = std::filesystem::temp_directory_path() / ("rimodo_plot_long_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  {
    // 20 laps of a 100 m circle in 1400 s, at 10 Hz.
    std::ofstream truth(dir / "truth.csv");
    truth << "t_s,x_m,y_m,yaw_rad,speed_mps\n" << std::fixed << std::setprecision(4);
    const double r = 100.0 / (2 * M_PI), w = 2 * M_PI * 20 / 1400.0;
    for (int i = 0; i <= 14000; ++i) {
      const double t = 0.1 * i;
      truth << 1700000000.0 + t << "," << r * std::sin(w * t) << "," << r * (1 - std::cos(w * t)) << ","
            << w * t << "," << r * w << "\n";
    }
  }
  PlotOptions o;
  o.truth_csv = dir / "truth.csv";
  o.output_svg = dir / "plot.svg";
  ASSERT_TRUE(WritePlot(o).ok());
  const std::string svg = Slurp(dir / "plot.svg");
  std::filesystem::remove_all(dir);
  const PanelView path = FindPanel(svg, "path");
  std::vector<double> opacities;
  size_t points = 0;
  for (size_t at = path.text.find("<polyline class='path' data-series='truth'"); at != std::string::npos;
       at = path.text.find("<polyline class='path' data-series='truth'", at + 1)) {
    const double opacity = Attr(path.text.substr(at), "<polyline", "stroke-opacity");
    opacities.push_back(std::isnan(opacity) ? 1.0 : opacity);  // none: opaque
  }
  for (const auto& l : ReadSeries(path, "truth")) points += l.size();
  ASSERT_GE(opacities.size(), 4u);
  EXPECT_LT(opacities.front(), opacities.back() - 0.3) << "earlier stretches fainter";
  EXPECT_LE(points, 4000u + opacities.size());
  EXPECT_TRUE(Has(svg, "path: fainter = earlier"));
  EXPECT_LT(svg.size(), 400'000u);
}

}  // namespace
}  // namespace rimodo::service
