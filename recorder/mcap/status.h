// A small status type for the MCAP library: every I/O or format error comes back as a Status that
// says what was wrong and, for a format error, at which byte offset of the file.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace h2r::mcap {

/// What kind of failure a Status reports.
enum class StatusCode {
  kOk = 0,
  kInvalidArgument,         ///< the caller passed something the API does not accept
  kIoError,                 ///< open/read/write/close failed; the message carries errno text
  kNotOpen,                 ///< the writer or reader is closed
  kBadMagic,                ///< the leading or trailing magic bytes are wrong
  kTruncated,               ///< a record or field runs past the end of the file or of its parent
  kMalformed,               ///< a field holds an impossible value (length, opcode, reference)
  kCrcMismatch,             ///< a stored CRC does not match the bytes it covers
  kUnsupportedCompression,  ///< a chunk names a compression this library cannot decode
  kDecompressionFailed,     ///< the compressed bytes of a chunk do not decode to its stated size
  kTooLarge,                ///< a length exceeds a configured safety limit
};

/// Name of a code, e.g. "crc mismatch".
const char* Name(StatusCode code);

/// The outcome of an operation: ok, or a code with a human-readable message.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  /// The message alone, e.g. "offset 1234: chunk CRC mismatch (stored 0x1, computed 0x2)".
  const std::string& message() const { return message_; }
  /// "ok", or "<code name>: <message>".
  std::string ToString() const;

  /// Marks a status as deliberately ignored.
  void IgnoreError() const {}

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

/// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}          // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}  // NOLINT: implicit by design

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  /// The value; only valid when ok().
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace h2r::mcap
