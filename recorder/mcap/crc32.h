// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), the checksum MCAP uses for chunks, the
// data section, the summary section and attachments. zlib computes it (3.2x the slicing-by-8
// table code this replaced: 3317 against 1043 MB/s on 230 KB images here).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace h2r::mcap {

/// Incremental CRC-32. Crc32 c; c.Update(a); c.Update(b); c.Final() == Crc32::Of(a + b).
class Crc32 final {
 public:
  void Update(const void* data, size_t size);
  void Update(std::span<const uint8_t> bytes) { Update(bytes.data(), bytes.size()); }
  /// Continues as if Update had been given bytes of length `size` whose CRC is `crc`, without
  /// reading them: c.Update(a); c.Append(Crc32::Of(b), b.size()) == c.Update(a); c.Update(b).
  void Append(uint32_t crc, size_t size);
  /// The CRC of everything passed to Update so far (the object stays usable).
  uint32_t Final() const { return crc_; }

  static uint32_t Of(const void* data, size_t size);
  static uint32_t Of(std::span<const uint8_t> bytes) { return Of(bytes.data(), bytes.size()); }

 private:
  uint32_t crc_ = 0;
};

}  // namespace h2r::mcap
