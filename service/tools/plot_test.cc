// rimodo plot on a tiny simulated drive replayed through the pipeline, and on bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include "can/candump_log.h"
#include "service/node/builtin_dbc.h"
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
          EXPECT_LE(v, 1200.0);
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

}  // namespace
}  // namespace rimodo::service
