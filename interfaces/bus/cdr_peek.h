// The key and stamp of an episode-scoped message read straight from its CDR bytes, without
// decoding the rest: every such type begins `@key string episode_id; int64 sim_time_ns;`
// (interfaces/h2r.idl). For subscribers that decide from those two fields alone whether a
// sample is worth decoding (the renderer draws 15 of the simulator's 100 world states a
// second; the recorder's scene view is made at 10 Hz).
#pragma once

#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string_view>

namespace h2r::bus {

struct CdrStamp {
  std::string_view episode_id;  // points into the bytes peeked at
  int64_t sim_time_ns = 0;
};

// The stamp of `cdr` (4-byte encapsulation header, then XCDR1 or XCDR2 in either byte order),
// or nullopt when the bytes are too short or the string is not a sound one.
inline std::optional<CdrStamp> PeekStamp(std::span<const uint8_t> cdr) {
  if (cdr.size() < 4) return std::nullopt;
  const uint8_t id = cdr[1];
  if (cdr[0] != 0 || id > 0x09 || (id > 0x01 && id < 0x06)) return std::nullopt;
  const bool big_endian = (id & 1) == 0;         // 0x00, 0x06, 0x08
  const bool xcdr2 = id >= 0x06;                 // 8-byte members aligned to 4, not 8
  const size_t body = id >= 0x08 ? 4 : 0;        // delimited: a DHEADER before the members
  const uint8_t* p = cdr.data() + 4;             // offsets below are from here
  const size_t size = cdr.size() - 4;
  auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, p + at, 4);
    return big_endian ? __builtin_bswap32(v) : v;
  };
  if (body + 4 > size) return std::nullopt;
  const uint32_t len = u32(body);  // includes the terminating NUL
  if (len == 0 || len > size - body - 4) return std::nullopt;
  const char* chars = reinterpret_cast<const char*>(p + body + 4);
  if (chars[len - 1] != '\0') return std::nullopt;
  const size_t align = xcdr2 ? 4 : 8;
  const size_t at = (body + 4 + len + align - 1) / align * align;
  if (at + 8 > size) return std::nullopt;
  uint64_t t;
  std::memcpy(&t, p + at, 8);
  if (big_endian) t = __builtin_bswap64(t);
  CdrStamp stamp;
  stamp.episode_id = std::string_view(chars, len - 1);
  stamp.sim_time_ns = static_cast<int64_t>(t);
  return stamp;
}

}  // namespace h2r::bus
