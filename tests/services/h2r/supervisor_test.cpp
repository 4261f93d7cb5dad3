// The supervisor starts each service at its scheduling priority: a stand-in program named like
// the service reports the policy and nice value it was started with.
#include "supervisor.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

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
  EXPECT_TRUE(supervisor.Start({program, {script.string()}, log.string()}, &error)) << error;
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

}  // namespace
}  // namespace h2r::front
