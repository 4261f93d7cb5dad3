// The model file: a versioned, checksummed binary checkpoint.
//
// Layout (little-endian):
//   magic            8 bytes  "H2RATMDL"
//   format_version   u32      kCheckpointVersion
//   payload_size     u64      bytes of payload that follow
//   payload:
//     hyper-parameters  u32 count, then (name: u16 length + bytes, value: i32) in Architecture order
//     vocabulary        u32 count, then words (u16 length + bytes)
//     tensors           u32 count, then (name, rows: u32, cols: u32, rows*cols f32)
//     notes             u32 length + bytes (free text: how it was trained)
//   checksum         u64      FNV-1a 64 over the payload bytes
// Loading refuses any mismatch with a message naming the field, the expected and found value.
#pragma once

#include <cstdint>
#include <string>

#include "model/network.h"
#include "model/tokenizer.h"

namespace h2r::model {

// Written: 4 (added the target layer's bilinear match a3_wb). Read: 1 to 4 (a version 3 file
// has no a3_wb, a version 2 file no target layer, a version 1 file also conv1_stride 1).
inline constexpr uint32_t kCheckpointVersion = 4;

struct Checkpoint {
  Architecture arch;
  Vocabulary vocab;
  Params<float> params;
  std::string notes;
  uint32_t format_version = kCheckpointVersion;  // of the file it was read from (saved: current)
};

// FNV-1a 64-bit hash of `size` bytes, continuing from `hash`.
uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash = 0xcbf29ce484222325ULL);

// Serialises a checkpoint; also returns the payload checksum through *checksum if not null.
std::string SerializeCheckpoint(const Checkpoint& c, uint64_t* checksum = nullptr);
// Parses bytes produced by SerializeCheckpoint. `source` names the bytes in error messages.
bool ParseCheckpoint(const std::string& bytes, const std::string& source, Checkpoint* out,
                     uint64_t* checksum, std::string* error);

bool SaveCheckpoint(const std::string& path, const Checkpoint& c, std::string* error);
bool LoadCheckpoint(const std::string& path, Checkpoint* out, uint64_t* checksum,
                    std::string* error);

}  // namespace h2r::model
