// Format names, detection from content, the problem sink, ReadLog()'s
// dispatch to the per-format readers, and the file helpers the readers and
// writers share (whole-file reads, atomic writes).
#include "magmap/navcore/log_io.h"

#include <sys/mman.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "log_text.h"
#include "magmap/navcore/errors.h"
#include "readers.h"

namespace magmap {

const char* LogFormatName(LogFormat f) {
  switch (f) {
    case LogFormat::kAuto:
      return "auto";
    case LogFormat::kMagmapCsv:
      return "csv";
    case LogFormat::kIpin:
      return "ipin";
    case LogFormat::kIlc2020:
      return "ilc2020";
    case LogFormat::kNmea:
      return "nmea";
    case LogFormat::kGpx:
      return "gpx";
    case LogFormat::kColumns:
      return "columns";
  }
  return "auto";
}

LogFormat ParseLogFormat(const std::string& text, const std::string& field) {
  for (LogFormat f :
       {LogFormat::kAuto, LogFormat::kMagmapCsv, LogFormat::kIpin, LogFormat::kIlc2020,
        LogFormat::kNmea, LogFormat::kGpx, LogFormat::kColumns}) {
    if (text == LogFormatName(f)) return f;
  }
  // Accepted aliases.
  if (text == "magmap" || text == "magmap-csv") return LogFormat::kMagmapCsv;
  if (text == "getsensordata") return LogFormat::kIpin;
  if (text == "ilc") return LogFormat::kIlc2020;
  throw InputError(
      "", 0, field,
      "unknown log format '" + text + "' (one of auto, csv, ipin, ilc2020, nmea, gpx, columns)");
}

void ProblemSink::Report(std::size_t line, const std::string& field, const std::string& kind,
                         const std::string& message, std::size_t count) {
  if (strict_) throw InputError(file_, line, field, message);
  if (!out_->empty()) {
    LogProblem& last = out_->back();
    if (last.kind == kind && last.field == field && last.file == file_) {
      last.count += count;
      return;
    }
  }
  if (out_->size() >= kMaxEntries) {
    for (auto it = out_->rbegin(); it != out_->rend(); ++it) {
      if (it->kind == kind && it->field == field) {
        it->count += count;
        return;
      }
    }
    // A kind never seen before still gets its entry: the bound is on
    // repeats, and the set of (kind, field) pairs is small.
  }
  out_->push_back(LogProblem{file_, line, field, kind, message, count});
}

namespace {

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

bool IsUpperOrDigit(char c) { return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'); }

// "$GPGGA", "$GNRMC", ... (talker id of two letters, then GGA or RMC).
bool IsNmeaFixSentence(std::string_view line) {
  if (line.size() < 6 || line[0] != '$') return false;
  const std::string_view type = line.substr(3, 3);
  return type == "GGA" || type == "RMC";
}

}  // namespace

LogFormat DetectLogFormat(const std::string& path) {
  std::string head = internal::logtext::ReadFileHead(path, 16384);
  std::string_view text(head);
  // A UTF-8 byte-order mark says nothing about the format.
  if (StartsWith(text, "\xEF\xBB\xBF")) text.remove_prefix(3);
  std::size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return LogFormat::kAuto;
  const std::string_view body = text.substr(first);
  if (StartsWith(body, "# magmap-log")) return LogFormat::kMagmapCsv;
  if (StartsWith(body, "<?xml") || StartsWith(body, "<gpx")) return LogFormat::kGpx;
  // Line by line over the head: the first line that decides wins. The last
  // line of the head may be cut; it is still a valid prefix to look at.
  internal::logtext::LineReader lines(body);
  internal::logtext::TextLine line;
  while (lines.Next(&line)) {
    const std::string_view l = line.text;
    if (l.empty()) continue;
    if (StartsWith(l, "#\tstartTime") || l.find("\tTYPE_") != std::string_view::npos)
      return LogFormat::kIlc2020;
    if (l[0] == '%') return LogFormat::kIpin;  // GetSensorData header
    if (l.size() >= 5 && l[4] == ';' && IsUpperOrDigit(l[0]) && IsUpperOrDigit(l[1]) &&
        IsUpperOrDigit(l[2]) && IsUpperOrDigit(l[3]))
      return LogFormat::kIpin;
    if (IsNmeaFixSentence(l)) return LogFormat::kNmea;
    if (l[0] == '$') continue;  // other NMEA sentences before the first fix
    if (l[0] == '#') continue;  // comments of formats that allow them
    break;
  }
  return LogFormat::kAuto;
}

SensorLog ReadLog(const std::string& path, const ReadOptions& options) {
  LogFormat format = options.format;
  if (format == LogFormat::kAuto) {
    format = DetectLogFormat(path);
    if (format == LogFormat::kAuto) {
      throw InputError(path, 0, "format",
                       "cannot tell the log format from the content; give --format "
                       "(csv, ipin, ilc2020, nmea, gpx, or columns with --columns MAP)");
    }
  }
  SensorLog log;
  log.source_path = path;
  ProblemSink sink(path, options.strict, &log.problems);
  switch (format) {
    case LogFormat::kMagmapCsv:
      internal::ReadMagmapCsv(path, options, sink, log);
      break;
    case LogFormat::kIpin:
      internal::ReadIpin(path, options, sink, log);
      break;
    case LogFormat::kIlc2020:
      internal::ReadIlc2020(path, options, sink, log);
      break;
    case LogFormat::kNmea:
      internal::ReadNmea(path, options, sink, log);
      break;
    case LogFormat::kGpx:
      internal::ReadGpx(path, options, sink, log);
      break;
    case LogFormat::kColumns:
      internal::ReadColumns(path, options, sink, log);
      break;
    case LogFormat::kAuto:
      break;
  }
  if (log.format.empty()) log.format = LogFormatName(format);
  ValidateLog(log, sink, options);
  log.ShrinkToFit();
  return log;
}

namespace internal::logtext {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// Opens a file for reading; *size_bytes gets its size (0 when not a
// regular file, e.g. a pipe). A directory is refused here: fopen() accepts
// one and only the first read fails.
FilePtr OpenForReading(const std::string& path, std::size_t* size_bytes) {
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) throw InputError(path, 0, "", std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  *size_bytes = 0;
  if (fstat(fileno(f.get()), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw InputError(path, 0, "", "is a directory, not a log file");
    if (S_ISREG(st.st_mode)) *size_bytes = static_cast<std::size_t>(st.st_size);
  }
  return f;
}

}  // namespace

std::string ReadFileBytes(const std::string& path) {
  std::size_t size = 0;
  FilePtr f = OpenForReading(path, &size);
  // A regular file is read straight into place; a pipe in chunks.
  std::string data(size, '\0');
  std::size_t have = std::fread(data.data(), 1, size, f.get());
  data.resize(have);
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f.get())) > 0) data.append(buf, n);
  if (std::ferror(f.get())) {
    if (errno == EISDIR) throw InputError(path, 0, "", "is a directory, not a log file");
    throw RuntimeError(path + ": read failed: " + std::strerror(errno));
  }
  return data;
}

FileView::FileView(const std::string& path) {
  std::size_t size = 0;
  FilePtr f = OpenForReading(path, &size);
  if (size > 0) {
    void* p = mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fileno(f.get()), 0);
    if (p != MAP_FAILED) {
      map_ = p;
      map_size_ = size;
      view_ = std::string_view(static_cast<const char*>(p), size);
      return;
    }
  }
  // Not a regular file, empty, or not mappable: read it.
  f.reset();
  fallback_ = ReadFileBytes(path);
  view_ = fallback_;
}

FileView::~FileView() {
  if (map_ != nullptr) munmap(map_, map_size_);
}

std::string ReadFileHead(const std::string& path, std::size_t max_bytes) {
  std::size_t size = 0;
  FilePtr f = OpenForReading(path, &size);
  std::string data(max_bytes, '\0');
  const std::size_t n = std::fread(data.data(), 1, max_bytes, f.get());
  if (std::ferror(f.get())) {
    if (errno == EISDIR) throw InputError(path, 0, "", "is a directory, not a log file");
    throw RuntimeError(path + ": read failed: " + std::strerror(errno));
  }
  data.resize(n);
  return data;
}

std::string Excerpt(std::string_view s) {
  constexpr std::size_t kMaxChars = 24;
  std::string out;
  for (char c : s.substr(0, kMaxChars)) {
    const unsigned char u = static_cast<unsigned char>(c);
    out += (u >= 32 && u < 127) ? c : '?';
  }
  if (s.size() > kMaxChars) out += "...";
  return out;
}

std::string FormatTime(double t_s) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.4f s", t_s);
  return buf;
}

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) throw RuntimeError(tmp + ": cannot open for writing: " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw RuntimeError(tmp + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw RuntimeError(path + ": cannot rename the written file into place: " + why);
  }
}

}  // namespace internal::logtext
}  // namespace magmap
