// Child processes of `h2r launch` and `h2r study`: started, watched, stopped, never orphaned.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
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
  bool failed = false;             // exited non-zero or was killed by a signal
  // Under a RestartPolicy: a failed child is started again after `restart_in`, or, its
  // restarts used up, stays down (`gave_up`).
  bool restarting = false;
  std::chrono::milliseconds restart_in{0};
  bool gave_up = false;
  std::string Describe() const;    // "h2r-corrector (pid 123) exited with status 3"
};

// How failed children are started again, as systemd's Restart=on-failure does with
// RestartSec, StartLimitBurst and StartLimitIntervalSec: a child that exits non-zero or dies of a
// signal is restarted after a back-off that doubles from `first_backoff` up to `max_backoff`
// (reset once the child has run `window` without failing), at most `max_restarts` times within
// `window`; past that it is given up. A child that exits 0 is never restarted.
struct RestartPolicy {
  bool enabled = false;
  int max_restarts = 5;
  std::chrono::milliseconds first_backoff{500};
  std::chrono::milliseconds max_backoff{8000};
  std::chrono::seconds window{300};
};

// A child started again by the policy.
struct ChildRestart {
  std::string name;
  pid_t old_pid = 0;
  pid_t pid = 0;                   // 0 when the restart itself failed (see error)
  int restart = 0;                 // 1 for the first restart of this child
  std::string error;
};

class Supervisor final {
 public:
  explicit Supervisor(RestartPolicy policy = {}) : policy_(policy) {}
  ~Supervisor();  // StopAll()
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Starts a child; it dies with us (PR_SET_PDEATHSIG) even if we are killed, and runs at
  // ServicePriorityOf(its program's name). Returns false with *error when it cannot be started.
  bool Start(const ChildSpec& spec, std::string* error);
  // Children that exited since the last call (reaped). Under an enabled RestartPolicy a
  // failed one is scheduled to start again (ChildExit::restarting); RestartDue() starts it.
  std::vector<ChildExit> Reap();
  // Starts the children whose back-off has passed; returns what it started (or failed to).
  std::vector<ChildRestart> RestartDue();
  // Children waiting for their restart.
  size_t restarts_pending() const;
  // The pid of the named running child, 0 when it is not running.
  pid_t pid(const std::string& name) const;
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
    // Restart bookkeeping (RestartPolicy).
    std::optional<std::chrono::steady_clock::time_point> restart_at;
    std::vector<std::chrono::steady_clock::time_point> failures;  // within the window
    std::chrono::steady_clock::time_point started;
    std::chrono::milliseconds backoff{0};
    int restarts = 0;
    pid_t old_pid = 0;
  };
  bool Spawn(Child& child, std::string* error);
  RestartPolicy policy_;
  bool stopping_ = false;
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
