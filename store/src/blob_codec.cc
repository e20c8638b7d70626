#include "blob_codec.h"

#include <array>
#include <cstring>

namespace magmap::store::internal {
namespace {

using Tables = std::array<std::array<std::uint32_t, 256>, 8>;

Tables MakeTables() {
  Tables t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    t[0][i] = c;
  }
  for (std::uint32_t i = 0; i < 256; ++i)
    for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xffu];
  return t;
}

const Tables& CrcTables() {
  static const Tables t = MakeTables();
  return t;
}

std::uint64_t Swap64(std::uint64_t x) { return __builtin_bswap64(x); }
std::uint32_t Swap32(std::uint32_t x) { return __builtin_bswap32(x); }

}  // namespace

std::uint32_t Crc32(const void* data, std::size_t bytes, std::uint32_t crc) {
  const Tables& t = CrcTables();
  const unsigned char* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  // Slicing-by-8 reads 8 bytes as two little-endian words; on a big-endian
  // host fall through to the byte loop.
  if (HostIsLittleEndian()) {
    while (bytes >= 8) {
      std::uint32_t lo, hi;
      std::memcpy(&lo, p, 4);
      std::memcpy(&hi, p + 4, 4);
      lo ^= crc;
      crc = t[7][lo & 0xff] ^ t[6][(lo >> 8) & 0xff] ^ t[5][(lo >> 16) & 0xff] ^ t[4][lo >> 24] ^
            t[3][hi & 0xff] ^ t[2][(hi >> 8) & 0xff] ^ t[1][(hi >> 16) & 0xff] ^ t[0][hi >> 24];
      p += 8;
      bytes -= 8;
    }
  }
  while (bytes-- > 0) crc = (crc >> 8) ^ t[0][(crc ^ *p++) & 0xff];
  return ~crc;
}

std::vector<unsigned char> EncodeF8(const std::vector<double>& v) {
  std::vector<unsigned char> out(v.size() * 8);
  if (!v.empty()) std::memcpy(out.data(), v.data(), out.size());
  if (!HostIsLittleEndian()) {
    for (std::size_t i = 0; i < v.size(); ++i) {
      std::uint64_t x;
      std::memcpy(&x, out.data() + 8 * i, 8);
      x = Swap64(x);
      std::memcpy(out.data() + 8 * i, &x, 8);
    }
  }
  return out;
}

std::vector<unsigned char> EncodeF4(const std::vector<double>& v) {
  std::vector<unsigned char> out(v.size() * 4);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const float f = static_cast<float>(v[i]);
    std::uint32_t x;
    std::memcpy(&x, &f, 4);
    if (!HostIsLittleEndian()) x = Swap32(x);
    std::memcpy(out.data() + 4 * i, &x, 4);
  }
  return out;
}

void F8FromLittleEndianInPlace(std::vector<double>* v) {
  if (HostIsLittleEndian()) return;
  for (double& d : *v) {
    std::uint64_t x;
    std::memcpy(&x, &d, 8);
    x = Swap64(x);
    std::memcpy(&d, &x, 8);
  }
}

std::vector<double> DecodeF4(const unsigned char* bytes, std::size_t count) {
  std::vector<double> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    std::uint32_t x;
    std::memcpy(&x, bytes + 4 * i, 4);
    if (!HostIsLittleEndian()) x = Swap32(x);
    float f;
    std::memcpy(&f, &x, 4);
    out[i] = f;
  }
  return out;
}

std::vector<unsigned char> EncodeUtf8z(const std::vector<std::string>& v) {
  std::vector<unsigned char> out;
  for (const std::string& s : v) {
    // A NUL inside a string would split it in two on reading: drop it (text
    // read from log files has none).
    for (char c : s)
      if (c != '\0') out.push_back(static_cast<unsigned char>(c));
    out.push_back(0);
  }
  return out;
}

bool DecodeUtf8z(const unsigned char* bytes, std::size_t n, std::vector<std::string>* out) {
  out->clear();
  if (n > 0 && bytes[n - 1] != 0) return false;
  std::size_t start = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (bytes[i] == 0) {
      out->emplace_back(reinterpret_cast<const char*>(bytes + start), i - start);
      start = i + 1;
    }
  }
  return true;
}

}  // namespace magmap::store::internal
