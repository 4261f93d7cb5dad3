// The official MCAP conformance suite (foxglove/mcap tests/conformance, MIT; the files and their
// expected records are in tests/recorder/conformance/data) against every tool on the reader:
//  * h2r info (the library's Summarize, and the `h2r info --json` command) reports what the
//    expected records hold: messages, channels with their schema names and counts, the log-time
//    range, metadata, chunk count and compression, the header, no problems;
//  * the reader delivers every expected message, field for field, in file order and in log-time
//    order (the order h2r score and h2r replay read in);
//  * h2r recover keeps schema and channel ids, every message, metadata record and attachment,
//    and the layout (what was chunked stays in one chunk, what was loose stays loose);
//  * `h2r score` and `h2r replay` read every file of the suite that has messages.
// The expectations are derived from each case's .json as the suite's own runner does
// (MessageIndex records aside, a streamed reader's records in order; first definition wins).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "info.h"
#include "mcap/reader.h"
#include "reference_readers.h"
#include "recover.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kData = fs::path(H2R_SOURCE_DIR) / "tests/recorder/conformance/data";

struct ExpectedMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  uint64_t publish_time = 0;
  std::vector<uint8_t> data;
  bool operator==(const ExpectedMessage&) const = default;
};

struct ExpectedChannel {
  std::string topic;
  std::string message_encoding;
  uint16_t schema_id = 0;
  std::string schema;  // name, "" when the channel has no (known) schema
  uint64_t count = 0;
};

struct ExpectedAttachment {
  std::string name;
  std::string media_type;
  uint64_t log_time = 0;
  uint64_t create_time = 0;
  uint64_t size = 0;
};

struct Case {
  std::string name;
  fs::path path;
  std::set<std::string> features;
  std::string library, profile;
  std::map<uint16_t, std::string> schemas;  // id -> name
  std::map<uint16_t, ExpectedChannel> channels;
  std::vector<ExpectedMessage> messages;  // in file order
  std::vector<mcap::Metadata> metadata;
  std::vector<ExpectedAttachment> attachments;
};

uint64_t Num(const json& v) { return std::stoull(v.get<std::string>()); }

std::vector<uint8_t> Bytes(const json& v) {
  std::vector<uint8_t> out;
  for (const json& b : v) out.push_back(static_cast<uint8_t>(Num(b)));
  return out;
}

Case LoadCase(const fs::path& mcap) {
  Case c;
  c.name = mcap.stem().string();
  c.path = mcap;
  std::ifstream in(fs::path(mcap).replace_extension(".json"));
  const json j = json::parse(in);
  for (const json& f : j["meta"]["variant"]["features"]) c.features.insert(f.get<std::string>());
  std::map<uint16_t, json> schema_records;
  for (const json& r : j["records"]) {
    std::map<std::string, json> f;
    for (const json& kv : r["fields"]) f[kv[0].get<std::string>()] = kv[1];
    const std::string type = r["type"];
    if (type == "Header") {
      c.library = f["library"];
      c.profile = f["profile"];
    } else if (type == "Schema") {
      c.schemas.try_emplace(static_cast<uint16_t>(Num(f["id"])), f["name"].get<std::string>());
    } else if (type == "Channel") {
      ExpectedChannel ch{f["topic"], f["message_encoding"],
                         static_cast<uint16_t>(Num(f["schema_id"])), "", 0};
      c.channels.try_emplace(static_cast<uint16_t>(Num(f["id"])), ch);
    } else if (type == "Message") {
      c.messages.push_back({static_cast<uint16_t>(Num(f["channel_id"])),
                            static_cast<uint32_t>(Num(f["sequence"])), Num(f["log_time"]),
                            Num(f["publish_time"]), Bytes(f["data"])});
    } else if (type == "Metadata") {
      c.metadata.push_back({f["name"], f["metadata"].get<mcap::KeyValueMap>()});
    } else if (type == "Attachment") {
      c.attachments.push_back({f["name"], f["media_type"], Num(f["log_time"]),
                               Num(f["create_time"]), f["data"].size()});
    }
  }
  for (auto& [id, ch] : c.channels) {
    if (auto it = c.schemas.find(ch.schema_id); it != c.schemas.end()) ch.schema = it->second;
  }
  for (const ExpectedMessage& m : c.messages) ++c.channels[m.channel_id].count;
  return c;
}

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = [] {
    std::vector<fs::path> files;
    for (const auto& dir : fs::directory_iterator(kData)) {
      if (!dir.is_directory()) continue;
      for (const auto& e : fs::directory_iterator(dir.path())) {
        if (e.path().extension() == ".mcap") files.push_back(e.path());
      }
    }
    std::sort(files.begin(), files.end());
    std::vector<Case> out;
    for (const fs::path& p : files) out.push_back(LoadCase(p));
    return out;
  }();
  return cases;
}

// The differences between an `h2r info --json` object and a case (empty when it matches).
std::vector<std::string> CompareInfo(const Case& c, const json& got) {
  std::vector<std::string> d;
  auto want = [&](const std::string& what, const json& have, const json& expected) {
    if (have != expected) d.push_back(what + " " + have.dump() + " want " + expected.dump());
  };
  want("messages", got["messages"], c.messages.size());
  json channels = json::array();
  for (const auto& [id, ch] : c.channels) {
    channels.push_back({{"id", id},
                        {"topic", ch.topic},
                        {"schema", ch.schema},
                        {"message_encoding", ch.message_encoding},
                        {"count", ch.count}});
  }
  want("channels", got["channels"], channels);
  if (!c.messages.empty()) {
    uint64_t start = UINT64_MAX, end = 0;
    for (const ExpectedMessage& m : c.messages) {
      start = std::min(start, m.log_time);
      end = std::max(end, m.log_time);
    }
    want("start_ns", got["start_ns"], start);
    want("end_ns", got["end_ns"], end);
  }
  json metadata = json::array();
  for (const mcap::Metadata& m : c.metadata) {
    metadata.push_back({{"name", m.name}, {"metadata", m.metadata}});
  }
  want("metadata", got["metadata"], metadata);
  const bool chunked = c.features.contains("ch");
  want("chunks", got["chunks"], chunked ? 1 : 0);
  want("compression", got["compression"], chunked ? json::array({"none"}) : json::array());
  want("library", got["library"], c.library);
  want("profile", got["profile"], c.profile);
  want("file_size", got["file_size"], fs::file_size(c.path));
  want("problems", got["problems"], json::array());
  return d;
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : "; ") + s;
  return out;
}

TEST(McapConformance, TheSuiteIsThere) {
  // 416 valid files in six groups; a missing file would let every test below pass on less.
  EXPECT_EQ(Cases().size(), 416u);
  size_t with_messages = 0;
  for (const Case& c : Cases()) with_messages += !c.messages.empty();
  EXPECT_GT(with_messages, 300u);
}

TEST(McapConformance, InfoReportsWhatEveryFileHolds) {
  int ok = 0;
  for (const Case& c : Cases()) {
    auto summary = Summarize(c.path.string());
    ASSERT_TRUE(summary.ok()) << c.name << ": " << summary.status().message();
    const std::vector<std::string> d = CompareInfo(c, ToJson(summary.value()));
    EXPECT_TRUE(d.empty()) << c.name << ": " << Join(d);
    ok += d.empty();
  }
  std::printf("h2r info (library): %d of %zu files right\n", ok, Cases().size());
}

TEST(McapConformance, InfoCommandPrintsTheSameJson) {
  // `h2r info FILE --json` is Summarize and ToJson (checked above on all 416 files) behind a
  // command line; the command itself is run on every 8th file, every layout flag among them
  // (a start of h2r costs about 0.2 s of CPU: all 416 would take minutes).
  int ok = 0, run = 0;
  std::set<std::string> features;
  const std::vector<Case>& cases = Cases();
  for (size_t i = 0; i < cases.size(); i += 8) {
    const Case& c = cases[i];
    const std::string cmd = std::string(H2R_BIN_DIR) + "/h2r info '" + c.path.string() + "' --json";
    const auto [rc, out] = testing::RunCommand(cmd);
    EXPECT_EQ(rc, 0) << c.name;
    ++run;
    features.insert(c.features.begin(), c.features.end());
    const json got = json::parse(out, nullptr, /*allow_exceptions=*/false);
    EXPECT_FALSE(got.is_discarded()) << c.name << ": not JSON: " << out;
    if (got.is_discarded()) continue;
    const std::vector<std::string> d = CompareInfo(c, got);
    EXPECT_TRUE(d.empty()) << c.name << ": " << Join(d);
    ok += d.empty();
  }
  EXPECT_EQ(features.size(), 10u);  // ch mx st rsh rch ax mdx chx sum pad
  std::printf("h2r info --json: %d of %d files right (every 8th of %zu)\n", ok, run, cases.size());
}

std::vector<ExpectedMessage> ReadMessages(mcap::Reader& reader, mcap::ReadOrder order,
                                          std::string* error) {
  std::vector<ExpectedMessage> got;
  const mcap::Status s = reader.ForEachMessage(
      [&](const mcap::MessageView& v) {
        got.push_back({v.message.channel_id, v.message.sequence, v.message.log_time,
                       v.message.publish_time,
                       std::vector<uint8_t>(v.message.data.begin(), v.message.data.end())});
      },
      order);
  if (!s.ok()) *error = s.ToString();
  return got;
}

TEST(McapConformance, ReaderDeliversEveryMessageInBothOrders) {
  for (const Case& c : Cases()) {
    auto reader = mcap::Reader::Open(c.path.string());
    ASSERT_TRUE(reader.ok()) << c.name << ": " << reader.status().message();
    std::string error;
    EXPECT_EQ(ReadMessages(*reader.value(), mcap::ReadOrder::kFile, &error), c.messages)
        << c.name << " (file order) " << error;
    std::vector<ExpectedMessage> by_time = c.messages;
    std::stable_sort(by_time.begin(), by_time.end(),
                     [](const auto& a, const auto& b) { return a.log_time < b.log_time; });
    EXPECT_EQ(ReadMessages(*reader.value(), mcap::ReadOrder::kLogTime, &error), by_time)
        << c.name << " (log-time order) " << error;
    EXPECT_EQ(error, "") << c.name;
    // Every schema and channel the file defines, by its own ids.
    std::map<uint16_t, std::string> schemas;
    for (const auto& [id, s] : reader.value()->schemas()) schemas[id] = s.name;
    EXPECT_EQ(schemas, c.schemas) << c.name;
    std::set<uint16_t> channels, want;
    for (const auto& [id, ch] : reader.value()->channels()) channels.insert(id);
    for (const auto& [id, ch] : c.channels) want.insert(id);
    EXPECT_EQ(channels, want) << c.name;
  }
}

TEST(McapConformance, RecoverKeepsIdsContentAndLayout) {
  const fs::path dir = testing::FreshTempDir("conformance-recover");
  int same = 0;
  for (const Case& c : Cases()) {
    const fs::path out = dir / (c.name + ".mcap");
    const RecoverResult r = Recover(c.path.string(), out.string());
    ASSERT_TRUE(r.status.ok()) << c.name << ": " << r.status.message();
    EXPECT_TRUE(r.input_was_complete) << c.name << ": " << r.tail;
    EXPECT_EQ(r.messages_kept, c.messages.size()) << c.name;
    EXPECT_EQ(r.messages_lost_estimate, 0u) << c.name;

    auto reader = mcap::Reader::Open(out.string());
    ASSERT_TRUE(reader.ok()) << c.name << ": " << reader.status().message();
    mcap::Reader& rd = *reader.value();
    EXPECT_TRUE(rd.summary_status().ok()) << c.name << ": " << rd.summary_status().message();
    EXPECT_TRUE(rd.scan_status().ok()) << c.name << ": " << rd.scan_status().message();
    std::string error;
    const bool messages_same = ReadMessages(rd, mcap::ReadOrder::kFile, &error) == c.messages;
    EXPECT_TRUE(messages_same) << c.name << ": messages differ " << error;
    // Ids: every schema and channel under the id the input gave it, with the same fields.
    std::map<uint16_t, std::string> schemas;
    for (const auto& [id, s] : rd.schemas()) schemas[id] = s.name;
    EXPECT_EQ(schemas, c.schemas) << c.name;
    bool channels_same = rd.channels().size() == c.channels.size();
    for (const auto& [id, want] : c.channels) {
      auto it = rd.channels().find(id);
      const bool same_channel = it != rd.channels().end() && it->second.topic == want.topic &&
                                it->second.schema_id == want.schema_id &&
                                it->second.message_encoding == want.message_encoding;
      EXPECT_TRUE(same_channel) << c.name << ": channel " << id << " (" << want.topic
                                << ") not kept under its id";
      channels_same = channels_same && same_channel;
    }
    // Metadata and attachments, in order.
    std::vector<std::pair<std::string, mcap::KeyValueMap>> metadata, want_metadata;
    for (const auto& m : rd.metadata()) metadata.emplace_back(m.name, m.metadata);
    for (const auto& m : c.metadata) want_metadata.emplace_back(m.name, m.metadata);
    EXPECT_EQ(metadata, want_metadata) << c.name;
    ASSERT_EQ(rd.attachment_indexes().size(), c.attachments.size()) << c.name;
    for (size_t i = 0; i < c.attachments.size(); ++i) {
      const auto& a = rd.attachment_indexes()[i];
      const auto& w = c.attachments[i];
      EXPECT_EQ(std::tie(a.name, a.media_type, a.log_time, a.create_time, a.data_size),
                std::tie(w.name, w.media_type, w.log_time, w.create_time, w.size))
          << c.name << ": attachment " << i;
    }
    // Layout: a chunked input gives one uncompressed chunk; an unchunked one gives none.
    const bool chunked = c.features.contains("ch");
    ASSERT_EQ(rd.chunk_indexes().size(), chunked ? 1u : 0u) << c.name;
    if (chunked) {
      EXPECT_EQ(rd.chunk_indexes()[0].compression, "") << c.name;
    }
    same += messages_same && channels_same && schemas == c.schemas;
    fs::remove(out);
  }
  fs::remove_all(dir);
  std::printf("h2r recover: %d of %zu files copied with ids and messages intact\n", same,
              Cases().size());
}

// Runs `args` (args[0] absolute), returns the exit code; its stderr lands in `log`.
int RunTool(const std::vector<std::string>& args, const fs::path& log) {
  return testing::Wait(testing::Spawn(args, log), std::chrono::seconds(120));
}

TEST(McapConformance, ScoreAndReplayReadEveryFileWithMessages) {
  const fs::path dir = testing::FreshTempDir("conformance-tools");
  std::vector<std::string> files;
  uint64_t messages = 0;
  for (const Case& c : Cases()) {
    if (c.messages.empty()) continue;
    files.push_back(c.path.string());
    messages += c.messages.size();
  }
  const std::string h2r = std::string(H2R_BIN_DIR) + "/h2r";
  // score: every file read to its end (no h2r topics in them: no episodes, no error).
  std::vector<std::string> score = {h2r, "score", "--json"};
  score.insert(score.end(), files.begin(), files.end());
  EXPECT_EQ(RunTool(score, dir / "score.log"), 0) << testing::Slurp(dir / "score.log");
  // replay, unpaced, on a private domain: it reads every message of every file and skips them
  // all (none is on an h2r topic), and says how many.
  std::vector<std::string> replay = {h2r, "replay",   "--rate",
                                     "0", "--domain", std::to_string(testing::PrivateDomain(0))};
  replay.insert(replay.end(), files.begin(), files.end());
  EXPECT_EQ(RunTool(replay, dir / "replay.log"), 0) << testing::Slurp(dir / "replay.log");
  const std::string log = testing::Slurp(dir / "replay.log");
  EXPECT_NE(log.find("published 0 messages, skipped " + std::to_string(messages) + ","),
            std::string::npos)
      << "want " << messages << " messages read: " << log;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace h2r::recorder
