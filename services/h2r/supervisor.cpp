#include "supervisor.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <thread>

namespace h2r::front {

namespace fs = std::filesystem;

std::string ChildExit::Describe() const {
  std::string s = name + " (pid " + std::to_string(pid) + ")";
  if (WIFEXITED(status)) return s + " exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    return s + " was killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
           strsignal(WTERMSIG(status)) + ")";
  }
  return s + " ended (status " + std::to_string(status) + ")";
}

ServicePriority ServicePriorityOf(const std::string& program_name) {
  static const std::map<std::string, ServicePriority> kPriority = {
      {"h2r-simulator", {true, -5}},
      {"h2r-language-encoder", {true, -5}},
      {"h2r-attention-fusion", {true, -5}},
      {"h2r-corrector", {true, -5}},
      {"h2r-renderer", {false, 5}}};
  const auto it = kPriority.find(program_name);
  return it == kPriority.end() ? ServicePriority{} : it->second;
}

Supervisor::~Supervisor() { StopAll(); }

bool Supervisor::Start(const ChildSpec& spec, std::string* error) {
  Child child;
  child.spec = spec;
  if (!Spawn(child, error)) return false;
  children_.push_back(std::move(child));
  return true;
}

bool Supervisor::Spawn(Child& child, std::string* error) {
  const ChildSpec& spec = child.spec;
  if (spec.argv.empty()) {
    *error = spec.name + ": no program";
    return false;
  }
  if (access(spec.argv[0].c_str(), X_OK) != 0) {
    *error = spec.name + ": cannot execute " + spec.argv[0] + ": " + strerror(errno);
    return false;
  }
  const ServicePriority priority =
      ServicePriorityOf(fs::path(spec.argv[0]).filename().string());
  // The child's environment, made before fork: ours with spec.env set over it.
  std::vector<std::string> env_strings = spec.env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    const std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const std::string& s : spec.env) replaced |= s.substr(0, s.find('=')) == name;
    if (!replaced) env_strings.push_back(entry);
  }
  std::vector<char*> envp;
  for (const std::string& e : env_strings) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    *error = spec.name + ": fork: " + strerror(errno);
    return false;
  }
  if (pid == 0) {
    // The child: die with the parent, default signal handling, own log, exec.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    setpgid(0, 0);
    if (!spec.log_path.empty()) {
      const int fd = open(spec.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
    }
    // Before exec, so that every thread the service starts (its DDS threads too) inherits it.
    bool fifo = false;
    if (priority.realtime) {
      sched_param param{};
      param.sched_priority = 1;
      fifo = sched_setscheduler(0, SCHED_FIFO, &param) == 0;
      if (!fifo) {
        dprintf(STDERR_FILENO, "%s: SCHED_FIFO not permitted (%s); falling back to nice\n",
                spec.name.c_str(), strerror(errno));
      }
    }
    if (!fifo && priority.nice != 0 && setpriority(PRIO_PROCESS, 0, priority.nice) != 0) {
      dprintf(STDERR_FILENO, "%s: nice %d not permitted (%s); running at nice 0\n",
              spec.name.c_str(), priority.nice, strerror(errno));
    }
    std::vector<char*> argv;
    for (const std::string& a : spec.argv) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  child.pid = pid;
  child.alive = true;
  child.started = std::chrono::steady_clock::now();
  return true;
}

std::vector<ChildExit> Supervisor::Reap() {
  std::vector<ChildExit> exits;
  for (Child& c : children_) {
    if (!c.alive) continue;
    int status = 0;
    if (waitpid(c.pid, &status, WNOHANG) != c.pid) continue;
    c.alive = false;
    ChildExit e{c.spec.name, c.pid, status};
    e.failed = !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    if (e.failed && policy_.enabled && !stopping_) {
      // Failures older than the window no longer count, and a child that ran a whole window
      // starts its back-off afresh.
      const auto now = std::chrono::steady_clock::now();
      std::erase_if(c.failures, [&](auto t) { return now - t > policy_.window; });
      if (now - c.started > policy_.window) c.backoff = std::chrono::milliseconds(0);
      c.failures.push_back(now);
      if (static_cast<int>(c.failures.size()) > policy_.max_restarts) {
        e.gave_up = true;
      } else {
        c.backoff = c.backoff.count() == 0 ? policy_.first_backoff
                                           : std::min(c.backoff * 2, policy_.max_backoff);
        c.restart_at = now + c.backoff;
        c.old_pid = c.pid;
        e.restarting = true;
        e.restart_in = c.backoff;
      }
    }
    exits.push_back(e);
  }
  return exits;
}

std::vector<ChildRestart> Supervisor::RestartDue() {
  std::vector<ChildRestart> started;
  const auto now = std::chrono::steady_clock::now();
  for (Child& c : children_) {
    if (c.alive || !c.restart_at || now < *c.restart_at || stopping_) continue;
    c.restart_at.reset();
    ChildRestart r;
    r.name = c.spec.name;
    r.old_pid = c.old_pid;
    r.restart = ++c.restarts;
    if (Spawn(c, &r.error)) r.pid = c.pid;
    started.push_back(std::move(r));
  }
  return started;
}

size_t Supervisor::restarts_pending() const {
  size_t n = 0;
  for (const Child& c : children_) n += !c.alive && c.restart_at.has_value();
  return n;
}

pid_t Supervisor::pid(const std::string& name) const {
  for (const Child& c : children_) {
    if (c.alive && c.spec.name == name) return c.pid;
  }
  return 0;
}

std::vector<ChildExit> Supervisor::StopAll(std::chrono::milliseconds grace) {
  stopping_ = true;  // nothing is restarted any more
  for (Child& c : children_) c.restart_at.reset();
  for (const Child& c : children_) {
    if (c.alive) kill(c.pid, SIGTERM);
  }
  std::vector<ChildExit> exits;
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (running() > 0) {
    for (ChildExit& e : Reap()) exits.push_back(std::move(e));
    if (running() == 0) break;
    if (std::chrono::steady_clock::now() > deadline) {
      for (const Child& c : children_) {
        if (c.alive) kill(c.pid, SIGKILL);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return exits;
}

bool Supervisor::Signal(const std::string& name, int signo) {
  for (const Child& c : children_) {
    if (c.alive && c.spec.name == name) return kill(c.pid, signo) == 0;
  }
  return false;
}

size_t Supervisor::running() const {
  size_t n = 0;
  for (const Child& c : children_) n += c.alive ? 1 : 0;
  return n;
}

std::vector<std::string> Supervisor::names() const {
  std::vector<std::string> n;
  for (const Child& c : children_) n.push_back(c.spec.name);
  return n;
}

std::string BinDir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

}  // namespace h2r::front
