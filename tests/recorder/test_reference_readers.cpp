// Recordings made by h2r::mcap::Writer from real Cyclone DDS samples must open in the reference
// MCAP readers (@mcap/core) with every CRC checked, and every message must decode, to the values
// written, with the reference OMG IDL decoder (@foxglove/omgidl-serialization) from the schema the
// file carries. Needs `npm ci` in tests/recorder/js (skipped, with the reason, otherwise).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "h2r_samples.h"
#include "mcap/writer.h"
#include "reference_readers.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;
using testing::CycloneCdr;
using testing::RecordedSample;

struct Config {
  std::string name;
  mcap::WriterOptions options;
};

std::vector<Config> Configs() {
  std::vector<Config> configs;
  configs.push_back({"zstd", {}});
  mcap::WriterOptions lz4;
  lz4.compression = mcap::Compression::kLz4;
  lz4.compression_level = 0;
  configs.push_back({"lz4", lz4});
  mcap::WriterOptions none;
  none.compression = mcap::Compression::kNone;
  configs.push_back({"none", none});
  mcap::WriterOptions small_chunks;
  small_chunks.chunk_size = 600;  // several chunks, some messages alone in one
  configs.push_back({"zstd_small_chunks", small_chunks});
  mcap::WriterOptions unchunked;
  unchunked.chunked = false;
  configs.push_back({"unchunked", unchunked});
  return configs;
}

void WriteRecording(const std::string& path, const mcap::WriterOptions& options,
                    const std::vector<RecordedSample>& samples, const std::string& idl) {
  auto opened = mcap::Writer::Open(path, options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  mcap::Writer& writer = *opened.value();
  std::map<std::string, mcap::ChannelId> channels;
  uint32_t sequence = 0;
  for (const RecordedSample& s : samples) {
    if (!channels.contains(s.topic)) {
      auto schema = writer.AddSchema(s.type_name, "omgidl", idl);
      ASSERT_TRUE(schema.ok()) << schema.status().ToString();
      auto channel = writer.AddChannel(schema.value(), s.topic, "cdr", {});
      ASSERT_TRUE(channel.ok()) << channel.status().ToString();
      channels[s.topic] = channel.value();
    }
    mcap::Message m{channels[s.topic], ++sequence, s.log_time, s.log_time, s.cdr};
    ASSERT_TRUE(writer.Write(m).ok());
  }
  ASSERT_TRUE(writer.WriteMetadata("h2r.drops", {{"h2r/WorldState", "3"}}).ok());
  ASSERT_TRUE(writer.Close().ok());
}

TEST(ReferenceReaders, CycloneSamplesDecodeInMcapCoreAndOmgidl) {
  const fs::path js_dir = fs::path(H2R_SOURCE_DIR) / "tests/recorder/js";
  if (!fs::exists(js_dir / "node_modules/@mcap/core")) {
    GTEST_SKIP() << js_dir / "node_modules"
                 << " is absent: run `npm ci` in " << js_dir
                 << " to check recordings against the reference MCAP readers";
  }
  if (testing::RunCommand("node --version").first != 0) {
    GTEST_SKIP() << "node is not installed: cannot run the reference readers";
  }

  const fs::path dir = fs::temp_directory_path() / ("h2r_mcap_ref_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  CycloneCdr cdr(200 + ::getpid() % 30);
  const std::vector<RecordedSample> samples = testing::MakeH2rSamples(cdr);
  const std::string idl = testing::H2rIdlText();
  ASSERT_FALSE(idl.empty());

  // Expected decoded values per topic, in log-time order; expected counts per topic.
  nlohmann::json expect = {{"topics", nlohmann::json::object()}};
  std::map<std::string, int> counts;
  for (const RecordedSample& s : samples) {
    expect["topics"][s.topic].push_back(s.expected);
    ++counts[s.topic];
  }
  // Every type is @final, so Cyclone writes XCDR1, which @foxglove/omgidl-serialization reads
  // fully: every message must decode to the written values. (With @appendable types Cyclone
  // writes XCDR2, whose sequence headers that decoder does not read; see
  // tests/recorder/js/README.md.)
  for (const RecordedSample& s : samples) {
    ASSERT_GE(s.cdr.size(), 4u);
    EXPECT_EQ(s.cdr[1], 0x01) << s.topic << " is not XCDR1 little endian";
  }
  const fs::path expect_path = dir / "expect.json";
  std::ofstream(expect_path) << expect.dump();

  std::string files;
  std::vector<std::string> paths;
  for (const Config& config : Configs()) {
    const std::string path = (dir / (config.name + ".mcap")).string();
    WriteRecording(path, config.options, samples, idl);
    paths.push_back(path);
    files += " '" + path + "'";
  }
  const std::string command = "node '" + (js_dir / "read_mcap.mjs").string() + "' --expect '" +
                              expect_path.string() + "'" + files + " 2>&1";
  const auto [rc, output] = testing::RunCommand(command);
  EXPECT_EQ(rc, 0) << command << "\n" << output;

  // One JSON line per file, in order, with the right counts and no decode errors.
  std::istringstream lines(output);
  std::string line;
  size_t index = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] != '{') continue;
    auto j = nlohmann::json::parse(line);
    ASSERT_LT(index, paths.size());
    EXPECT_EQ(j.value("file", ""), paths[index]);
    EXPECT_FALSE(j.contains("error")) << line;
    EXPECT_FALSE(j.contains("errors")) << line;
    EXPECT_EQ(j.value("messages", -1), static_cast<int>(samples.size())) << line;
    EXPECT_EQ(j.value("decode_errors", -1), 0) << line;
    EXPECT_TRUE(j.value("data_crc_checked", false)) << line;
    EXPECT_TRUE(j.value("summary_crc_checked", false)) << line;
    for (const auto& [topic, n] : counts) {
      EXPECT_EQ(j["channels"].value(topic, -1), n) << topic << " in " << line;
    }
    ++index;
  }
  EXPECT_EQ(index, paths.size()) << output;
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace h2r::recorder
