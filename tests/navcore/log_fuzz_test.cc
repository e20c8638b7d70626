// Generated-input property tests of the three parsers of this module (magmap
// CSV, IPIN, ILC 2020), bounded so they run in CI: random mutations of valid
// files (a changed, deleted or inserted byte, a cut line, a field replaced
// by NaN/Inf/empty/huge, a duplicated line, a cut end of file) must never
// crash or throw in the default mode, and every data line that was not
// mutated must still be in the log (the reader never drops a good sample).
// The expected samples come from the unmutated lines by plain splitting.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"
#include "navcore/log_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

constexpr int kRounds = 60;  // mutated files per format (bounded CI time)
constexpr double kMutatedFraction = 0.03;
constexpr std::size_t kExcerptLines = 2500;

const std::string kAlphabet = std::string("0123456789.-+eE;,\t xTYPE_nanAC") + '\0' + "\xff\r\"#%$";

std::string Mutate(std::string line, std::mt19937& rng, char sep) {
  auto pick = [&](std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  const char c = kAlphabet[pick(kAlphabet.size())];
  switch (pick(5)) {
    case 0:
      if (!line.empty()) line[pick(line.size())] = c;
      break;
    case 1:
      if (!line.empty()) line.erase(pick(line.size()), 1);
      break;
    case 2:
      line.insert(line.begin() + static_cast<std::ptrdiff_t>(pick(line.size() + 1)), c);
      break;
    case 3:
      line.resize(pick(line.size() + 1));
      break;
    default: {
      std::vector<std::string> f = Split(line, sep);
      const char* repl[] = {"nan", "inf", "-inf", "", "1e999", "NaN", "0x10", "1e-999"};
      f[pick(f.size())] = repl[pick(8)];
      line = f[0];
      for (std::size_t i = 1; i < f.size(); ++i) line += sep + f[i];
    }
  }
  return line;
}

// A key for a sample of a stream: the stream name and the value bits.
using Key = std::tuple<std::string, double, double, double, double>;

struct Format {
  const char* name;
  char sep;
  // Whether this line is data that the property covers.
  std::function<bool(const std::string&)> is_data;
  // The sample an unmutated data line must produce (empty stream name: none).
  std::function<Key(const std::string&)> expect;
  // The samples of a log as keys.
  std::function<std::multiset<Key>(const SensorLog&)> keys;
};

std::multiset<Key> Vec3Keys(const SensorLog& log, bool with_time) {
  std::multiset<Key> k;
  auto add = [&](const char* n, const std::vector<Vec3Sample>& v) {
    for (const Vec3Sample& s : v) k.insert({n, with_time ? s.t_s : 0.0, s.v.x(), s.v.y(), s.v.z()});
  };
  add("acc", log.acc_mps2);
  add("gyro", log.gyro_radps);
  add("mag", log.mag_uT);
  add("mag_raw", log.mag_raw_uT);
  add("mag_bias", log.mag_bias_uT);
  for (const PressureSample& p : log.pressure) k.insert({"pressure", p.t_s, p.pressure_hPa, 0, 0});
  for (const OrientationSample& o : log.orientation)
    k.insert({"orient", o.t_s, o.q_wxyz[1], o.q_wxyz[2], o.q_wxyz[3]});
  return k;
}

double Num(const std::string& s) { return std::strtod(s.c_str(), nullptr); }

void RunProperty(const Format& fmt, const std::string& valid, std::uint32_t seed) {
  const std::vector<std::string> lines = Lines(valid);
  std::mt19937 rng(seed);
  std::bernoulli_distribution mutate(kMutatedFraction);
  std::size_t problems_seen = 0;
  for (int round = 0; round < kRounds; ++round) {
    std::vector<std::string> out;
    std::multiset<Key> expected;
    bool last_is_good = false;  // the last line written is an unmutated data line
    for (const std::string& line : lines) {
      if (fmt.is_data(line) && mutate(rng)) {
        out.push_back(Mutate(line, rng, fmt.sep));
        last_is_good = false;
        if (round % 7 == 0) out.push_back(line);  // and a duplicated (good) line
        continue;
      }
      out.push_back(line);
      last_is_good = false;
      if (fmt.is_data(line)) {
        const Key k = fmt.expect(line);
        if (!std::get<0>(k).empty()) expected.insert(k);
        last_is_good = true;
      }
    }
    std::string text;
    for (const std::string& l : out) text += l + "\n";
    if (round % 5 == 0 && last_is_good) {
      // Cut the file inside its last line: that line's sample is not owed.
      const Key k = fmt.expect(out.back());
      if (!std::get<0>(k).empty()) expected.erase(expected.find(k));
      text.resize(text.size() - 1 - out.back().size() / 2);
    }
    const std::string path =
        WriteScratch(std::string("fuzz_") + fmt.name + std::to_string(round), text);
    SensorLog log;
    ReadOptions options;
    try {
      options.format = ParseLogFormat(fmt.name, "format");
      log = ReadLog(path, options);
    } catch (const std::exception& e) {
      FAIL() << fmt.name << " round " << round << ": the default mode threw: " << e.what();
    }
    // Most lines are covered (the rest: GNSS, reference, WiFi and other
    // skipped kinds, headers).
    ASSERT_GT(expected.size(), lines.size() / 3) << "the property must cover most lines";
    problems_seen += log.problems.size();
    const std::multiset<Key> got = fmt.keys(log);
    for (const Key& k : expected) {
      ASSERT_TRUE(got.count(k) > 0)
          << fmt.name << " round " << round << ": a good " << std::get<0>(k) << " sample was lost ("
          << std::get<2>(k) << ", " << std::get<3>(k) << ", " << std::get<4>(k) << ")\n"
          << ProblemList(log);
    }
  }
  // The mutations did reach the readers' error paths.
  EXPECT_GT(problems_seen, static_cast<std::size_t>(kRounds)) << fmt.name;
}

std::string Excerpt(const std::string& path, std::size_t max_lines) {
  std::string out;
  std::size_t n = 0;
  for (const std::string& l : Lines(ReadText(path))) {
    if (++n > max_lines) break;
    out += l + "\n";
  }
  return out;
}

TEST(LogFuzzTest, MagmapCsvMutationsKeepEveryGoodLine) {
  const std::string path = ScratchPath("fuzz_source.csv");
  WriteMagmapCsv(RandomLog(11, 400), path);
  Format fmt{
      "csv", ',',
      [](const std::string& l) { return !l.empty() && l[0] != '#' && l.rfind("sensor,", 0) != 0; },
      [](const std::string& l) -> Key {
        const std::vector<std::string> f = Split(l, ',');
        if (f[0] == "pressure") return {"pressure", Num(f[1]), Num(f[2]), 0, 0};
        if (f[0] == "orient") return {"orient", Num(f[1]), Num(f[3]), Num(f[4]), Num(f[5])};
        if (f[0] != "acc" && f[0] != "gyro" && f[0] != "mag" && f[0] != "mag_raw" &&
            f[0] != "mag_bias")
          return {};
        return {f[0], Num(f[1]), Num(f[2]), Num(f[3]), Num(f[4])};
      },
      [](const SensorLog& log) { return Vec3Keys(log, true); }};
  RunProperty(fmt, ReadText(path), 1);
}

TEST(LogFuzzTest, IpinMutationsKeepEveryGoodLine) {
  const std::string valid = Excerpt(
      SharedDataPath("real/ipin2023_t3/logfiles/IPIN2023_T3_TrainingTrial01_repetition01.txt"),
      kExcerptLines);
  Format fmt{"ipin", ';', [](const std::string& l) { return !l.empty() && l[0] != '%'; },
             [](const std::string& l) -> Key {
               const std::vector<std::string> f = Split(l, ';');
               // Values only: the re-basing offset may move with a mutated
               // SensorTimestamp (within its 1 s tolerance).
               if (f[0] == "ACCE") return {"acc", 0.0, Num(f[3]), Num(f[4]), Num(f[5])};
               if (f[0] == "GYRO") return {"gyro", 0.0, Num(f[3]), Num(f[4]), Num(f[5])};
               if (f[0] == "MAGN") return {"mag", 0.0, Num(f[3]), Num(f[4]), Num(f[5])};
               if (f[0] == "POSI") return {"posi", Num(f[1]), Num(f[3]), Num(f[4]), 0.0};
               if (f[0] == "GNSS") return {"gnss", 0.0, Num(f[3]), Num(f[4]), 0.0};
               return {};
             },
             [](const SensorLog& log) {
               std::multiset<Key> k = Vec3Keys(log, false);
               for (const ReferencePoint& r : log.reference)
                 k.insert({"posi", r.t_s, r.lat_deg, r.lon_deg, 0.0});
               for (const GnssFix& g : log.gnss) k.insert({"gnss", 0.0, g.lat_deg, g.lon_deg, 0.0});
               return k;
             }};
  RunProperty(fmt, valid, 2);
}

TEST(LogFuzzTest, Ilc2020MutationsKeepEveryGoodLine) {
  const std::string valid =
      Excerpt(SharedDataPath(
                  "real/ilc2020_msft/data/site1/F1/path_data_files/5dd9ef829191710006b5707a.txt"),
              kExcerptLines);
  const long long start_ms = 1574561832944LL;  // the startTime header of this trace
  Format fmt{"ilc2020", '\t', [](const std::string& l) { return !l.empty() && l[0] != '#'; },
             [start_ms](const std::string& l) -> Key {
               const std::vector<std::string> f = Split(l, '\t');
               const double t = static_cast<double>(std::atoll(f[0].c_str()) - start_ms) / 1000.0;
               if (f[1] == "TYPE_ACCELEROMETER") return {"acc", t, Num(f[2]), Num(f[3]), Num(f[4])};
               if (f[1] == "TYPE_GYROSCOPE") return {"gyro", t, Num(f[2]), Num(f[3]), Num(f[4])};
               if (f[1] == "TYPE_MAGNETIC_FIELD")
                 return {"mag", t, Num(f[2]), Num(f[3]), Num(f[4])};
               if (f[1] == "TYPE_MAGNETIC_FIELD_UNCALIBRATED")
                 return {"mag_raw", t, Num(f[2]), Num(f[3]), Num(f[4])};
               if (f[1] == "TYPE_ROTATION_VECTOR")
                 return {"orient", t, Num(f[2]), Num(f[3]), Num(f[4])};
               return {};
             },
             [](const SensorLog& log) { return Vec3Keys(log, true); }};
  RunProperty(fmt, valid, 3);
}

TEST(LogFuzzTest, ArbitraryBytesNeverCrashAnyReader) {
  // Mutations anywhere, header lines included, and random binary files: a
  // reader may refuse the file (InputError) but nothing else.
  std::mt19937 rng(99);
  const std::string csv_path = ScratchPath("fuzz_any_source.csv");
  WriteMagmapCsv(RandomLog(5, 60), csv_path);
  const std::vector<std::string> sources = {
      ReadText(csv_path),
      Excerpt(
          SharedDataPath("real/ipin2023_t3/logfiles/IPIN2023_T3_TrainingTrial21_repetition01.txt"),
          300),
      Excerpt(SharedDataPath(
                  "real/ilc2020_msft/data/site1/F1/path_data_files/5dd9ef979191710006b57086.txt"),
              300)};
  for (int round = 0; round < 150; ++round) {
    std::string text;
    if (round % 10 == 9) {
      std::uniform_int_distribution<int> byte(0, 255);
      for (int i = 0; i < 4000; ++i) text += static_cast<char>(byte(rng));
    } else {
      for (const std::string& l : Lines(sources[round % 3])) {
        text += (std::bernoulli_distribution(0.1)(rng) ? Mutate(l, rng, ',') : l) + "\n";
      }
    }
    const std::string path = WriteScratch("fuzz_any" + std::to_string(round), text);
    for (LogFormat f :
         {LogFormat::kAuto, LogFormat::kMagmapCsv, LogFormat::kIpin, LogFormat::kIlc2020}) {
      for (bool strict : {false, true}) {
        ReadOptions o;
        o.format = f;
        o.strict = strict;
        try {
          (void)ReadLog(path, o);
        } catch (const InputError&) {
          // Refused with a message: fine.
        } catch (const std::exception& e) {
          FAIL() << "round " << round << " format " << LogFormatName(f) << ": " << e.what();
        }
      }
    }
  }
}

}  // namespace
}  // namespace magmap::test
