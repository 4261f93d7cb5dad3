// The reference MCAP readers (npm's @mcap/core and @foxglove's omgidl decoder, in
// tests/recorder/js): whether they can run here, and the command that reads recordings with
// them. Process helpers come from tests/support/process.h.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "tests/support/process.h"

namespace h2r::recorder::testing {

using h2r::testing::RunCommand;
using h2r::testing::Slurp;
using h2r::testing::Spawn;
using h2r::testing::Wait;
using h2r::testing::WaitForText;

/// FreshTempDir("rec", name): the recorder tests' temporary folders.
inline std::filesystem::path FreshTempDir(const std::string& name) {
  return h2r::testing::FreshTempDir("rec", name);
}

/// A DDS domain in 201..230 for this test process (the recorder tests' band; see
/// h2r::testing::PrivateDomain).
inline int PrivateDomain(int offset) { return h2r::testing::PrivateDomain(201, 30, offset); }

/// Why the reference readers cannot run here ("" when they can).
inline std::string ReferenceReadersMissing() {
  namespace fs = std::filesystem;
  const fs::path js_dir = fs::path(H2R_SOURCE_DIR) / "tests/recorder/js";
  if (!fs::exists(js_dir / "node_modules/@mcap/core")) {
    return (js_dir / "node_modules").string() + " is absent: run `npm ci` in " + js_dir.string();
  }
  return h2r::testing::RunCommand("node --version").first == 0 ? "" : "node is not installed";
}

/// The reference reader command over `files` (stderr merged into stdout).
inline std::string ReferenceReaderCommand(const std::vector<std::string>& files) {
  std::string command =
      "node '" + std::string(H2R_SOURCE_DIR) + "/tests/recorder/js/read_mcap.mjs'";
  for (const std::string& f : files) command += " '" + f + "'";
  return command + " 2>&1";
}

}  // namespace h2r::recorder::testing
