// Child processes of `h2r launch` and `h2r study`: started, watched, stopped, never orphaned.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace h2r::front {

struct ChildSpec {
  std::string name;                // "h2r-simulator", shown in every report
  std::vector<std::string> argv;   // argv[0] is the program path
  std::string log_path;            // stdout+stderr go here ("" : inherit)
};

struct ChildExit {
  std::string name;
  pid_t pid = 0;
  int status = 0;                  // waitpid status
  std::string Describe() const;    // "h2r-corrector (pid 123) exited with status 3"
};

class Supervisor final {
 public:
  Supervisor() = default;
  ~Supervisor();  // StopAll()
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Starts a child; it dies with us (PR_SET_PDEATHSIG) even if we are killed, and runs at
  // ServiceNice(its program's name). Returns false with *error when it cannot be started.
  bool Start(const ChildSpec& spec, std::string* error);
  // Children that exited since the last call (reaped, not restarted).
  std::vector<ChildExit> Reap();
  // SIGTERM to every live child, SIGKILL after `grace`; waits for all of them.
  std::vector<ChildExit> StopAll(std::chrono::milliseconds grace = std::chrono::seconds(5));
  // Sends `signo` to the named child. False if it is not running.
  bool Signal(const std::string& name, int signo);
  size_t running() const;
  std::vector<std::string> names() const;

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = 0;
    bool alive = false;
  };
  std::vector<Child> children_;
};

// The scheduling priority (nice value) a service runs at: the alert path (simulator, language
// encoder, attention fusion, corrector) at -5, so that a reminder's few hundred microseconds of
// work never queue behind a frame; the renderer at +5, which on a busy machine costs it
// throughput, not frames (the simulator waits for it); the rest at 0 (the recorder's writer
// thread lowers itself: its DDS side stamps the log times and must be prompt). A child that
// may not raise its priority (no CAP_SYS_NICE) runs at 0 and says so in its log.
int ServiceNice(const std::string& program_name);

// The directory of the running executable (build/bin), where the service binaries are.
std::string BinDir();

}  // namespace h2r::front
