// End to end: `h2r study` over eight real service processes on a private DDS domain.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace h2r {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using testing::ServicesOnDomain;
using testing::Slurp;
using testing::Spawn;
using testing::Stop;
using testing::Wait;

// study_test keeps 21-40 of its band; robust_test has 41-60.
int PrivateDomain(int offset) { return testing::PrivateDomain(21, 20, offset); }
fs::path TempDir(const std::string& name) { return testing::TempPath("test", name); }

std::vector<std::string> StudyArgs(int domain, const fs::path& out, const std::string& grid,
                                   int participants = 1) {
  return {std::string(H2R_BIN_DIR) + "/h2r", "study", "--participants",
          std::to_string(participants), "--grid", grid, "--domain", std::to_string(domain),
          "--out", out.string(), "--seed", "7"};
}

// `h2r diff A B` finds the two studies the same apart from the wall clock: every one of the
// `episodes` in report.json, and as many recordings.
void ExpectSameStudies(const fs::path& a, const fs::path& b, int episodes) {
  const auto [same, text] = testing::RunCommand(std::string(H2R_BIN_DIR) + "/h2r diff " +
                                                a.string() + " " + b.string() + " 2>&1");
  EXPECT_EQ(same, 0) << text;
  const std::string n = std::to_string(episodes);
  EXPECT_NE(text.find(n + " episodes compared, 0 differences"), std::string::npos) << text;
  EXPECT_NE(text.find(n + " files"), std::string::npos) << text;
}

TEST(Study, OneParticipantFullGridThroughEightProcesses) {
  const int domain = PrivateDomain(0);
  const fs::path out = TempDir("full");
  const fs::path log = TempDir("full.log");
  const pid_t pid = Spawn(StudyArgs(domain, out, "full"), log);
  ASSERT_EQ(Wait(pid, 600s), 0) << Slurp(log);
  const auto report = nlohmann::json::parse(Slurp(out / "report.json"));
  ASSERT_EQ(report["episodes"].size(), 8u);
  std::set<std::string> cases;
  for (const auto& e : report["episodes"]) {
    for (const char* key : {"episode_id", "participant", "case", "scenario", "mistake", "seed",
                            "success", "reason", "latency_ms"}) {
      EXPECT_TRUE(e.contains(key)) << key;
    }
    EXPECT_NE(e["reason"], "not_run") << e.dump();
    EXPECT_NE(e["reason"], "no_outcome") << e.dump();
    // The reminder went through encoder, fusion and corrector to the simulator.
    EXPECT_FALSE(e["reminder"].is_null()) << e.dump();
    EXPECT_FALSE(e["latency_ms"].is_null()) << e.dump();
    EXPECT_EQ(e["served_by"].size(), 3u) << e.dump();
    EXPECT_TRUE(e["trust"].contains("before") && e["trust"].contains("after")) << e.dump();
    EXPECT_TRUE(fs::exists(out / "recordings" / (e["episode_id"].get<std::string>() + ".mcap")));
    cases.insert(e["scenario"].get<std::string>() + "/" + e["mistake"].get<std::string>());
  }
  EXPECT_EQ(cases.size(), 8u);
  // The report names the command that ran, and every case of the full grid.
  std::string typed = "h2r";
  const auto args = StudyArgs(domain, out, "full");
  for (size_t i = 1; i < args.size(); ++i) typed += " " + args[i];
  EXPECT_EQ(report["study"]["command"], typed);
  const std::string md = Slurp(out / "report.md");
  EXPECT_NE(md.find("`" + typed + "`"), std::string::npos) << md;
  for (const char* name : {"1 (kitchen, wrong action)", "5 (kitchen, wrong pose)",
                           "8 (factory, wrong region)"}) {
    EXPECT_NE(md.find(name), std::string::npos) << name << "\n" << md;
  }
  std::set<std::string> services;
  for (const auto& s : report["services"]) services.insert(s["service"].get<std::string>());
  EXPECT_EQ(services.size(), 8u) << report["services"].dump();
  EXPECT_TRUE(report["metrics"].contains("latency_ms"));
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_TRUE(fs::exists(out / "trust.csv"));
  std::string left;  // which ones, should any remain: pid and command line
  for (pid_t p : ServicesOnDomain(domain)) {
    std::string cmd = Slurp(fs::path("/proc") / std::to_string(p) / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    left += "\n  " + std::to_string(p) + ": " + cmd;
  }
  EXPECT_TRUE(left.empty()) << "the study left services running:" << left;
  // Offline scoring of the recordings alone gives exactly what the study reported live.
  const fs::path scored = TempDir("full.score.json");
  ASSERT_EQ(std::system((std::string(H2R_BIN_DIR) + "/h2r score --json " +
                         (out / "recordings").string() + " > " + scored.string()).c_str()), 0);
  const auto offline = nlohmann::json::parse(Slurp(scored));
  EXPECT_EQ(offline["episodes"], report["episodes"]);
  EXPECT_EQ(offline["metrics"], report["metrics"]);
}

TEST(Study, TwoStudiesOnTwoDomainsDoNotMix) {
  const int d1 = PrivateDomain(1), d2 = PrivateDomain(2);
  const fs::path o1 = TempDir("a"), o2 = TempDir("b");
  auto args2 = StudyArgs(d2, o2, "paper");
  args2[args2.size() - 1] = "8";  // another seed: other episode ids
  const fs::path log1 = TempDir("a.log"), log2 = TempDir("b.log");
  const pid_t p1 = Spawn(StudyArgs(d1, o1, "paper"), log1);
  const pid_t p2 = Spawn(args2, log2);
  ASSERT_EQ(Wait(p1, 600s), 0) << Slurp(log1);
  ASSERT_EQ(Wait(p2, 600s), 0) << Slurp(log2);
  for (const auto& [dir, prefix] : {std::pair{o1, std::string("s7-")}, {o2, std::string("s8-")}}) {
    const auto report = nlohmann::json::parse(Slurp(dir / "report.json"));
    EXPECT_EQ(report["episodes"].size(), 4u);
    // Eight services, the simulator and the renderer twice (a lockstep study's default).
    EXPECT_EQ(report["services"].size(), 10u) << "each study hears only its own ten services";
    for (const auto& f : fs::directory_iterator(dir / "recordings")) {
      EXPECT_EQ(f.path().filename().string().rfind(prefix, 0), 0u)
          << f.path() << " recorded by the wrong study";
    }
  }
}

// A service that cannot be kept alive (here: no restarts allowed) stops the study, named.
// (A service that can be restarted is: robust_test.)
TEST(Study, KilledServiceIsNamedAndNothingHangs) {
  const int domain = PrivateDomain(3);
  const fs::path out = TempDir("kill");
  auto args = StudyArgs(domain, out, "full", 3);  // 24 episodes: enough to be mid-study
  args.insert(args.end(), {"--max-restarts", "0"});
  const fs::path log = TempDir("kill.log");
  const pid_t pid = Spawn(args, log);
  // Wait until an episode has been served, then kill the corrector.
  pid_t victim = 0;
  for (int i = 0; i < 600 && victim == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    if (Slurp(log).find("successes") == std::string::npos) continue;
    for (pid_t p : ServicesOnDomain(domain)) {
      if (Slurp("/proc/" + std::to_string(p) + "/cmdline").find("h2r-corrector") != std::string::npos) {
        victim = p;
      }
    }
  }
  ASSERT_NE(victim, 0) << Slurp(log);
  kill(victim, SIGKILL);
  const int code = Wait(pid, 120s);
  EXPECT_EQ(code, 1) << "the study must stop with an error, not hang or succeed";
  const std::string text = Slurp(log);
  EXPECT_NE(text.find("h2r-corrector"), std::string::npos) << text;
  const auto report = nlohmann::json::parse(Slurp(out / "report.json"));
  int not_run = 0;
  for (const auto& e : report["episodes"]) not_run += e["reason"] == "not_run";
  EXPECT_GT(not_run, 0);
  std::this_thread::sleep_for(500ms);
  EXPECT_TRUE(ServicesOnDomain(domain).empty()) << "orphans left behind";
}

// Lockstep (the default): sim time is the only clock, so a study gives the same episodes and the
// same recordings, apart from the wall clock, on an idle machine and on one where two CPU hogs
// compete for both cores (the determinism check, small: 16 episodes).
TEST(Study, LockstepGivesTheSameStudyIdleAndUnderLoad) {
  const int domain = PrivateDomain(5);
  const fs::path idle = TempDir("lockstep-idle"), loaded = TempDir("lockstep-loaded");
  const fs::path log = TempDir("lockstep-idle.log");
  ASSERT_EQ(Wait(Spawn(StudyArgs(domain, idle, "paper", 4), log), 600s), 0) << Slurp(log);

  std::vector<pid_t> hogs;
  for (int i = 0; i < 2; ++i) hogs.push_back(Spawn({"sh", "-c", "while :; do :; done"}, "/dev/null"));
  const fs::path log2 = TempDir("lockstep-loaded.log");
  const int code = Wait(Spawn(StudyArgs(domain, loaded, "paper", 4), log2), 900s);
  for (pid_t h : hogs) Stop(h, 1s);
  ASSERT_EQ(code, 0) << Slurp(log2);

  const auto report = nlohmann::json::parse(Slurp(loaded / "report.json"));
  EXPECT_EQ(report["study"]["clock"], "lockstep");
  EXPECT_EQ(report["study"]["camera_rate_hz"], 7.5) << report["study"].dump();
  EXPECT_EQ(report["study"]["clocks_seen"]["lockstep"], 16) << report["study"].dump();
  EXPECT_EQ(report["episodes"].size(), 16u);
  ExpectSameStudies(idle, loaded, 16);
  fs::remove_all(idle);
  fs::remove_all(loaded);
}

// --simulators 2: two simulators and two renderers share the episodes (each renderer draws the
// episodes whose id hashes to its shard), and the study is the same as with one of each.
TEST(Study, TwoSimulatorsAndRenderersGiveTheSameStudyAsOne) {
  const int domain = PrivateDomain(7);
  const fs::path one = TempDir("simulators-1"), two = TempDir("simulators-2");
  const fs::path log = TempDir("simulators-1.log");
  ASSERT_EQ(Wait(Spawn(StudyArgs(domain, one, "paper", 2), log), 600s), 0) << Slurp(log);
  auto args = StudyArgs(domain, two, "paper", 2);
  args.insert(args.end(), {"--simulators", "2"});
  const fs::path log2 = TempDir("simulators-2.log");
  ASSERT_EQ(Wait(Spawn(args, log2), 600s), 0) << Slurp(log2);

  const auto report = nlohmann::json::parse(Slurp(two / "report.json"));
  EXPECT_EQ(report["study"]["simulators"], 2);
  int simulators = 0, renderers = 0;
  for (const auto& s : report["services"]) {
    simulators += s["service"] == "h2r-simulator";
    renderers += s["service"] == "h2r-renderer";
  }
  EXPECT_EQ(simulators, 2) << report["services"].dump();
  EXPECT_EQ(renderers, 2) << report["services"].dump();
  // Both renderers drew frames (each says how many as it stops).
  for (const char* name : {"h2r-renderer.log", "h2r-renderer-2.log"}) {
    const std::string text = Slurp(two / "logs" / name);
    const size_t at = text.find(" frames rendered");
    ASSERT_NE(at, std::string::npos) << name << ": " << text;
    const size_t from = text.rfind(' ', at - 1) + 1;
    EXPECT_GT(std::stoi(text.substr(from, at - from)), 0) << name << ": " << text;
  }
  ExpectSameStudies(one, two, 8);
  fs::remove_all(one);
  fs::remove_all(two);
}

}  // namespace
}  // namespace h2r
