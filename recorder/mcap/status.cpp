#include "status.h"

namespace h2r::mcap {

const char* Name(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "invalid argument";
    case StatusCode::kIoError:
      return "I/O error";
    case StatusCode::kNotOpen:
      return "not open";
    case StatusCode::kBadMagic:
      return "bad magic";
    case StatusCode::kTruncated:
      return "truncated";
    case StatusCode::kMalformed:
      return "malformed";
    case StatusCode::kCrcMismatch:
      return "CRC mismatch";
    case StatusCode::kUnsupportedCompression:
      return "unsupported compression";
    case StatusCode::kDecompressionFailed:
      return "decompression failed";
    case StatusCode::kTooLarge:
      return "too large";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(Name(code_)) + ": " + message_;
}

}  // namespace h2r::mcap
