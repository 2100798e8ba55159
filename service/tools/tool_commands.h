// The offline tools' subcommands (replay, eval, plot). Each returns the process exit code of its error's kind
// (common/exit_code.h; 0 on success) and prints its own errors.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/exit_code.h"
#include "common/expected.h"
#include "sim/fault_injector.h"

namespace rimodo::service {
struct ReplayOptions {
  std::filesystem::path config;
  std::vector<std::filesystem::path> inputs;  // one log, or many (then `output` is a folder)
  std::filesystem::path output;               // OUT.log, or with many inputs a folder: FOLDER/NAME.log each
  bool batch = false;
  bool skip_bad_lines = false;
  bool strict = false;
  int jobs = 1;                               // many inputs: replays at once (processes)
  std::filesystem::path summary_json;         // one input: this file; many: FOLDER/NAME.summary.json if set
  std::filesystem::path track;                // one input: .tum or CSV; many: FOLDER/NAME.EXT
  std::string track_frame = "map";            // map (RIMODO_POSE) or odom (RIMODO_ODOM)
  // Progress on stderr (frames, % of the log, rate) every half second: "auto" when stderr is a
  // terminal, "always", "never".
  std::string progress = "auto";
};
// rimodo replay --config FILE IN.log -o OUT.log: the daemon's pipeline on a log's timestamps.
// A malformed frame line in IN.log is an input error (exit 4, "file:line: why") unless skip_bad_lines
// (--skip-bad-lines), which skips and counts such lines. With many inputs, each is replayed on its
// own (in `jobs` processes) into the output folder, and the exit code is the worst of theirs.
int RunReplay(const ReplayOptions& options);

struct EvalOptions {
  std::filesystem::path config;  // for the DBC; empty = built-in
  std::filesystem::path truth_csv;
  std::filesystem::path output_log;
  // The input log that was played into the bus (canplayer restamps frames with the time of play):
  // when given, the output's clock is aligned to the truth's by finding the input's frames in the
  // recorded log (the median offset over every input frame whose bytes occur once; frames not found
  // are counted and warned about).
  std::filesystem::path input_log;
  bool json = false;  // one JSON object of metrics instead of the text summary
  // > 0, for a pose in its start frame only: the start frame's heading is unknown without a compass,
  // so the track is first turned and moved onto the truth by the chord of its first align_start_m
  // metres (the shape is scored, not the unobservable start heading).
  double align_start_m = 0.0;
  // An input log whose GNSS_FIX fixes are scored against the truth too, in the pose's frame: the
  // receiver alone, for comparison with the fused pose.
  std::filesystem::path gnss_log;
  // An input log whose speedometer readings are scored too (the car's speedometer alone, in m/s as
  // read), beside the wheels alone (RIMODO_WHEELS) and rimodo's fused speed.
  std::filesystem::path speedometer_log;
  // window_to_s > window_from_s: the pose's drift over [window_from_s, window_to_s] (seconds after
  // the truth's first row), e.g. a GNSS outage: its error at the window's start and its largest in
  // it, and the drift, the largest |e(t) - e(start)|, as a % of the distance the truth drove in it.
  double window_from_s = 0.0, window_to_s = 0.0;
  // Non-empty: each valid RIMODO_POSE's error against the truth and the std sent with it, as CSV
  // (t_s after the truth's first row, err_x_m, err_y_m, std_x_m, std_y_m).
  std::filesystem::path errors_csv;
};
// rimodo eval --truth truth.csv OUT.log: accuracy of what rimodo published against the truth.
int RunEval(const EvalOptions& options);

struct PlotOptions {
  std::filesystem::path config;     // for the DBCs and the speedometer's message; empty = built-in
  std::filesystem::path truth_csv;  // optional: truth.csv from rimodo sim
  // optional: the input log (candump -L): its GNSS_FIX fixes and the car's speedometer (the config's
  // [vehicle] speedometer_message, speedometer_signal) as a step line
  std::filesystem::path gnss_log;
  std::vector<std::string> tracks;  // "LABEL=OUT.log": rimodo's output, each its own line
  // "MSG.SIG": any signal of the DBCs against time, one panel per unit, read from signal_logs
  // (empty: the tracks' logs and the input log) and decoded with signal_dbcs (empty: the config's)
  std::vector<std::string> signals;
  std::vector<std::filesystem::path> signal_logs;
  std::vector<std::filesystem::path> signal_dbcs;
  std::filesystem::path output_svg;  // .svg, or .png: the same SVG rendered by librsvg
  std::string title;                 // empty: made from the data (drive, duration, distance, date)
  double align_start_m = 20.0;       // the odom track onto the truth by its first metres, as eval
};
// rimodo plot [--truth truth.csv] [--input input.log] [--track LABEL=OUT.log]... [--signal MSG.SIG]...
// -o plot.svg|png: the path (x-y, equal scales: truth, GNSS, each track's map pose and odom track),
// the speed against time (with the speedometer's steps), the speed error with rimodo's sent ±1σ
// and ±2σ, the position error, and the signals asked for; in rimodo's local frame if a track has a
// valid RIMODO_ORIGIN (tracks without one stay in the start frame, so marked).
int RunPlot(const PlotOptions& options);
// What RunPlot does, with the error returned instead of printed (RunPlot exits with its kind's code).
// A log with a malformed frame line fails with "file:line: why" (ErrorKind::kInput); an unknown
// --signal message or signal with ErrorKind::kUsage, naming it and what the DBC has.
Status WritePlot(const PlotOptions& options);

// rimodo inject --fault SPEC [--fault SPEC ...] [--seed N] [--config FILE] IN.log -o OUT.log: the
// fault injector (sim/fault_injector.h) on a candump log, with the DBCs the config names (built-in
// without one). -o naming the input is refused (usage).
struct InjectOptions {
  std::filesystem::path config;  // empty: the built-in DBCs
  std::filesystem::path input, output;
  std::vector<std::string> faults;  // KIND[:TARGET]@START[:DURATION][=MAGNITUDE]
  uint64_t seed = 1;
};
int RunInject(const InjectOptions& options);
// Parses each --fault; the first bad one's error (ErrorKind::kUsage, naming it).
Expected<std::vector<sim::FaultSpec>> ParseFaultSpecs(const std::vector<std::string>& texts);

}  // namespace rimodo::service
