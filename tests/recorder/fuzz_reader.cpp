// libFuzzer target: any byte string, read as an MCAP file, yields a Status, never a crash.
//   cmake -DH2R_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang ...
//   h2r-mcap-fuzz-reader -max_total_time=300 tests/recorder/fuzz_corpus
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  h2r::mcap::fuzz::ReadEverything(data, size).IgnoreError();
  return 0;
}
