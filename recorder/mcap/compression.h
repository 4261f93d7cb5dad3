// Chunk compression codecs: zstd and LZ4 (frame format), as the MCAP spec names them.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "status.h"
#include "types.h"

namespace h2r::mcap {

/// Reusable compression contexts for one writer thread.
class Compressor final {
 public:
  /// `level`: zstd level (1 fast .. 19; negative = faster still), or LZ4 frame level (0 fast,
  /// 3..12 high compression). Ignored for kNone.
  Compressor(Compression compression, int level);
  ~Compressor();
  Compressor(const Compressor&) = delete;
  Compressor& operator=(const Compressor&) = delete;

  /// Replaces `out` with the compressed form of `in`.
  Status Compress(std::span<const uint8_t> in, std::vector<uint8_t>* out);
  Compression compression() const { return compression_; }

 private:
  Compression compression_;
  int level_;
  void* zstd_ = nullptr;  // ZSTD_CCtx*
  void* lz4_ = nullptr;   // LZ4F_cctx*
};

/// Parses "", "lz4", "zstd"; false for anything else.
bool ParseCompression(std::string_view name, Compression* out);

/// Checks, before anything is allocated, that `claimed` (a chunk's uncompressed_size) is possible
/// for `in`: it must equal the size the zstd frames declare when they declare one, and it must not
/// exceed what the format can expand `in` to (LZ4: 255:1; zstd without declared sizes: 2^16:1).
/// Guards against corrupt lengths that would otherwise cost a huge allocation.
Status CheckUncompressedSize(std::string_view compression, std::span<const uint8_t> in,
                             uint64_t claimed, ByteOffset at);

/// The most bytes `in` can decode to under `compression` (an upper bound).
uint64_t MaxDecodedSize(std::string_view compression, std::span<const uint8_t> in);

/// Decompresses a whole chunk's records into `out`, which must be exactly `out.size()` bytes
/// (the chunk's uncompressed_size) when decoded. `at` names the chunk's file offset in errors.
Status Decompress(std::string_view compression, std::span<const uint8_t> in, std::span<uint8_t> out,
                  ByteOffset at);

/// Decodes as much of a (possibly truncated) compressed stream as possible into `out` (at most
/// out.size() bytes); returns the number of bytes produced. Used to estimate what a truncated
/// chunk held. Never fails: corrupt input just stops the decoding.
size_t DecompressPrefix(std::string_view compression, std::span<const uint8_t> in,
                        std::span<uint8_t> out);

}  // namespace h2r::mcap
