// A whole study's recordings, end to end, over real processes on private DDS domains:
//  1. `h2r study --participants 1 --grid full` (8 episodes): every episode has its file; the
//     reference readers (@mcap/core + omgidl, CRCs checked) read every message of every file,
//     and their counts, per file and per topic, equal `h2r info --json`'s; every file carries
//     its drop counts (h2r.drops), all zero in a normal study.
//  2. `h2r replay` of recorded episodes onto another domain, where only a fresh h2r-recorder
//     listens, records the same payloads byte for byte, in the same order, per topic; the
//     timing error between consecutive messages (re-recorded log-time gaps minus the original
//     gaps) is printed, and asserted only against a generous bound (this is a loaded 2-core CI
//     machine; bench figures come from running this test alone, see the report line).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "bus/topics.h"
#include "mcap/reader.h"
#include "reference_readers.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testing::Slurp;

struct Recorded {
  std::string topic;
  std::vector<uint8_t> data;
  int64_t log_time = 0;
  int64_t publish_time = 0;
};

// Every message of `path` in log-time order.
std::vector<Recorded> ReadAll(const fs::path& path) {
  std::vector<Recorded> out;
  auto reader = mcap::Reader::Open(path.string());
  EXPECT_TRUE(reader.ok()) << path << ": " << reader.status().ToString();
  if (!reader.ok()) return out;
  const mcap::Status st = reader.value()->ForEachMessage(
      [&](const mcap::MessageView& v) {
        out.push_back({v.channel.topic, {v.message.data.begin(), v.message.data.end()},
                       static_cast<int64_t>(v.message.log_time),
                       static_cast<int64_t>(v.message.publish_time)});
      },
      mcap::ReadOrder::kLogTime);
  EXPECT_TRUE(st.ok()) << path << ": " << st.ToString();
  return out;
}

bool IsHeartbeatOf(const Recorded& m, int pid) {
  if (m.topic != bus::Topic<ServiceHeartbeat>().name) return false;
  ServiceHeartbeat h;
  std::string error;
  return bus::DeserializeCdr(m.data, &h, &error) && h.pid == pid;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

class StudyRecordings : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::FreshTempDir("study"));
    setenv("CYCLONEDDS_URI",
           ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(),
           1);
    const fs::path log = *dir_ / "study.log";
    const pid_t pid = testing::Spawn(
        {std::string(H2R_BIN_DIR) + "/h2r", "study", "--participants", "1", "--grid", "full",
         "--domain", std::to_string(testing::PrivateDomain(10)), "--out",
         (*dir_ / "study").string(), "--seed", "5"},
        log);
    study_rc_ = testing::Wait(pid, 600s);
    if (study_rc_ != 0) std::cerr << Slurp(log);
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path recordings() { return *dir_ / "study" / "recordings"; }
  static std::vector<std::string> Files() {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(recordings())) {
      if (e.path().extension() == ".mcap") files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    return files;
  }

  static fs::path* dir_;
  static int study_rc_;
};
fs::path* StudyRecordings::dir_ = nullptr;
int StudyRecordings::study_rc_ = -1;

TEST_F(StudyRecordings, EveryEpisodeHasAFileTheReferenceReadersCountLikeInfo) {
  ASSERT_EQ(study_rc_, 0);
  const auto report = nlohmann::json::parse(Slurp(*dir_ / "study" / "report.json"));
  ASSERT_EQ(report["episodes"].size(), 8u);
  std::set<std::string> expected;
  for (const auto& e : report["episodes"]) {
    expected.insert((recordings() / (e["episode_id"].get<std::string>() + ".mcap")).string());
  }
  const std::vector<std::string> files = Files();
  EXPECT_EQ(std::set<std::string>(files.begin(), files.end()), expected);

  // h2r info --json of every file.
  std::map<std::string, nlohmann::json> info;
  for (const std::string& f : files) {
    const auto [rc, out] =
        testing::RunCommand(std::string(H2R_BIN_DIR) + "/h2r info --json '" + f + "'");
    ASSERT_EQ(rc, 0) << out;
    info[f] = nlohmann::json::parse(out);
    EXPECT_TRUE(info[f]["indexed"].get<bool>()) << f;
    EXPECT_TRUE(info[f]["problems"].empty()) << info[f]["problems"].dump();
    EXPECT_GT(info[f]["messages"].get<uint64_t>(), 0u) << f;
    // Drops: one count per topic of the file, each zero.
    EXPECT_EQ(info[f]["drops"].size(), info[f]["channels"].size()) << info[f]["drops"].dump();
    for (const auto& [topic, n] : info[f]["drops"].items()) EXPECT_EQ(n, 0) << f << " " << topic;
    bool has_episode_metadata = false;
    for (const auto& m : info[f]["metadata"]) {
      if (m["name"] != "h2r.episode") continue;
      has_episode_metadata = true;
      for (const char* key : {"scenario", "mistake", "seed", "participant", "software_version",
                              "model_version"}) {
        EXPECT_TRUE(m["metadata"].contains(key)) << f << " lacks " << key;
      }
    }
    EXPECT_TRUE(has_episode_metadata) << f;
  }

  if (const std::string why = testing::ReferenceReadersMissing(); !why.empty()) {
    GTEST_SKIP() << "reference readers not run: " << why;
  }
  const auto [rc, output] =
      testing::RunCommand(testing::ReferenceReaderCommand(files));
  EXPECT_EQ(rc, 0) << output;
  std::istringstream lines(output);
  std::string line;
  size_t seen = 0;
  uint64_t total = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line);
    const std::string f = j.value("file", "");
    ASSERT_TRUE(info.contains(f)) << line;
    ++seen;
    EXPECT_FALSE(j.contains("error") || j.contains("errors")) << line;
    EXPECT_EQ(j.value("decode_errors", -1), 0) << line;
    EXPECT_TRUE(j.value("data_crc_checked", false)) << line;
    EXPECT_TRUE(j.value("summary_crc_checked", false)) << line;
    EXPECT_EQ(j.value("messages", uint64_t{0}), info[f]["messages"].get<uint64_t>()) << line;
    total += j.value("messages", uint64_t{0});
    std::map<std::string, uint64_t> by_info;
    for (const auto& c : info[f]["channels"]) {
      if (c["count"].get<uint64_t>() > 0) by_info[c["topic"]] = c["count"];
    }
    std::map<std::string, uint64_t> by_reference;
    for (const auto& [topic, n] : j["channels"].items()) by_reference[topic] = n;
    EXPECT_EQ(by_reference, by_info) << f;
  }
  EXPECT_EQ(seen, files.size()) << output;
  std::cout << "reference readers: " << seen << " files, " << total
            << " messages, counts equal h2r info's\n";
}

TEST_F(StudyRecordings, ReplayOntoAnotherDomainRecordsTheSamePayloadsInOrder) {
  ASSERT_EQ(study_rc_, 0);
  const std::vector<std::string> files = Files();
  ASSERT_GE(files.size(), 2u);
  // One kitchen and one factory episode (the grid runs kitchen first).
  std::vector<double> errors_ms, publish_errors_ms;
  for (const std::string& original : {files.front(), files.back()}) {
    const fs::path out = testing::FreshTempDir("replay-" + fs::path(original).stem().string());
    const fs::path config = out / "recorder.yaml";
    // The file stays open until SIGTERM, so no tail of the replay can miss it.
    std::ofstream(config) << "close_after_s: 600\n";
    const int domain = testing::PrivateDomain(20);
    const pid_t recorder = testing::Spawn(
        {std::string(H2R_BIN_DIR) + "/h2r-recorder", "--domain", std::to_string(domain), "--out",
         (out / "rec").string(), "--config", config.string()},
        out / "recorder.log");
    // The replay waits for readers only a few seconds; a loaded machine may start slower.
    ASSERT_TRUE(testing::WaitForText(out / "recorder.log", "h2r-recorder: recording", 60s))
        << Slurp(out / "recorder.log");
    const pid_t replay = testing::Spawn({std::string(H2R_BIN_DIR) + "/h2r", "replay", original,
                                         "--rate", "1", "--domain", std::to_string(domain)},
                                        out / "replay.log");
    const int replay_rc = testing::Wait(replay, 300s);
    kill(recorder, SIGTERM);
    const int recorder_rc = testing::Wait(recorder, 30s);
    const std::string replay_log = Slurp(out / "replay.log");
    ASSERT_EQ(replay_rc, 0) << replay_log;
    EXPECT_EQ(replay_log.find("warning"), std::string::npos) << replay_log;
    ASSERT_EQ(recorder_rc, 0) << Slurp(out / "recorder.log");
    const fs::path again = out / "rec" / fs::path(original).filename();
    ASSERT_TRUE(fs::exists(again)) << Slurp(out / "recorder.log");

    const std::vector<Recorded> a = ReadAll(original);
    std::vector<Recorded> b = ReadAll(again);
    // The fresh recorder also records its own heartbeats; they are not part of the replay.
    std::erase_if(b, [&](const Recorded& m) { return IsHeartbeatOf(m, recorder); });
    std::map<std::string, std::vector<const Recorded*>> per_topic_a, per_topic_b;
    for (const Recorded& m : a) per_topic_a[m.topic].push_back(&m);
    for (const Recorded& m : b) per_topic_b[m.topic].push_back(&m);
    EXPECT_EQ(a.size(), b.size()) << original;
    for (const auto& [topic, ms] : per_topic_a) {
      const auto& bs = per_topic_b[topic];
      size_t same = 0;  // the length of the common prefix, to tell a lost head from a tail
      while (same < std::min(ms.size(), bs.size()) && ms[same]->data == bs[same]->data) ++same;
      ASSERT_EQ(ms.size(), bs.size()) << topic << " in " << original << ", equal up to message "
                                      << same << "\n"
                                      << replay_log << Slurp(out / "recorder.log");
      for (size_t i = 0; i < ms.size(); ++i) {
        ASSERT_TRUE(ms[i]->data == bs[i]->data)
            << topic << " message " << i << " of " << original << " differs after replay";
      }
    }
    for (const auto& [topic, bs] : per_topic_b) {
      EXPECT_TRUE(per_topic_a.contains(topic)) << topic << " appeared only in the replay";
    }
    // Timing: the k-th message of the original (log-time order) is matched to its copy by
    // (topic, index); the error is the difference between consecutive gaps.
    std::map<std::string, size_t> index;
    // Also, apart: the replay's own precision, from the copies' publish times (the replay's
    // write moments, as DDS source timestamps), without the new recorder's reception jitter.
    std::vector<int64_t> b_time, b_published;
    for (const Recorded& m : a) {
      const Recorded* copy = per_topic_b[m.topic][index[m.topic]++];
      b_time.push_back(copy->log_time);
      b_published.push_back(copy->publish_time);
    }
    for (size_t k = 1; k < a.size(); ++k) {
      const int64_t gap_a = a[k].log_time - a[k - 1].log_time;
      const int64_t gap_b = b_time[k] - b_time[k - 1];
      errors_ms.push_back(std::abs(static_cast<double>(gap_b - gap_a)) * 1e-6);
      const int64_t gap_p = b_published[k] - b_published[k - 1];
      publish_errors_ms.push_back(std::abs(static_cast<double>(gap_p - gap_a)) * 1e-6);
    }
    if (!HasFailure()) fs::remove_all(out);
  }
  const double p50 = Percentile(errors_ms, 0.50), p99 = Percentile(errors_ms, 0.99);
  const double max = Percentile(errors_ms, 1.0);
  std::cout << "replay timing error between consecutive messages over " << errors_ms.size()
            << " gaps (re-recorded log times vs original log times): p50 " << p50 << " ms, p99 "
            << p99 << " ms, max " << max << " ms\n"
            << "replay publish moments vs original log times: p50 "
            << Percentile(publish_errors_ms, 0.5) << " ms, p99 "
            << Percentile(publish_errors_ms, 0.99) << " ms\n";
  // The target is p99 <= 1 ms; a loaded CI machine gets a generous bound.
  EXPECT_LE(p99, 20.0);
}

}  // namespace
}  // namespace h2r::recorder
