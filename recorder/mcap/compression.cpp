#include "compression.h"

#include <lz4frame.h>
#include <zstd.h>

#include <cstring>
#include <optional>
#include <string>

#include "codec.h"

namespace h2r::mcap {

bool ParseCompression(std::string_view name, Compression* out) {
  if (name.empty()) return *out = Compression::kNone, true;
  if (name == "lz4") return *out = Compression::kLz4, true;
  if (name == "zstd") return *out = Compression::kZstd, true;
  return false;
}

Compressor::Compressor(Compression compression, int level)
    : compression_(compression), level_(level) {
  if (compression_ == Compression::kZstd) {
    zstd_ = ZSTD_createCCtx();
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zstd_), ZSTD_c_compressionLevel, level_);
    ZSTD_CCtx_setParameter(static_cast<ZSTD_CCtx*>(zstd_), ZSTD_c_contentSizeFlag, 1);
  } else if (compression_ == Compression::kLz4) {
    LZ4F_cctx* ctx = nullptr;
    if (!LZ4F_isError(LZ4F_createCompressionContext(&ctx, LZ4F_VERSION))) lz4_ = ctx;
  }
}

Compressor::~Compressor() {
  if (zstd_ != nullptr) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
  if (lz4_ != nullptr) LZ4F_freeCompressionContext(static_cast<LZ4F_cctx*>(lz4_));
}

Status Compressor::Compress(std::span<const uint8_t> in, std::vector<uint8_t>* out) {
  switch (compression_) {
    case Compression::kNone:
      out->assign(in.begin(), in.end());
      return Status::Ok();
    case Compression::kZstd: {
      if (zstd_ == nullptr) return Status(StatusCode::kIoError, "zstd: cannot create context");
      out->resize(ZSTD_compressBound(in.size()));
      const size_t n = ZSTD_compress2(static_cast<ZSTD_CCtx*>(zstd_), out->data(), out->size(),
                                      in.data(), in.size());
      if (ZSTD_isError(n)) {
        return Status(StatusCode::kIoError, std::string("zstd: ") + ZSTD_getErrorName(n));
      }
      out->resize(n);
      return Status::Ok();
    }
    case Compression::kLz4: {
      if (lz4_ == nullptr) return Status(StatusCode::kIoError, "lz4: cannot create context");
      LZ4F_preferences_t prefs;
      std::memset(&prefs, 0, sizeof(prefs));
      prefs.compressionLevel = level_;
      prefs.frameInfo.contentSize = in.size();
      prefs.frameInfo.blockSizeID = LZ4F_max4MB;
      // One frame: header, the data (up to 4 MiB blocks), end mark; reusing the context.
      auto* ctx = static_cast<LZ4F_cctx*>(lz4_);
      out->resize(LZ4F_HEADER_SIZE_MAX + LZ4F_compressBound(in.size(), &prefs) + 8);
      size_t n = LZ4F_compressBegin(ctx, out->data(), out->size(), &prefs);
      if (!LZ4F_isError(n)) {
        const size_t m = LZ4F_compressUpdate(ctx, out->data() + n, out->size() - n, in.data(),
                                             in.size(), nullptr);
        n = LZ4F_isError(m) ? m : n + m;
      }
      if (!LZ4F_isError(n)) {
        const size_t m = LZ4F_compressEnd(ctx, out->data() + n, out->size() - n, nullptr);
        n = LZ4F_isError(m) ? m : n + m;
      }
      if (LZ4F_isError(n)) {
        return Status(StatusCode::kIoError, std::string("lz4: ") + LZ4F_getErrorName(n));
      }
      out->resize(n);
      return Status::Ok();
    }
  }
  return Status(StatusCode::kInvalidArgument, "unknown compression");
}

namespace {

// Streams an LZ4 frame into `out`; returns bytes produced, or sets *error.
size_t Lz4Decode(std::span<const uint8_t> in, std::span<uint8_t> out, std::string* error,
                 bool* complete) {
  LZ4F_dctx* ctx = nullptr;
  *complete = false;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
    *error = "cannot create LZ4 context";
    return 0;
  }
  size_t in_pos = 0;
  size_t out_pos = 0;
  while (in_pos < in.size()) {
    size_t src_size = in.size() - in_pos;
    size_t dst_size = out.size() - out_pos;
    const size_t hint = LZ4F_decompress(ctx, out.data() + out_pos, &dst_size, in.data() + in_pos,
                                        &src_size, nullptr);
    if (LZ4F_isError(hint)) {
      *error = LZ4F_getErrorName(hint);
      break;
    }
    in_pos += src_size;
    out_pos += dst_size;
    if (hint == 0) {
      *complete = true;
      break;
    }
    if (src_size == 0 && dst_size == 0) {
      // No progress: the output is full but the frame wants to write more.
      *error = "decoded data exceeds the chunk's uncompressed_size";
      break;
    }
  }
  LZ4F_freeDecompressionContext(ctx);
  return out_pos;
}

// Streams zstd frames into `out`; returns bytes produced, or sets *error.
size_t ZstdDecode(std::span<const uint8_t> in, std::span<uint8_t> out, std::string* error,
                  bool* complete) {
  ZSTD_DStream* ctx = ZSTD_createDStream();
  *complete = false;
  if (ctx == nullptr) {
    *error = "cannot create zstd context";
    return 0;
  }
  ZSTD_inBuffer src{in.data(), in.size(), 0};
  ZSTD_outBuffer dst{out.data(), out.size(), 0};
  while (src.pos < src.size) {
    const size_t prev_in = src.pos;
    const size_t prev_out = dst.pos;
    const size_t r = ZSTD_decompressStream(ctx, &dst, &src);
    if (ZSTD_isError(r)) {
      *error = ZSTD_getErrorName(r);
      break;
    }
    if (r == 0) *complete = src.pos == src.size;
    if (src.pos == prev_in && dst.pos == prev_out) {
      *error = "decoded data exceeds the chunk's uncompressed_size";
      break;
    }
  }
  ZSTD_freeDStream(ctx);
  return dst.pos;
}

}  // namespace

namespace {

// Sum of the content sizes the zstd frames in `in` declare; nullopt when a frame does not
// declare one; sets *corrupt when the frames cannot be walked.
std::optional<uint64_t> ZstdDeclaredSize(std::span<const uint8_t> in, bool* corrupt) {
  *corrupt = false;
  uint64_t total = 0;
  size_t pos = 0;
  while (pos < in.size()) {
    const unsigned long long size = ZSTD_getFrameContentSize(in.data() + pos, in.size() - pos);
    if (size == ZSTD_CONTENTSIZE_ERROR) {
      *corrupt = true;
      return std::nullopt;
    }
    if (size == ZSTD_CONTENTSIZE_UNKNOWN) return std::nullopt;
    const size_t frame = ZSTD_findFrameCompressedSize(in.data() + pos, in.size() - pos);
    if (ZSTD_isError(frame) || frame == 0) {
      *corrupt = true;
      return std::nullopt;
    }
    total += size;
    pos += frame;
  }
  return total;
}

}  // namespace

uint64_t MaxDecodedSize(std::string_view compression, std::span<const uint8_t> in) {
  Compression c;
  if (!ParseCompression(compression, &c)) return 0;
  switch (c) {
    case Compression::kNone:
      return in.size();
    case Compression::kLz4:
      return 255ull * in.size() + 65536;
    case Compression::kZstd: {
      bool corrupt = false;
      if (auto declared = ZstdDeclaredSize(in, &corrupt)) return *declared;
      return 65536ull * in.size() + 65536;
    }
  }
  return 0;
}

Status CheckUncompressedSize(std::string_view compression, std::span<const uint8_t> in,
                             uint64_t claimed, ByteOffset at) {
  Compression c;
  if (!ParseCompression(compression, &c)) {
    return Status(StatusCode::kUnsupportedCompression,
                  AtOffset(at) + "chunk compression '" + std::string(compression) +
                      "' is not supported (known: '', 'lz4', 'zstd')");
  }
  if (c == Compression::kZstd) {
    bool corrupt = false;
    const std::optional<uint64_t> declared = ZstdDeclaredSize(in, &corrupt);
    if (corrupt) {
      return Status(StatusCode::kDecompressionFailed,
                    AtOffset(at) + "zstd chunk: the records are not valid zstd frames");
    }
    if (declared && *declared != claimed) {
      return Status(StatusCode::kMalformed, AtOffset(at) + "chunk uncompressed_size " +
                                                std::to_string(claimed) + " differs from the " +
                                                std::to_string(*declared) +
                                                " bytes its zstd frames declare");
    }
  }
  const uint64_t bound = MaxDecodedSize(compression, in);
  if (claimed > bound) {
    return Status(
        StatusCode::kMalformed,
        AtOffset(at) + "chunk uncompressed_size " + std::to_string(claimed) +
            " is impossible for " + std::to_string(in.size()) + " bytes of " +
            (compression.empty() ? std::string("uncompressed") : std::string(compression)) +
            " records (at most " + std::to_string(bound) + ")");
  }
  return Status::Ok();
}

Status Decompress(std::string_view compression, std::span<const uint8_t> in, std::span<uint8_t> out,
                  ByteOffset at) {
  Compression c;
  if (!ParseCompression(compression, &c)) {
    return Status(StatusCode::kUnsupportedCompression,
                  AtOffset(at) + "chunk compression '" + std::string(compression) +
                      "' is not supported (known: '', 'lz4', 'zstd')");
  }
  std::string error;
  bool complete = false;
  size_t produced = 0;
  switch (c) {
    case Compression::kNone:
      if (in.size() != out.size()) {
        return Status(StatusCode::kMalformed,
                      AtOffset(at) + "uncompressed chunk holds " + std::to_string(in.size()) +
                          " bytes but uncompressed_size says " + std::to_string(out.size()));
      }
      if (!in.empty()) std::memcpy(out.data(), in.data(), in.size());
      return Status::Ok();
    case Compression::kLz4:
      produced = Lz4Decode(in, out, &error, &complete);
      break;
    case Compression::kZstd:
      produced = ZstdDecode(in, out, &error, &complete);
      break;
  }
  if (!error.empty()) {
    return Status(StatusCode::kDecompressionFailed,
                  AtOffset(at) + std::string(compression) + " chunk: " + error);
  }
  if (!complete || produced != out.size()) {
    return Status(StatusCode::kDecompressionFailed,
                  AtOffset(at) + std::string(compression) + " chunk decoded to " +
                      std::to_string(produced) + " bytes" +
                      (complete ? "" : " (incomplete frame)") + " but uncompressed_size says " +
                      std::to_string(out.size()));
  }
  return Status::Ok();
}

size_t DecompressPrefix(std::string_view compression, std::span<const uint8_t> in,
                        std::span<uint8_t> out) {
  Compression c;
  if (!ParseCompression(compression, &c)) return 0;
  std::string error;
  bool complete = false;
  switch (c) {
    case Compression::kNone: {
      const size_t n = std::min(in.size(), out.size());
      if (n > 0) std::memcpy(out.data(), in.data(), n);
      return n;
    }
    case Compression::kLz4:
      return Lz4Decode(in, out, &error, &complete);
    case Compression::kZstd:
      return ZstdDecode(in, out, &error, &complete);
  }
  return 0;
}

}  // namespace h2r::mcap
