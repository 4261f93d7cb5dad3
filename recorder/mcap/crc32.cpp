#include "crc32.h"

#include <zlib.h>

namespace h2r::mcap {

void Crc32::Update(const void* data, size_t size) {
  crc_ = static_cast<uint32_t>(crc32_z(crc_, static_cast<const Bytef*>(data), size));
}

void Crc32::Append(uint32_t crc, size_t size) {
  crc_ = static_cast<uint32_t>(crc32_combine64(crc_, crc, static_cast<z_off64_t>(size)));
}

uint32_t Crc32::Of(const void* data, size_t size) {
  Crc32 crc;
  crc.Update(data, size);
  return crc.Final();
}

}  // namespace h2r::mcap
