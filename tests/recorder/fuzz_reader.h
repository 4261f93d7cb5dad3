// The reader fuzz target's body, shared by the libFuzzer build and the corpus-replay test.
#pragma once

#include <cstddef>
#include <cstdint>

#include "mcap/status.h"

namespace h2r::mcap::fuzz {

/// Opens `data` as an MCAP file and reads everything it can: summary, metadata, every message
/// in both orders (touching every payload byte), every chunk through its index. Returns the first
/// error met (ok for a sound file). Must never crash, hang or allocate without bound.
Status ReadEverything(const uint8_t* data, size_t size);

}  // namespace h2r::mcap::fuzz
