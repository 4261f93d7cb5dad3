// `h2r recover`: turns a damaged or unfinished recording (e.g. a recorder killed with SIGKILL:
// no summary, no footer, a partly written chunk) into a valid, complete MCAP file.
//
// What is kept: every Schema, Channel, Metadata and Attachment record (CRC intact) outside
// chunks, every loose Message record, and every complete chunk whose CRC holds. The copy keeps
// the input's layout: schema and channel ids are the input's, a loose message stays a loose
// message, and each good input chunk becomes one output chunk (split only when larger than
// RecoverOptions::chunk_size), stored uncompressed when it was. Reading stops at the first record
// that runs past the end of the file, or at Data End.
//
// What is counted as lost, and how exactly:
//  * a complete chunk that fails its CRC or does not decode: exact when its Message Index records
//    follow it (they list every message), otherwise estimated as below;
//  * the truncated chunk at the tail: estimated. Its header gives the uncompressed size; the
//    readable prefix of its compressed bytes is decoded and its complete messages counted, and the
//    count is scaled up to the full uncompressed size (or, when nothing decodes, the size is
//    divided by the mean message record size of the kept data);
//  * a truncated loose Message record at the tail: exactly one.
//  Messages still in the writer's memory when it died (its open chunk) never reached the file and
//  cannot be seen; the writer bounds them to one chunk (WriterOptions::chunk_size).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mcap/status.h"
#include "mcap/types.h"

namespace h2r::recorder {

struct RecoverOptions {
  /// Compression of the output's compressed chunks; default: that of the first input chunk, else
  /// zstd. Input chunks stored uncompressed stay uncompressed.
  std::optional<mcap::Compression> compression;
  /// Largest output chunk (uncompressed bytes); a larger input chunk is split.
  uint64_t chunk_size = 4ull << 20;
};

struct RecoverResult {
  uint64_t messages_kept = 0;           ///< exact: messages written to the output
  uint64_t messages_lost_estimate = 0;  ///< see the header comment for what is exact
  bool lost_exact = true;               ///< false when any part of the loss is estimated
  uint64_t chunks_kept = 0;             ///< input chunks whose messages were kept
  uint64_t chunks_bad = 0;              ///< complete chunks dropped (CRC, decoding, malformed)
  uint64_t bytes_discarded = 0;         ///< input bytes not carried over (bad chunks, the tail)
  bool input_was_complete = false;      ///< the input's data section ended with Data End
  std::string tail;                     ///< what the end of the input looked like
  std::vector<std::string> notes;       ///< each dropped record, with its offset and why
  /// Ok when `out_path` holds a valid MCAP file; otherwise why no output could be written
  /// (unreadable input, bad magic or Header, output not writable).
  mcap::Status status;
};

/// Reads `in_path` (possibly truncated anywhere) and writes what can be saved to `out_path`
/// (which must differ from `in_path`).
RecoverResult Recover(const std::string& in_path, const std::string& out_path,
                      const RecoverOptions& options = {});

}  // namespace h2r::recorder
