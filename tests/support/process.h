// Helpers for tests that run real h2r processes: private DDS domains and temporary
// directories, spawning with a log, waiting with a limit, reading files, running shell
// commands, and finding the services a test left on its domain. Every integration test
// includes this one header instead of keeping its own copy.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace h2r::testing {

/// A DDS domain for this test process in [first, first + count). Each test binary that joins
/// DDS has a band of domains of its own, so tests that ctest runs side by side never share a
/// domain; the process id spreads concurrent runs of one binary over its band. The bands:
///   bus_test 1-20, study_test 21-40, robust_test 41-60, swap_test 61-80, defence_test 81-90,
///   secure_study_test 91-100, netns_test 101-160, console_browser_test 161-200, the recorder
///   tests 201-230 (Cyclone's largest domain id is 230).
inline int PrivateDomain(int first, int count, int offset = 0) {
  return first + (static_cast<int>(getpid()) * 7 + offset) % count;
}

/// `<tmp>/h2r-<prefix>-<pid>-<name>`, with whatever was there removed (a file or a folder the
/// test is about to make); the caller removes it.
inline std::filesystem::path TempPath(const std::string& prefix, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path p =
      fs::temp_directory_path() / ("h2r-" + prefix + "-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(p);
  return p;
}

/// TempPath(prefix, name), created as an empty directory.
inline std::filesystem::path FreshTempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = TempPath(prefix, name);
  std::filesystem::create_directories(p);
  return p;
}

/// Starts `args` (args[0] a path, or a program on $PATH such as "node") in a process group of
/// its own (so that `kill(-pid, ...)` reaches everything it starts), in `cwd` when given, stderr
/// to `log`, stdout to /dev/null.
inline pid_t Spawn(const std::vector<std::string>& args, const std::filesystem::path& log,
                   const std::filesystem::path& cwd = {}) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    if (!freopen(log.c_str(), "w", stderr) || !freopen("/dev/null", "w", stdout)) _exit(126);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// Waits for `pid` at most `limit`, then SIGKILLs its process group and reaps it. Returns its
/// exit code, or -1 when it died of a signal or had to be killed.
inline int Wait(pid_t pid, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(-pid, SIGKILL);
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

/// SIGTERM, then at most `grace` for it to exit, then SIGKILL to its whole process group.
inline void Stop(pid_t pid, std::chrono::milliseconds grace = std::chrono::seconds(20)) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  Wait(pid, grace);
}

/// The whole file ("" when it cannot be read).
inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Waits at most `limit` until the file `log` contains `text`; false if it never did.
inline bool WaitForText(const std::filesystem::path& log, const std::string& text,
                        std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (Slurp(log).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

/// Runs `command` through the shell. Returns its exit code (-1: it could not run, or died of a
/// signal) and its standard output (add " 2>&1" to the command for stderr too).
inline std::pair<int, std::string> RunCommand(const std::string& command) {
  std::string output;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return {-1, output};
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

/// The pids of processes still running `.../<name> ... --domain D ...`; a `name` that ends in
/// '-' is a prefix ("h2r-": every service), any other must be the whole binary name.
inline std::vector<pid_t> ServicesOnDomain(int domain, const std::string& name = "h2r-") {
  namespace fs = std::filesystem;
  std::vector<pid_t> pids;
  const std::string binary = "/" + name + (name.ends_with('-') ? "" : " ");
  const std::string flag = "--domain " + std::to_string(domain) + " ";
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string pid = entry.path().filename();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = Slurp(entry.path() / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find(binary) != std::string::npos && cmd.find(flag) != std::string::npos) {
      pids.push_back(std::stoi(pid));
    }
  }
  return pids;
}

}  // namespace h2r::testing
