// Fault injection on a real study (eight service processes, a private DDS domain):
//  - kill -9 of each of the eight services in turn during one 16-episode study: the study
//    completes its episodes, every restart is in report.json, every episode is recorded or
//    marked, and the decisions of every episode (the rerun ones included) equal an undisturbed
//    study's;
//  - a 4 s SIGSTOP of the corrector does not end the study, and `--resume` after the study
//    itself is killed with kill -9 gives the same episodes as an uninterrupted study;
//  - a full disk (a small tmpfs) stops the study with a non-zero exit naming what was lost,
//    leaves no empty or half-written file under its final name, and `--resume` completes the
//    study once space is freed.
// The studies run one after another (one undisturbed baseline shared by all), 16 episodes each.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "mcap/reader.h"
#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using h2r::testing::ServicesOnDomain;
using h2r::testing::Slurp;
using h2r::testing::Spawn;
using h2r::testing::Wait;

int PrivateDomain(int offset) { return h2r::testing::PrivateDomain(41, 20, offset); }
fs::path TempDir(const std::string& name) { return h2r::testing::TempPath("robust", name); }

const std::vector<std::string> kServices = {
    "h2r-simulator",        "h2r-renderer",  "h2r-instructor",    "h2r-language-encoder",
    "h2r-attention-fusion", "h2r-corrector", "h2r-trust-tracker", "h2r-recorder"};

std::vector<std::string> StudyArgs(int domain, const fs::path& out) {
  return {std::string(H2R_BIN_DIR) + "/h2r",
          "study",
          "--participants",
          "2",
          "--grid",
          "full",
          "--domain",
          std::to_string(domain),
          "--out",
          out.string(),
          "--seed",
          "11",
          // One of each service, so that killing "the simulator" kills the only one.
          "--simulators",
          "1"};
}

// How many episodes the study's progress line says are done.
int EpisodesDone(const fs::path& log) {
  const std::string text = Slurp(log);
  const size_t at = text.rfind('[');
  if (at == std::string::npos) return 0;
  return std::atoi(text.c_str() + at + 1);
}

bool WaitForEpisodes(const fs::path& log, int n, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (EpisodesDone(log) >= n) return true;
    std::this_thread::sleep_for(100ms);
  }
  return false;
}

nlohmann::json Report(const fs::path& out) {
  return nlohmann::json::parse(Slurp(out / "report.json"), nullptr, false);
}

// What an episode decided: the words, where the model looked and the correction it chose.
// These depend on the seed alone. The physical outcome (success, reason) is not compared: in
// real-time mode the correction lands at a sim time that depends on the machine's load, and a
// borderline grasp can go either way (issue 21's lockstep mode removes that).
nlohmann::json Decisions(const nlohmann::json& e) {
  return {{"reminder", e.value("reminder", nlohmann::json())},
          {"attention_peak_cell", e.value("attention_peak_cell", nlohmann::json())},
          {"correction", e.value("correction", nlohmann::json())}};
}

std::map<std::string, nlohmann::json> DecisionsById(const nlohmann::json& report) {
  std::map<std::string, nlohmann::json> by_id;
  for (const auto& e : report["episodes"]) by_id[e["episode_id"].get<std::string>()] = Decisions(e);
  return by_id;
}

// The undisturbed study every disturbed one is compared with (run once per test binary).
const nlohmann::json& Baseline() {
  static const nlohmann::json report = [] {
    const fs::path out = TempDir("baseline"), log = TempDir("baseline.log");
    const int code = Wait(Spawn(StudyArgs(PrivateDomain(0), out), log), 600s);
    EXPECT_EQ(code, 0) << Slurp(log);
    nlohmann::json r = Report(out);
    EXPECT_FALSE(r.is_discarded()) << Slurp(log);
    return r;
  }();
  return report;
}

// Every episode ran, is recorded (the file under its final name is whole) or marked, and
// decided as the baseline did.
// *reruns counts the episodes reported from a rerun (attempt > 1).
void ExpectCompleteAndAsBaseline(const fs::path& out, const nlohmann::json& report,
                                 const std::string& what, int* reruns = nullptr) {
  int reruns_seen = 0;
  ASSERT_FALSE(report.is_discarded()) << what;
  ASSERT_EQ(report["episodes"].size(), 16u) << what;
  const auto base = DecisionsById(Baseline());
  for (const auto& e : report["episodes"]) {
    const std::string id = e["episode_id"];
    const nlohmann::json& file = report["episode_files"][id];
    EXPECT_NE(e["reason"], "not_run") << what << ": " << e.dump();
    EXPECT_NE(e["reason"], "interrupted") << what << ": " << e.dump();
    if (file["recording"].is_string()) {
      const fs::path path = out / file["recording"].get<std::string>();
      auto reader = h2r::mcap::Reader::Open(path.string());
      EXPECT_TRUE(reader.ok() && reader.value()->has_summary()) << what << ": " << path;
    } else {
      EXPECT_NE(e["reason"], "success") << what << ": unrecorded episode not marked: " << e.dump();
    }
    ASSERT_TRUE(base.contains(id)) << id;
    EXPECT_EQ(Decisions(e), base.at(id))
        << what << ": episode " << id << " (attempt " << file["attempt"] << ") decided otherwise";
    if (file["attempt"].get<int>() > 1) ++reruns_seen;
  }
  EXPECT_EQ(report["metrics"]["episodes"], 16) << what;
  EXPECT_TRUE(report["metrics"]["not_run"].empty()) << what;
  if (reruns) *reruns = reruns_seen;
}

TEST(Robust, BaselineIsWhole) {
  const nlohmann::json& base = Baseline();
  ASSERT_EQ(base["episodes"].size(), 16u);
  EXPECT_TRUE(base["restarts"].empty()) << base["restarts"].dump();
}

TEST(Robust, KillEachServiceInTurnMidStudy) {
  ASSERT_FALSE(Baseline().is_discarded());
  // One 16-episode study in which each of the eight services is killed in turn: the next kill
  // comes once the last killed service is back and one more episode has finished, so that
  // every kill lands on an episode in flight.
  const int domain = PrivateDomain(1);
  const fs::path out = TempDir("kill"), log = TempDir("kill.log");
  const pid_t study = Spawn(StudyArgs(domain, out), log);
  std::map<std::string, pid_t> killed;
  int done = 1;
  for (const std::string& service : kServices) {
    ASSERT_TRUE(WaitForEpisodes(log, done, 300s)) << service << "\n" << Slurp(log);
    ASSERT_LT(EpisodesDone(log), 16) << "the study ended before " << service << " was killed";
    const std::vector<pid_t> victims = ServicesOnDomain(domain, service);
    ASSERT_EQ(victims.size(), 1u) << service;
    ASSERT_EQ(kill(victims[0], SIGKILL), 0);
    killed[service] = victims[0];
    // Back: the study says so, then one more episode finishes before the next kill.
    const std::string back = service + " is back after";
    ASSERT_TRUE(h2r::testing::WaitForText(log, back, 300s)) << service << "\n" << Slurp(log);
    done = EpisodesDone(log) + 1;
  }
  const int code = Wait(study, 600s);
  const std::string text = Slurp(log);
  EXPECT_EQ(code, 0) << text;
  const nlohmann::json report = Report(out);
  int reruns = 0;
  ExpectCompleteAndAsBaseline(out, report, "kill -9 of each service in turn", &reruns);
  EXPECT_GE(reruns, 8) << "each kill must have run its episode in flight again";
  for (const auto& [service, pid] : killed) {
    bool listed = false;
    for (const auto& r : report["restarts"]) {
      listed |= r["service"] == service && r["pid"] == pid && r.contains("new_pid");
    }
    EXPECT_TRUE(listed) << service << ": restart not in report.json: " << report["restarts"].dump();
  }
  std::this_thread::sleep_for(300ms);
  EXPECT_TRUE(ServicesOnDomain(domain).empty()) << "services left running";
  std::cout << "kill -9 of each service in turn: 16/16 episodes, " << reruns << " rerun, restarts "
            << report["restarts"].dump() << "\n";
}

TEST(Robust, StallIsNotDeathAndResumeAfterKillNineEqualsUninterrupted) {
  ASSERT_FALSE(Baseline().is_discarded());
  const int domain = PrivateDomain(10);
  const fs::path out = TempDir("resume"), log = TempDir("resume.log");
  const pid_t study = Spawn(StudyArgs(domain, out), log);
  // The corrector stops for 4 s after the first episode: a stall, not a death.
  ASSERT_TRUE(WaitForEpisodes(log, 1, 300s)) << Slurp(log);
  const std::vector<pid_t> corrector = ServicesOnDomain(domain, "h2r-corrector");
  ASSERT_EQ(corrector.size(), 1u);
  ASSERT_EQ(kill(corrector[0], SIGSTOP), 0);
  std::this_thread::sleep_for(4s);
  ASSERT_EQ(kill(corrector[0], SIGCONT), 0);
  // The study goes on; at 6 episodes the study itself is killed.
  ASSERT_TRUE(WaitForEpisodes(log, 6, 300s)) << Slurp(log);
  int status = 0;
  ASSERT_EQ(waitpid(study, &status, WNOHANG), 0) << "the stall ended the study\n" << Slurp(log);
  ASSERT_EQ(kill(study, SIGKILL), 0);
  EXPECT_EQ(Wait(study, 30s), -1);
  // Its services die with it.
  for (int i = 0; i < 100 && !ServicesOnDomain(domain).empty(); ++i)
    std::this_thread::sleep_for(100ms);
  ASSERT_TRUE(ServicesOnDomain(domain).empty());
  EXPECT_FALSE(fs::exists(out / "report.json"));
  const fs::path log2 = TempDir("resume2.log");
  const int code = Wait(Spawn({std::string(H2R_BIN_DIR) + "/h2r", "study", "--resume", out.string(),
                               "--domain", std::to_string(domain)},
                              log2),
                        600s);
  ASSERT_EQ(code, 0) << Slurp(log2);
  const std::string text = Slurp(log2);
  EXPECT_NE(text.find("resuming"), std::string::npos) << text;
  const nlohmann::json report = Report(out);
  ExpectCompleteAndAsBaseline(out, report, "resume after kill -9");
  // What was done before the kill was not run again.
  EXPECT_GE(report["study"]["episodes_done_before"].get<int>(), 5) << report["study"].dump();
}

// A tmpfs of `mb` MiB at `dir` (root only); false when it cannot be mounted here.
bool MountTmpfs(const fs::path& dir, int mb) {
  fs::create_directories(dir);
  return mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + std::to_string(mb) + "m").c_str()) == 0;
}

TEST(Robust, DiskFullStopsNamesWhatWasLostAndResumeCompletes) {
  ASSERT_FALSE(Baseline().is_discarded());
  const fs::path mnt = TempDir("tmpfs");
  // Room for a few of the 16 episodes' recordings (about 7 MB each).
  if (!MountTmpfs(mnt, 24)) GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  struct Unmount {
    fs::path dir;
    ~Unmount() { umount2(dir.c_str(), MNT_DETACH); }
  } unmount{mnt};
  const int domain = PrivateDomain(11);
  const fs::path out = mnt / "study", log = TempDir("full.log");
  const int code = Wait(Spawn(StudyArgs(domain, out), log), 600s);
  const std::string text = Slurp(log);
  EXPECT_EQ(code, 1) << text;
  EXPECT_NE(text.find("lost"), std::string::npos) << text;
  EXPECT_NE(text.find("--resume"), std::string::npos) << text;
  // Nothing empty or half-written under a final name: every .mcap is whole, every output
  // that exists parses.
  int whole = 0;
  for (const auto& f : fs::recursive_directory_iterator(out)) {
    if (!f.is_regular_file()) continue;
    const fs::path p = f.path();
    const std::string name = p.filename().string();
    if (p.parent_path().filename() == "logs") continue;
    if (name.ends_with(".part") || name.find(".part.") != std::string::npos) continue;
    EXPECT_GT(fs::file_size(p), 0u) << p;
    if (p.extension() == ".mcap" && p.parent_path().filename() == "recordings") {
      auto reader = h2r::mcap::Reader::Open(p.string());
      EXPECT_TRUE(reader.ok() && reader.value()->has_summary()) << p << " is not whole";
      ++whole;
    }
    if (p.extension() == ".json") {
      EXPECT_FALSE(nlohmann::json::parse(Slurp(p), nullptr, false).is_discarded()) << p;
    }
  }
  EXPECT_LT(whole, 16) << "the disk was meant to fill";
  // Free space (grow the tmpfs), then resume.
  ASSERT_EQ(mount("tmpfs", mnt.c_str(), "tmpfs", MS_REMOUNT, "size=400m"), 0);
  const fs::path log2 = TempDir("full2.log");
  const int code2 = Wait(Spawn({std::string(H2R_BIN_DIR) + "/h2r", "study", "--resume",
                                out.string(), "--domain", std::to_string(domain)},
                               log2),
                         600s);
  ASSERT_EQ(code2, 0) << Slurp(log2);
  ExpectCompleteAndAsBaseline(out, Report(out), "resume after a full disk");
}

}  // namespace
