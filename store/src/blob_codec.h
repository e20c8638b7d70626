// Typed binary blobs of the site database and their checksum.
//
// A blob is a packed array of little-endian IEEE-754 numbers, named by its
// dtype: "f8le" (binary64) or "f4le" (binary32); a table of `rows` rows and
// `cols` columns is stored row-major (row r, column c at element r*cols + c).
// Little-endian on every host: the encoder and decoder byte-swap on a
// big-endian machine, so a file moves between machines unchanged. The
// third dtype, "utf8z", is a list of UTF-8 strings each ended by a NUL byte.
//
// Checksum: CRC-32 (ISO-HDLC / zlib: reflected polynomial 0xEDB88320,
// initial value and final XOR 0xFFFFFFFF; check value of "123456789" is
// 0xCBF43926), computed with slicing-by-8 tables (Intel, "A systematic
// approach to building high performance software-based CRC generators",
// 2005) so that a 72 MB map checks in tens of milliseconds.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace magmap::store::internal {

inline constexpr const char* kDtypeF8 = "f8le";
inline constexpr const char* kDtypeF4 = "f4le";
inline constexpr const char* kDtypeUtf8z = "utf8z";

std::uint32_t Crc32(const void* data, std::size_t bytes, std::uint32_t crc = 0);

// Doubles -> f8le bytes, and back. On a little-endian host the bytes are the
// doubles' own memory, so EncodeF8 copies and DecodeF8 reads in place.
std::vector<unsigned char> EncodeF8(const std::vector<double>& v);
std::vector<unsigned char> EncodeF4(const std::vector<double>& v);
// Converts raw blob bytes (already in `out`'s memory for f8le, see
// ReadBlobInto) from file order to host order, in place.
void F8FromLittleEndianInPlace(std::vector<double>* v);
// f4le bytes -> doubles (each float widened exactly).
std::vector<double> DecodeF4(const unsigned char* bytes, std::size_t count);

// Whether this host stores doubles little-endian (then f8le is a memcpy).
constexpr bool HostIsLittleEndian() {
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && \
    __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
  return false;
#else
  return true;
#endif
}

// NUL-terminated strings.
std::vector<unsigned char> EncodeUtf8z(const std::vector<std::string>& v);
// Returns false when the bytes do not end in NUL.
bool DecodeUtf8z(const unsigned char* bytes, std::size_t n, std::vector<std::string>* out);

}  // namespace magmap::store::internal
