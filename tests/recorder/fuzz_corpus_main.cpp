// Replays every file of tests/recorder/fuzz_corpus/ through both fuzz targets.
// Reader: valid_* files must read clean; corrupt_* files must come back with an error; any other
// file (a minimized fuzzer finding) must just not crash. Recover: for every file, an output it
// writes must be complete and hold exactly the messages it kept.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_targets.h"

// The libFuzzer entry point of fuzz_reader.cpp, linked in as is.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " CORPUS_DIR\n";
    return 2;
  }
  int files = 0;
  int failures = 0;
  for (const auto& entry : fs::directory_iterator(argv[1])) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.starts_with(".") || name == "README.md") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<uint8_t> bytes{std::istreambuf_iterator<char>(in),
                                     std::istreambuf_iterator<char>()};
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());  // exactly what the fuzzer runs
    const h2r::mcap::Status s = h2r::mcap::fuzz::ReadEverything(bytes.data(), bytes.size());
    ++files;
    bool ok = true;
    if (name.starts_with("valid_")) {
      ok = s.ok();
    } else if (name.starts_with("corrupt_")) {
      ok = !s.ok() && !s.message().empty();
    }
    std::string violation;
    const bool recovered = h2r::mcap::fuzz::RecoverRoundTrip(
        bytes.data(), bytes.size(), std::filesystem::temp_directory_path().string(), &violation);
    if (!recovered) {
      ok = false;
      std::cout << "FAIL recover " << name << ": " << violation << "\n";
    }
    std::cout << (ok ? "ok   " : "FAIL ") << name << ": " << s.ToString() << "\n";
    failures += ok ? 0 : 1;
  }
  std::cout << files << " files, " << failures << " failures\n";
  return files > 0 && failures == 0 ? 0 : 1;
}
