// The supervisor starts each service at its scheduling priority: a stand-in program named like
// the service reports the policy and nice value it was started with.
#include "supervisor.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "study.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

// Whether this process may raise priorities (root, or CAP_SYS_NICE): SCHED_FIFO then works.
bool MayUseFifo() {
  sched_param param{};
  param.sched_priority = 1;
  const pid_t pid = fork();
  if (pid == 0) _exit(sched_setscheduler(0, SCHED_FIFO, &param) == 0 ? 0 : 1);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// Starts a shell script called `program` that prints its policy (field 41 of /proc/PID/stat,
// 1 = SCHED_FIFO) and nice value (field 19); returns what it printed.
std::string PolicyAndNice(const fs::path& dir, const std::string& program) {
  const fs::path script = dir / program;
  {
    std::ofstream out(script);
    out << "#!/bin/sh\nsed 's/^.*) //' /proc/$$/stat | awk '{print \"policy=\" $39 \" nice=\" "
           "$17}'\n";
  }
  fs::permissions(script, fs::perms::owner_all);
  Supervisor supervisor;
  std::string error;
  const fs::path log = dir / (program + ".log");
  EXPECT_TRUE(supervisor.Start({program, {script.string()}, log.string(), {}}, &error)) << error;
  for (int i = 0; i < 500 && supervisor.running() > 0; ++i) {
    supervisor.Reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class SupervisorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("h2r_supervisor_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(SupervisorTest, AlertPathRunsRealtimeWherePermittedElseAtHigherPriority) {
  const int own_nice = getpriority(PRIO_PROCESS, 0);
  const bool fifo_permitted = MayUseFifo();
  for (const std::string program :
       {"h2r-simulator", "h2r-language-encoder", "h2r-attention-fusion", "h2r-corrector"}) {
    const std::string report = PolicyAndNice(dir_, program);
    if (fifo_permitted) {
      EXPECT_NE(report.find("policy=1 "), std::string::npos) << program << ": " << report;
    } else {
      // Without CAP_SYS_NICE: the log says SCHED_FIFO was refused, and nice -5 is tried.
      EXPECT_NE(report.find("SCHED_FIFO not permitted"), std::string::npos) << report;
      EXPECT_NE(report.find("policy=0 "), std::string::npos) << program << ": " << report;
    }
  }
  // The renderer yields to everything else; other services run as their parent does.
  EXPECT_NE(
      PolicyAndNice(dir_, "h2r-renderer").find("policy=0 nice=" + std::to_string(own_nice + 5)),
      std::string::npos);
  EXPECT_NE(PolicyAndNice(dir_, "h2r-recorder").find("policy=0 nice=" + std::to_string(own_nice)),
            std::string::npos);
}


// A script that writes one line to `log` per start and exits with `code`.
fs::path CountingScript(const fs::path& dir, const std::string& name, int code) {
  const fs::path script = dir / name;
  {
    std::ofstream out(script);
    out << "#!/bin/sh\necho started\nexit " << code << "\n";
  }
  fs::permissions(script, fs::perms::owner_all);
  return script;
}

int Starts(const fs::path& log) {
  std::ifstream in(log);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += line == "started";
  return n;
}

// Restart=on-failure: a failing child is started again after a doubling back-off, at most
// max_restarts times within the window, then given up; a clean exit is never restarted.
TEST_F(SupervisorTest, FailedChildIsRestartedWithBackoffUntilTheLimit) {
  RestartPolicy policy;
  policy.enabled = true;
  policy.max_restarts = 3;
  policy.first_backoff = std::chrono::milliseconds(20);
  policy.max_backoff = std::chrono::milliseconds(60);
  Supervisor supervisor(policy);
  std::string error;
  const fs::path fail_log = dir_ / "fail.log", ok_log = dir_ / "ok.log";
  ASSERT_TRUE(supervisor.Start({"failing", {CountingScript(dir_, "failing", 3).string()},
                                fail_log.string(), {}}, &error)) << error;
  ASSERT_TRUE(supervisor.Start({"clean", {CountingScript(dir_, "clean", 0).string()},
                                ok_log.string(), {}}, &error)) << error;
  std::vector<ChildExit> exits;
  std::vector<ChildRestart> restarts;
  for (int i = 0; i < 1000; ++i) {
    for (ChildExit& e : supervisor.Reap()) exits.push_back(e);
    for (ChildRestart& r : supervisor.RestartDue()) restarts.push_back(r);
    const bool gave_up = std::any_of(exits.begin(), exits.end(), [](auto& e) { return e.gave_up; });
    if (gave_up && supervisor.running() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(restarts.size(), 3u);
  for (size_t i = 0; i < restarts.size(); ++i) {
    EXPECT_EQ(restarts[i].name, "failing");
    EXPECT_EQ(restarts[i].restart, static_cast<int>(i) + 1);
    EXPECT_GT(restarts[i].pid, 0) << restarts[i].error;
  }
  std::vector<long> backoffs;
  int clean = 0, gave_up = 0;
  for (const ChildExit& e : exits) {
    if (e.name == "clean") {
      ++clean;
      EXPECT_FALSE(e.failed);
      EXPECT_FALSE(e.restarting);
    } else {
      EXPECT_TRUE(e.failed);
      if (e.restarting) backoffs.push_back(e.restart_in.count());
      gave_up += e.gave_up;
    }
  }
  EXPECT_EQ(clean, 1);
  EXPECT_EQ(gave_up, 1);
  EXPECT_EQ(backoffs, (std::vector<long>{20, 40, 60}));
  EXPECT_EQ(Starts(fail_log), 4);  // the first start and three restarts
  EXPECT_EQ(Starts(ok_log), 1);
  EXPECT_EQ(supervisor.restarts_pending(), 0u);
}

// StopAll cancels a pending restart: nothing comes back after the study stops.
TEST_F(SupervisorTest, StopAllCancelsPendingRestarts) {
  RestartPolicy policy;
  policy.enabled = true;
  policy.first_backoff = std::chrono::milliseconds(200);
  Supervisor supervisor(policy);
  std::string error;
  const fs::path log = dir_ / "f.log";
  ASSERT_TRUE(supervisor.Start({"f", {CountingScript(dir_, "f", 1).string()}, log.string(), {}},
                               &error));
  for (int i = 0; i < 400 && supervisor.restarts_pending() == 0; ++i) {
    supervisor.Reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(supervisor.restarts_pending(), 1u);
  supervisor.StopAll();
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  EXPECT_TRUE(supervisor.RestartDue().empty());
  EXPECT_EQ(Starts(log), 1);
}

// --simulators N: one child per simulator and renderer, named after the service, the first
// as the service is named; the other services once.
TEST(SupervisedChildren, SimulatorsAndRenderersAreLaunchedOncePerSimulator) {
  const std::vector<std::string> one = WithInstances(AllServices(), 1);
  EXPECT_EQ(one, AllServices());
  const std::vector<std::string> three = WithInstances(AllServices(), 3);
  ASSERT_EQ(three.size(), AllServices().size() + 4);
  for (const char* child : {"h2r-simulator", "h2r-simulator-2", "h2r-simulator-3", "h2r-renderer",
                            "h2r-renderer-2", "h2r-renderer-3"}) {
    EXPECT_EQ(std::count(three.begin(), three.end(), child), 1) << child;
  }
  EXPECT_EQ(std::count(three.begin(), three.end(), "h2r-corrector-2"), 0);
  EXPECT_EQ(ServiceOf("h2r-renderer-3"), "h2r-renderer");
  EXPECT_EQ(ServiceOf("h2r-renderer"), "h2r-renderer");
  EXPECT_EQ(ServiceOf("h2r-simulator-12"), "h2r-simulator");
  EXPECT_EQ(ServiceOf("h2r-language-encoder"), "h2r-language-encoder");  // no number: whole
  EXPECT_EQ(ServiceOf("trailing-"), "trailing-");
}

}  // namespace
}  // namespace h2r::front
