// Bodies of the fuzz targets, shared by the libFuzzer builds (H2R_FUZZ=ON) and the corpus-replay
// test that always runs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "mcap/status.h"

namespace h2r::mcap::fuzz {

/// Opens `data` as an MCAP file and reads everything it can, with CRC checks on and then off:
/// summary, metadata, every message in both orders (touching every payload byte), every chunk
/// through its index. Returns the first error met (ok for a sound file). Must never crash, hang
/// or allocate without bound.
Status ReadEverything(const uint8_t* data, size_t size);

/// Recovers `data` (written to a scratch file) and checks the property that makes `h2r recover`
/// useful: whenever it writes an output, that output reads clean in both orders, has a summary,
/// and holds exactly messages_kept messages. Returns false, with the reason in *violation, when
/// the property fails. `scratch_dir` receives two temporary files.
bool RecoverRoundTrip(const uint8_t* data, size_t size, const std::string& scratch_dir,
                      std::string* violation);

}  // namespace h2r::mcap::fuzz
