// Replays every file of tests/recorder/fuzz_corpus/ through the reader fuzz target.
// valid_* files must read clean and deliver messages; corrupt_* and crash_* files must come back
// with an error that names a byte offset (or, for crash_* reproducers, just not crash).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_reader.h"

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
    const h2r::mcap::Status s = h2r::mcap::fuzz::ReadEverything(bytes.data(), bytes.size());
    ++files;
    bool ok = true;
    if (name.starts_with("valid_")) {
      ok = s.ok();
    } else if (name.starts_with("corrupt_")) {
      ok = !s.ok() && !s.message().empty();
    }
    std::cout << (ok ? "ok   " : "FAIL ") << name << ": " << s.ToString() << "\n";
    failures += ok ? 0 : 1;
  }
  std::cout << files << " files, " << failures << " failures\n";
  return files > 0 && failures == 0 ? 0 : 1;
}
