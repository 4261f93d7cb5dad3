// Defence in depth without DDS Security: a stranger on the study's domain (h2r-test-intruder)
// floods it with 2,000 unrequested episode ids and 2,000 requests nobody serves, and answers
// every real request with a forged outcome; a second study is started
// on the same domain. The study must ignore the forgeries (its outcomes and trust are its
// services'), the recorder must stay within a bounded number of open files and twice its
// memory with nothing lost from the real episodes, and the second study must be refused while
// the first one's report and recordings hold only its own episodes.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "mcap/reader.h"
#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using namespace h2r::testing;

size_t OpenFiles(pid_t pid) {
  size_t n = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  return n;
}

// Resident memory in KiB (0 when the process is gone).
long RssKib(pid_t pid) {
  const std::string status = Slurp("/proc/" + std::to_string(pid) + "/status");
  const size_t at = status.find("VmRSS:");
  return at == std::string::npos ? 0 : std::atol(status.c_str() + at + 6);
}

int EpisodesDone(const fs::path& log) {
  const std::string text = Slurp(log);
  const size_t at = text.rfind('[');
  return at == std::string::npos ? 0 : std::atoi(text.c_str() + at + 1);
}

TEST(Defence, ForgeriesIgnoredFloodBoundedSecondStudyRefused) {
  const int domain = PrivateDomain(81, 10);
  // The intruder on the study's network: the study's services use this configuration.
  setenv("CYCLONEDDS_URI",
         ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  const fs::path out = TempPath("defence", "study"), log = TempPath("defence", "study.log");
  const std::string h2r = std::string(H2R_BIN_DIR) + "/h2r";
  const pid_t study = Spawn({h2r, "study", "--participants", "1", "--grid", "full", "--domain",
                             std::to_string(domain), "--out", out.string(), "--seed", "5"},
                            log);
  // One episode done: the recorder's normal footprint.
  const auto end = std::chrono::steady_clock::now() + 300s;
  while (EpisodesDone(log) < 1 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_GE(EpisodesDone(log), 1) << Slurp(log);
  const std::vector<pid_t> recorder = ServicesOnDomain(domain, "h2r-recorder");
  ASSERT_EQ(recorder.size(), 1u);
  const size_t files_before = OpenFiles(recorder[0]);
  const long rss_before = RssKib(recorder[0]);

  // The intruder, and the recorder watched while it floods.
  const fs::path intruder_log = TempPath("defence", "intruder.log");
  const pid_t intruder =
      Spawn({std::string(H2R_BIN_DIR) + "/../tests/h2r-test-intruder", "--domain",
             std::to_string(domain)},
            intruder_log);
  ASSERT_TRUE(WaitForText(intruder_log, "flood sent", 60s)) << Slurp(intruder_log);
  size_t files_max = 0;
  long rss_max = 0;
  for (int i = 0; i < 100; ++i) {  // 5 s after the flood
    files_max = std::max(files_max, OpenFiles(recorder[0]));
    rss_max = std::max(rss_max, RssKib(recorder[0]));
    std::this_thread::sleep_for(50ms);
  }
  // A second study on the same domain is refused at once, and leaves the first alone.
  const fs::path out2 = TempPath("defence", "second"), log2 = TempPath("defence", "second.log");
  const int second = Wait(Spawn({h2r, "study", "--participants", "1", "--domain",
                                 std::to_string(domain), "--out", out2.string()},
                                log2),
                          120s);
  EXPECT_EQ(second, 1) << Slurp(log2);
  EXPECT_NE(Slurp(log2).find("another study is running on domain"), std::string::npos)
      << Slurp(log2);
  EXPECT_FALSE(fs::exists(out2 / "report.json"));

  const int code = Wait(study, 600s);
  Stop(intruder);
  std::cout << "intruder: " << Slurp(intruder_log);
  const std::string text = Slurp(log);
  EXPECT_EQ(code, 0) << text;
  std::cout << "recorder open files " << files_before << " -> at most " << files_max
            << " during the flood; memory " << rss_before << " -> at most " << rss_max
            << " KiB\n";
  EXPECT_LE(files_max, files_before + 64 + 8) << "open files not bounded";
  EXPECT_LE(rss_max, 2 * rss_before) << "memory more than doubled";

  const nlohmann::json report = nlohmann::json::parse(Slurp(out / "report.json"), nullptr, false);
  ASSERT_FALSE(report.is_discarded()) << text;
  ASSERT_EQ(report["episodes"].size(), 8u);
  const auto& ignored = report["ignored_messages"];
  EXPECT_GE(ignored.value("EpisodeOutcome not from the simulator the episode was given to", 0), 1)
      << ignored.dump();
  for (const auto& e : report["episodes"]) {
    const std::string id = e["episode_id"];
    EXPECT_EQ(e.dump().find("forged"), std::string::npos) << "a forgery was taken: " << e.dump();
    // Nothing lost from the real episodes: each recorded whole, with its request first.
    const auto& file = report["episode_files"][id]["recording"];
    ASSERT_TRUE(file.is_string()) << id << " not recorded";
    auto reader = h2r::mcap::Reader::Open((out / file.get<std::string>()).string());
    ASSERT_TRUE(reader.ok() && reader.value()->has_summary()) << id;
  }
  // Trust: one report before and one after per episode, the instructor's. (Forged trust
  // reports cannot be told from the instructor's without DDS Security: secure_test.)
  int n_before = 0, n_after = 0;
  for (const auto& c : report["trust"]["cases"]) {
    n_before += c["n_before"].get<int>();
    n_after += c["n_after"].get<int>();
  }
  EXPECT_EQ(n_before, 8) << report["trust"].dump();
  EXPECT_EQ(n_after, 8) << report["trust"].dump();
  // The recordings folder holds only this study's episodes: no file for a flood id.
  size_t files = 0;
  for (const auto& f : fs::directory_iterator(out / "recordings")) {
    if (!f.is_regular_file()) continue;
    ++files;
    EXPECT_EQ(f.path().filename().string().find("flood-"), std::string::npos) << f.path();
  }
  EXPECT_EQ(files, 8u);
  const std::string recorder_log = Slurp(out / "logs" / "h2r-recorder.log");
  EXPECT_NE(recorder_log.find("never requested"), std::string::npos) << recorder_log;
  EXPECT_TRUE(ServicesOnDomain(domain).empty());
  fs::remove_all(out);
  fs::remove_all(out2);
}

}  // namespace
