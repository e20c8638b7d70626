// `magmap log info` and `magmap log convert`: what a sensor log holds, and
// any supported log to the project's CSV or the IPIN layout.
//
// Both read through navcore's ReadLog(), so they share its contract: bad
// lines are skipped and summarised on stderr (exit 0), or with --strict the
// first problem ends the command with one error line naming file:line and
// field (exit 2).
#include <fmt/core.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"

namespace magmap::cli {
namespace {

// Consecutive GNSS fixes at most this far apart count as coverage: fixes
// come at 1-2 Hz, so a longer interval is an outage.
constexpr double kGnssCoverageMaxInterval_s = 3.0;
// Problems listed one by one in the summary; the rest are counted.
constexpr std::size_t kMaxProblemsListed = 20;

struct LogArgs {
  std::string input;
  std::string output;
  std::string format = "auto";
  std::string to = "csv";
  std::string columns;
  bool strict = false;
  bool json = false;
};

ReadOptions MakeReadOptions(const LogArgs& a, const std::string& format_option) {
  ReadOptions o;
  o.format = ParseLogFormat(a.format, format_option);
  o.strict = a.strict;
  o.column_map_path = a.columns;
  if (o.format == LogFormat::kColumns && a.columns.empty())
    throw InputError("", 0, "--columns", "the columns format needs --columns MAP (a YAML file)");
  return o;
}

std::string FormatUtc(double unix_s) {
  if (std::isnan(unix_s)) return "unknown";
  const double days = std::floor(unix_s / 86400.0);
  const long sod_ms = std::lround((unix_s - days * 86400.0) * 1000.0);
  const CivilDate d = CivilFromDays(static_cast<long>(days));
  return fmt::format("{}T{:02d}:{:02d}:{:02d}.{:03d}Z", FormatIsoDate(d), sod_ms / 3600000,
                     (sod_ms / 60000) % 60, (sod_ms / 1000) % 60, sod_ms % 1000);
}

void PrintProblemSummary(const SensorLog& log) {
  if (log.problems.empty()) return;
  std::size_t total = 0;
  for (const LogProblem& p : log.problems) total += p.count;
  std::fprintf(stderr, "magmap: %s: %zu problem%s (%zu entries; bad lines were skipped)\n",
               log.source_path.c_str(), total, total == 1 ? "" : "s", log.problems.size());
  for (std::size_t i = 0; i < log.problems.size() && i < kMaxProblemsListed; ++i) {
    const LogProblem& p = log.problems[i];
    const std::string where = FormatLocation(p.file, p.line, p.field, p.kind + ": " + p.message);
    if (p.count > 1)
      std::fprintf(stderr, "  %s (x%zu)\n", where.c_str(), p.count);
    else
      std::fprintf(stderr, "  %s\n", where.c_str());
  }
  if (log.problems.size() > kMaxProblemsListed)
    std::fprintf(stderr, "  ... and %zu more entries (see --json)\n",
                 log.problems.size() - kMaxProblemsListed);
}

nlohmann::json TimingJson(const StreamTiming& t) {
  return {{"count", t.count},
          {"rate_hz", t.rate_hz},
          {"duration_s", t.duration_s},
          {"first_t_s", JsonNumber(t.first_t_s)},
          {"last_t_s", JsonNumber(t.last_t_s)},
          {"median_period_s", JsonNumber(t.median_period_s)},
          {"gaps", t.gaps},
          {"longest_gap_s", t.longest_gap_s}};
}

double GnssCoverage(const SensorLog& log) {
  const double duration = log.Duration_s();
  if (log.gnss.size() < 2 || duration <= 0.0) return log.gnss.empty() ? 0.0 : NAN;
  double covered = 0.0;
  for (std::size_t i = 1; i < log.gnss.size(); ++i) {
    const double dt = log.gnss[i].t_s - log.gnss[i - 1].t_s;
    if (dt <= kGnssCoverageMaxInterval_s) covered += dt;
  }
  return covered / duration;
}

void RunInfo(const LogArgs& a) {
  const SensorLog log = ReadLog(a.input, MakeReadOptions(a, "--format"));
  const double gap_factor = ReadOptions{}.gap_factor;
  struct Row {
    const char* name;
    StreamTiming timing;
  };
  const std::vector<Row> rows = {
      {"acc", ComputeStreamTiming(StreamTimes(log.acc_mps2), gap_factor)},
      {"gyro", ComputeStreamTiming(StreamTimes(log.gyro_radps), gap_factor)},
      {"mag", ComputeStreamTiming(StreamTimes(log.mag_uT), gap_factor)},
      {"mag_raw", ComputeStreamTiming(StreamTimes(log.mag_raw_uT), gap_factor)},
      {"mag_bias", ComputeStreamTiming(StreamTimes(log.mag_bias_uT), gap_factor)},
      {"pressure", ComputeStreamTiming(StreamTimes(log.pressure), gap_factor)},
      {"gnss", ComputeStreamTiming(StreamTimes(log.gnss), gap_factor)},
      {"reference", ComputeStreamTiming(StreamTimes(log.reference), gap_factor)},
      {"orientation", ComputeStreamTiming(StreamTimes(log.orientation), gap_factor)},
  };
  const NormStats field = ComputeNormStats(log.mag_uT);
  const NormStats raw_field = ComputeNormStats(log.mag_raw_uT);
  const double coverage = GnssCoverage(log);
  std::size_t ref_latlon = 0, ref_local = 0;
  std::vector<int> floors;
  for (const ReferencePoint& r : log.reference) {
    ref_latlon += r.has_latlon;
    ref_local += r.has_local;
    if (r.has_floor && std::find(floors.begin(), floors.end(), r.floor) == floors.end())
      floors.push_back(r.floor);
  }
  std::sort(floors.begin(), floors.end());

  if (a.json) {
    nlohmann::json sensors = nlohmann::json::object();
    for (const Row& r : rows) sensors[r.name] = TimingJson(r.timing);
    sensors["mag"]["calibrated"] = log.mag_calibrated;
    sensors["mag"]["field_uT"] = {
        {"min", JsonNumber(field.min)}, {"median", JsonNumber(field.median)}, {"max", JsonNumber(field.max)}};
    sensors["mag_raw"]["field_uT"] = {{"min", JsonNumber(raw_field.min)},
                                      {"median", JsonNumber(raw_field.median)},
                                      {"max", JsonNumber(raw_field.max)}};
    sensors["gnss"]["coverage"] = JsonNumber(coverage);
    sensors["reference"]["with_latlon"] = ref_latlon;
    sensors["reference"]["with_local"] = ref_local;
    sensors["reference"]["floors"] = floors;
    nlohmann::json problems = nlohmann::json::array();
    for (const LogProblem& p : log.problems) {
      problems.push_back({{"file", p.file},
                          {"line", p.line},
                          {"field", p.field},
                          {"kind", p.kind},
                          {"count", p.count},
                          {"message", p.message}});
    }
    PrintJson({{"file", a.input},
               {"format", log.format},
               {"device", log.device},
               {"axes", AxisConventionName(log.axes)},
               {"start_unix_s", JsonNumber(log.start_unix_s)},
               {"start_utc", FormatUtc(log.start_unix_s)},
               {"duration_s", log.Duration_s()},
               {"sensors", sensors},
               {"skipped_tags", log.skipped_tags},
               {"sample_bytes", log.SampleBytes()},
               {"problems", problems}});
    PrintProblemSummary(log);
    return;
  }

  fmt::print("{} ({}{})\n", a.input, log.format,
             log.device.empty() ? std::string() : ", " + log.device);
  fmt::print("  axes {}, start {}, duration {:.3f} s\n", AxisConventionName(log.axes),
             FormatUtc(log.start_unix_s), log.Duration_s());
  fmt::print("  {:<12}{:>9}{:>10}{:>12}{:>7}{:>12}\n", "sensor", "count", "rate_Hz", "duration_s",
             "gaps", "longest_s");
  for (const Row& r : rows) {
    if (r.timing.count == 0) continue;
    fmt::print("  {:<12}{:>9}{:>10.2f}{:>12.3f}{:>7}{:>12.3f}\n", r.name, r.timing.count,
               r.timing.rate_hz, r.timing.duration_s, r.timing.gaps, r.timing.longest_gap_s);
  }
  if (!log.mag_uT.empty()) {
    fmt::print("  field magnitude ({}): min {:.2f}, median {:.2f}, max {:.2f} uT\n",
               log.mag_calibrated ? "calibrated" : "raw", field.min, field.median, field.max);
  }
  if (!log.mag_raw_uT.empty()) {
    fmt::print("  raw field magnitude: min {:.2f}, median {:.2f}, max {:.2f} uT\n", raw_field.min,
               raw_field.median, raw_field.max);
  }
  if (!log.gnss.empty())
    fmt::print("  GNSS: {} fixes, coverage {:.1f} % of the log\n", log.gnss.size(),
               100.0 * coverage);
  if (!log.reference.empty()) {
    std::string fl;
    for (int f : floors) fl += (fl.empty() ? "" : ", ") + std::to_string(f);
    fmt::print("  reference: {} points ({} lat/lon, {} local){}\n", log.reference.size(),
               ref_latlon, ref_local, fl.empty() ? "" : "; floors " + fl);
  }
  if (!log.skipped_tags.empty()) {
    std::string s;
    for (const auto& [tag, n] : log.skipped_tags)
      s += fmt::format("{}{} {}", s.empty() ? "" : ", ", tag, n);
    fmt::print("  skipped: {}\n", s);
  }
  fmt::print(
      "  problems: {}\n",
      log.problems.empty() ? "none" : std::to_string(log.problems.size()) + " entries (on stderr)");
  PrintProblemSummary(log);
}

void RunConvert(const LogArgs& a) {
  RefuseOutputOverInput(a.output, {a.input, a.columns}, "OUT");
  const LogFormat to = ParseLogFormat(a.to, "--to");
  if (to != LogFormat::kMagmapCsv && to != LogFormat::kIpin)
    throw InputError("", 0, "--to", "can write csv or ipin, not '" + a.to + "'");
  const SensorLog log = ReadLog(a.input, MakeReadOptions(a, "--from"));
  const LogWriteSummary s =
      to == LogFormat::kIpin ? WriteIpinLog(log, a.output) : WriteMagmapCsv(log, a.output);
  std::fprintf(stderr, "magmap: wrote %zu rows to %s (%s)\n", s.rows, a.output.c_str(),
               LogFormatName(to));
  for (const auto& [what, n] : s.not_written)
    std::fprintf(stderr, "magmap: %s has no place for %s: %zu samples not written\n",
                 LogFormatName(to), what.c_str(), n);
  PrintProblemSummary(log);
}

}  // namespace

void AddLogCommand(CLI::App& app) {
  CLI::App* log = app.add_subcommand("log", "Sensor logs: inspect and convert");
  log->require_subcommand(1);

  auto info = std::make_shared<LogArgs>();
  CLI::App* i = log->add_subcommand(
      "info", "Per-sensor counts, rates, gaps, GNSS coverage, field magnitude, problems");
  i->add_option("FILE", info->input, "Log file")->required();
  i->add_option("--format", info->format, "auto (detect), csv, ipin, ilc2020, nmea, gpx, columns")
      ->capture_default_str();
  i->add_option("--columns", info->columns, "Column map (YAML) for --format columns");
  i->add_flag("--strict", info->strict, "Fail (exit 2) at the first problem");
  i->add_flag("--json", info->json, "Print one JSON object");
  i->callback([info] { RunInfo(*info); });

  auto conv = std::make_shared<LogArgs>();
  CLI::App* c = log->add_subcommand("convert", "Convert a log to magmap's CSV or the IPIN layout");
  c->add_option("IN", conv->input, "Input log")->required();
  c->add_option("OUT", conv->output, "Output file")->required();
  c->add_option("--from", conv->format, "Input format (auto detects)")->capture_default_str();
  c->add_option("--to", conv->to, "Output format: csv or ipin")->capture_default_str();
  c->add_option("--columns", conv->columns, "Column map (YAML) for --from columns");
  c->add_flag("--strict", conv->strict, "Fail (exit 2) at the first problem");
  c->callback([conv] { RunConvert(*conv); });
}

}  // namespace magmap::cli
