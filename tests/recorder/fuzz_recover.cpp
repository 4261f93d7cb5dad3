// libFuzzer target: whatever `h2r recover` is given, an output it writes is a valid, complete
// MCAP file holding exactly the messages it says it kept. A violation aborts (a finding).
//   h2r-mcap-fuzz-recover -max_total_time=300 tests/recorder/fuzz_corpus
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string violation;
  if (!h2r::mcap::fuzz::RecoverRoundTrip(data, size, "/dev/shm", &violation)) {
    std::fprintf(stderr, "recover property violated: %s\n", violation.c_str());
    std::abort();
  }
  return 0;
}
