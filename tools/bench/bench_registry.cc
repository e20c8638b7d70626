#include "bench_registry.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "magmap/navcore/time.h"

namespace magmap::bench {

std::vector<BenchCase>& Registry() {
  static std::vector<BenchCase> cases;
  return cases;
}

double TimeSeconds(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(t1 - t0).count();
}

namespace {

constexpr const char* kBeginMarker = "<!-- magmap_bench:begin -->";
constexpr const char* kEndMarker = "<!-- magmap_bench:end -->";

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown CPU";
}

std::string FormatValue(double v) {
  const double a = std::abs(v);
  if (a >= 1e6) return fmt::format("{:.3g}", v);
  if (a >= 100) return fmt::format("{:.0f}", v);
  if (a >= 1) return fmt::format("{:.2f}", v);
  return fmt::format("{:.3g}", v);
}

struct Row {
  std::string name, description, metric, unit, target, status;
  double median = 0, lo = 0, hi = 0;
};

}  // namespace

int Main(int argc, char** argv) {
  CLI::App app{"magmap_bench: run the benchmark cases and write the tables of BENCHMARKS.md"};
  int repeats = 5;
  std::string filter, write_path;
  bool quick = false, list = false;
  app.add_option("--repeats", repeats, "Runs per case (the table gives the median)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--filter", filter, "Only the sections whose title contains this text (others keep their old tables)");
  app.add_option("--write", write_path,
                 "Replace the generated tables in this markdown file (BENCHMARKS.md)");
  app.add_flag("--quick", quick, "Small inputs (a smoke run, not for the tables)");
  app.add_flag("--list", list, "List the cases and exit");
  CLI11_PARSE(app, argc, argv);

  if (list) {
    for (const auto& c : Registry()) fmt::print("{} / {}: {}\n", c.section, c.name, c.description);
    return 0;
  }
  BenchContext ctx;
  ctx.quick = quick;

  std::map<std::string, std::vector<Row>> sections;
  std::vector<std::string> order;
  int missed = 0;
  for (const auto& c : Registry()) {
    if (!filter.empty() && c.section.find(filter) == std::string::npos) continue;
    std::vector<std::vector<Measurement>> runs;
    for (int r = 0; r < repeats; ++r) {
      std::fprintf(stderr, "\r%s / %s: run %d of %d   ", c.section.c_str(), c.name.c_str(), r + 1,
                   repeats);
      runs.push_back(c.run(ctx));
    }
    std::fprintf(stderr, "\n");
    if (std::find(order.begin(), order.end(), c.section) == order.end()) order.push_back(c.section);
    for (std::size_t k = 0; k < runs.front().size(); ++k) {
      std::vector<double> vals;
      for (const auto& run : runs) vals.push_back(run.at(k).value);
      const Measurement& m = runs.front()[k];
      Row row{c.name, c.description, m.metric, m.unit, m.target, "", Median(vals),
              *std::min_element(vals.begin(), vals.end()),
              *std::max_element(vals.begin(), vals.end())};
      if (m.meets) {
        const bool ok = m.meets(row.median);
        row.status = ok ? "met" : "missed";
        if (!ok) ++missed;
      }
      sections[c.section].push_back(row);
    }
  }

  // Render each section that ran; with --write, sections that did not run
  // this time (--filter) keep their previous text.
  std::map<std::string, std::string> rendered;
  for (const auto& s : order) {
    std::ostringstream md;
    md << "### " << s << "\n\n";
    md << "| case | metric | median | range | target | status |\n";
    md << "|---|---|---|---|---|---|\n";
    for (const auto& r : sections[s]) {
      md << fmt::format("| {} | {} | {} {} | {} to {} | {} | {} |\n", r.name, r.metric,
                        FormatValue(r.median), r.unit, FormatValue(r.lo), FormatValue(r.hi),
                        r.target.empty() ? "-" : r.target, r.status.empty() ? "-" : r.status);
    }
    md << "\n";
    std::string last;
    for (const auto& r : sections[s]) {
      if (!r.description.empty() && r.name != last)
        md << "- " << r.name << ": " << r.description << "\n";
      last = r.name;
    }
    md << "\n";
    rendered[s] = md.str();
  }
  for (const auto& s : order) std::fputs(rendered[s].c_str(), stdout);

  if (!write_path.empty()) {
    std::ifstream in(write_path);
    std::stringstream buf;
    buf << in.rdbuf();
    std::string text = buf.str();
    const auto b = text.find(kBeginMarker);
    const auto e = text.find(kEndMarker);
    std::string before = text, after;
    std::vector<std::string> all_order;
    std::map<std::string, std::string> all = rendered;
    std::string header_line;
    if (b != std::string::npos && e != std::string::npos && e > b) {
      before = text.substr(0, b);
      after = text.substr(e + std::string(kEndMarker).size());
      if (!after.empty() && after.front() == '\n') after.erase(0, 1);
      // Split the old block into its "### " sections.
      std::istringstream old(text.substr(b + std::string(kBeginMarker).size(),
                                         e - b - std::string(kBeginMarker).size()));
      std::string line, current;
      for (; std::getline(old, line);) {
        if (line.rfind("### ", 0) == 0) {
          current = line.substr(4);
          all_order.push_back(current);
          if (!rendered.count(current)) all[current] = "";
        }
        if (!current.empty() && !rendered.count(current)) all[current] += line + "\n";
      }
    } else if (!before.empty() && before.back() != '\n') {
      before += "\n";
    }
    for (const auto& s : order)
      if (std::find(all_order.begin(), all_order.end(), s) == all_order.end()) all_order.push_back(s);
    std::ostringstream out_md;
    out_md << kBeginMarker << "\n";
    out_md << fmt::format(
        "Last run: `build/bin/magmap_bench --repeats {}{}` on {} ({}, {} hardware threads, "
        "Release build). Each figure is the median of the runs; the range is min to max.\n\n",
        repeats, filter.empty() ? "" : " --filter '" + filter + "'", FormatIsoDate(TodayUtc()),
        CpuModel(), std::thread::hardware_concurrency());
    for (const auto& s : all_order) out_md << all[s];
    out_md << kEndMarker << "\n";
    const std::string tmp = write_path + ".tmp";
    {
      std::ofstream out(tmp);
      out << before << out_md.str() << after;
      if (!out) {
        std::fprintf(stderr, "magmap_bench: cannot write %s\n", tmp.c_str());
        return 1;
      }
    }
    std::rename(tmp.c_str(), write_path.c_str());
    std::fprintf(stderr, "wrote %s\n", write_path.c_str());
  }
  if (missed > 0) std::fprintf(stderr, "%d measurement(s) missed their target\n", missed);
  return 0;
}

}  // namespace magmap::bench
