// A plain XCDR1 little-endian writer (encapsulation 00 01) for the foxglove types of
// interfaces/foxglove.idl, which are not DDS topics and so have no idlc serializer. Alignment
// is that of CDR version 1: every primitive to its own size, counted from the first byte after
// the 4-byte encapsulation header; strings are a uint32 length (the NUL included), the bytes
// and a NUL; sequences a uint32 element count, then the elements; enums a uint32.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <vector>

namespace h2r::foxglove {

class CdrWriter final {
 public:
  CdrWriter() : bytes_{0x00, 0x01, 0x00, 0x00} {}

  void U8(uint8_t v) { Put(&v, 1); }
  void Bool(bool v) { U8(v ? 1 : 0); }
  void U32(uint32_t v) { Put(&v, 4); }
  void I32(int32_t v) { Put(&v, 4); }
  void F64(double v) { Put(&v, 8); }
  void String(std::string_view s) {
    U32(static_cast<uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void Bytes(std::span<const uint8_t> data) {
    U32(static_cast<uint32_t>(data.size()));
    bytes_.insert(bytes_.end(), data.begin(), data.end());
  }
  /// The message: header and payload, padded to a multiple of 4 (the header's last byte says
  /// how many padding bytes there are, as Cyclone writes it).
  std::vector<uint8_t> Finish() && {
    const size_t padding = (4 - (bytes_.size() - 4) % 4) % 4;
    bytes_.resize(bytes_.size() + padding, 0);
    bytes_[3] = static_cast<uint8_t>(padding);
    return std::move(bytes_);
  }

 private:
  void Put(const void* v, size_t n) {
    const size_t offset = bytes_.size() - 4;
    bytes_.resize(bytes_.size() + (n - offset % n) % n, 0);
    const size_t at = bytes_.size();
    bytes_.resize(at + n);
    std::memcpy(bytes_.data() + at, v, n);
  }

  std::vector<uint8_t> bytes_;
};

}  // namespace h2r::foxglove
