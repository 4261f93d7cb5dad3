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
  std::vector<std::string> env;    // "NAME=value", set in the child's environment (its
                                   // DDS Security identity's CYCLONEDDS_URI)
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
  // ServicePriorityOf(its program's name). Returns false with *error when it cannot be started.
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

// How a service is scheduled. The alert path (simulator, language encoder, attention fusion,
// corrector) runs SCHED_FIFO at priority 1, so that a reminder's few hundred microseconds of work
// never wait behind the renderer's llvmpipe threads on a busy machine (each is event-driven and
// sleeps between messages; the simulator is paced and waits for frames, and the kernel's RT
// throttling keeps 5 % of each second for the rest). Where SCHED_FIFO is not permitted (no
// CAP_SYS_NICE) it runs at nice -5, else at 0, and says so in its log. The renderer runs at
// +5, which on a busy machine costs it throughput, not frames (the simulator waits for it); the
// rest as the parent (h2r-recorder raises its own DDS side to SCHED_FIFO, which stamps the log
// times, and lowers its writer thread).
struct ServicePriority {
  bool realtime = false;  // SCHED_FIFO, priority 1
  int nice = 0;           // without realtime, or where it is not permitted
};
ServicePriority ServicePriorityOf(const std::string& program_name);

// The directory of the running executable (build/bin), where the service binaries are.
std::string BinDir();

}  // namespace h2r::front
