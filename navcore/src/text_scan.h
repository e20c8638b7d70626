// Private: the small text-scanning tools the line-oriented readers share
// (NMEA, GPX, column maps): reading a whole file, walking its lines, and
// parsing one numeric field strictly.
//
// Strict means: the whole field must be the number (no trailing text, no
// empty field), and NaN or infinity written in the file is told apart from
// text that is not a number at all, so the reader can report each as its own
// kind of problem. std::from_chars is used because it neither allocates nor
// depends on the locale (strtod reads "1,5" differently under a German
// locale), and it is several times faster than a stream.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>

#include "log_text.h"
#include "magmap/navcore/errors.h"

namespace magmap::internal {

// Reads the file at `path` into memory. Throws InputError naming the file
// when it cannot be opened (a wrong path given by the user), RuntimeError
// when the read fails part way.
// One read into a buffer of the file's size (log_text.h), no stream copies.
inline std::string ReadTextFile(const std::string& path) { return logtext::ReadFileBytes(path); }

// Walks the lines of a text buffer: LF or CRLF endings, the last line with
// or without an ending. Line numbers are 1-based.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : text_(text) {}
  // Sets *line to the next line without its ending; false at the end.
  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const char* begin = text_.data() + pos_;
    const void* nl = std::memchr(begin, '\n', text_.size() - pos_);
    std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - begin)
                         : text_.size() - pos_;
    pos_ += len + (nl ? 1 : 0);
    unterminated_ = nl == nullptr;
    if (len > 0 && begin[len - 1] == '\r') --len;
    *line = std::string_view(begin, len);
    ++line_number_;
    return true;
  }
  std::size_t line_number() const { return line_number_; }
  // Whether the line last returned ends the file without a newline (a file
  // cut off while it was written, when that line is also bad).
  bool unterminated() const { return unterminated_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
  bool unterminated_ = false;
};

inline std::string_view Trim(std::string_view s) {
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

enum class NumberStatus {
  kOk,
  kEmpty,      // the field is empty (after trimming)
  kNotFinite,  // the file wrote NaN or infinity
  kMalformed,  // not a number, or trailing text after it
};

// Parses the whole of `field` (surrounding blanks allowed) as a decimal
// floating-point number; a leading '+' is accepted.
inline NumberStatus ParseDouble(std::string_view field, double* out) {
  field = Trim(field);
  if (field.empty()) return NumberStatus::kEmpty;
  if (field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return NumberStatus::kMalformed;
  const char* end = field.data() + field.size();
  const std::from_chars_result r = std::from_chars(field.data(), end, *out);
  if (r.ec == std::errc::result_out_of_range) return NumberStatus::kNotFinite;
  if (r.ec != std::errc() || r.ptr != end) return NumberStatus::kMalformed;
  if (!std::isfinite(*out)) return NumberStatus::kNotFinite;
  return NumberStatus::kOk;
}

// Parses the whole of `field` as a decimal integer (a leading '+' accepted).
inline NumberStatus ParseInt64(std::string_view field, std::int64_t* out) {
  field = Trim(field);
  if (field.empty()) return NumberStatus::kEmpty;
  if (field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return NumberStatus::kMalformed;
  const char* end = field.data() + field.size();
  const std::from_chars_result r = std::from_chars(field.data(), end, *out);
  if (r.ec != std::errc() || r.ptr != end) return NumberStatus::kMalformed;
  return NumberStatus::kOk;
}

// A short, printable rendering of a field for a problem message (control
// bytes replaced, long text cut), so binary junk never reaches the terminal.
inline std::string Quote(std::string_view s) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

}  // namespace magmap::internal
