// The key and stamp of an episode-scoped message read straight from its CDR bytes, without
// decoding the rest: every such type begins `@key string episode_id; int64 sim_time_ns;`
// (interfaces/h2r.idl). For subscribers that decide from those two fields alone whether a
// sample is worth decoding (the renderer draws 15 of the simulator's 100 world states a
// second; the recorder's scene view is made at 10 Hz), and, for a CameraImage, the camera's
// name after them (the simulator learns how far the renderer has got from a 230 KB frame's
// header alone).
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

namespace cdr_peek_detail {

// Reads the leading members of a @final struct in place (4-byte encapsulation header, then
// XCDR1 or XCDR2 in either byte order). Each read returns false, and reads nothing more, when
// the bytes run out or a string is not a sound one.
class Cursor {
 public:
  explicit Cursor(std::span<const uint8_t> cdr) {
    if (cdr.size() < 4) return;
    const uint8_t id = cdr[1];
    if (cdr[0] != 0 || id > 0x09 || (id > 0x01 && id < 0x06)) return;
    big_endian_ = (id & 1) == 0;     // 0x00, 0x06, 0x08
    align8_ = id >= 0x06 ? 4 : 8;    // XCDR2: 8-byte members aligned to 4, not 8
    at_ = id >= 0x08 ? 4 : 0;        // delimited: a DHEADER before the members
    p_ = cdr.data() + 4;             // offsets are from here
    size_ = cdr.size() - 4;
    ok_ = at_ <= size_;
  }
  bool String(std::string_view* s) {
    uint32_t len = 0;
    if (!U32(&len)) return false;  // len includes the terminating NUL
    if (len == 0 || len > size_ - at_) return ok_ = false;
    const char* chars = reinterpret_cast<const char*>(p_ + at_);
    if (chars[len - 1] != '\0') return ok_ = false;
    *s = std::string_view(chars, len - 1);
    at_ += len;
    return true;
  }
  bool U32(uint32_t* v) {
    if (!Align(4) || 4 > size_ - at_) return ok_ = false;
    std::memcpy(v, p_ + at_, 4);
    if (big_endian_) *v = __builtin_bswap32(*v);
    at_ += 4;
    return true;
  }
  bool U64(uint64_t* v) {
    if (!Align(align8_) || 8 > size_ - at_) return ok_ = false;
    std::memcpy(v, p_ + at_, 8);
    if (big_endian_) *v = __builtin_bswap64(*v);
    at_ += 8;
    return true;
  }

 private:
  bool Align(size_t a) {
    if (!ok_) return false;
    at_ = (at_ + a - 1) / a * a;
    if (at_ > size_) ok_ = false;
    return ok_;
  }
  const uint8_t* p_ = nullptr;
  size_t size_ = 0;
  size_t at_ = 0;
  size_t align8_ = 8;
  bool big_endian_ = false;
  bool ok_ = false;
};

}  // namespace cdr_peek_detail

// The stamp of `cdr`, or nullopt when the bytes are too short or the string is not a sound one.
inline std::optional<CdrStamp> PeekStamp(std::span<const uint8_t> cdr) {
  cdr_peek_detail::Cursor c(cdr);
  CdrStamp stamp;
  uint64_t t = 0;
  if (!c.String(&stamp.episode_id) || !c.U64(&t)) return std::nullopt;
  stamp.sim_time_ns = static_cast<int64_t>(t);
  return stamp;
}

// The leading fields of a CameraImage (or a SegmentationImage): its stamp, `uint64 world_seq`
// and `string camera` ("robot" or "observer").
struct CdrCameraStamp {
  CdrStamp stamp;
  uint64_t world_seq = 0;
  std::string_view camera;  // points into the bytes peeked at
};

// The camera stamp of `cdr`, or nullopt as PeekStamp.
inline std::optional<CdrCameraStamp> PeekCameraStamp(std::span<const uint8_t> cdr) {
  cdr_peek_detail::Cursor c(cdr);
  CdrCameraStamp s;
  uint64_t t = 0;
  if (!c.String(&s.stamp.episode_id) || !c.U64(&t) || !c.U64(&s.world_seq) ||
      !c.String(&s.camera)) {
    return std::nullopt;
  }
  s.stamp.sim_time_ns = static_cast<int64_t>(t);
  return s;
}

}  // namespace h2r::bus
