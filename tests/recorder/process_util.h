// Test helpers for tests that run real h2r processes: spawn, wait with a limit, read files,
// run shell commands, private temporary directories and DDS domains.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace h2r::recorder::testing {

/// A DDS domain in 201..230 for this test process. Each test binary that joins DDS has a band
/// of domains of its own (bus_test 1-20, study_test 21-60, swap_test 61-100, netns_test
/// 101-200, the recorder tests 201-230), so tests that ctest runs side by side never share a
/// domain; the process id spreads concurrent runs of one binary over its band.
inline int PrivateDomain(int offset) { return 201 + (getpid() * 3 + offset) % 30; }

/// A fresh, empty directory under the system temp dir, removed by the caller.
inline std::filesystem::path FreshTempDir(const std::string& name) {
  namespace fs = std::filesystem;
  fs::path p = fs::temp_directory_path() / ("h2r-rec-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

/// Starts `args` (args[0] an absolute path) with stderr to `log`, stdout to /dev/null.
inline pid_t Spawn(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!freopen(log.c_str(), "w", stderr) || !freopen("/dev/null", "w", stdout)) _exit(126);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// Waits for `pid` at most `limit`, then SIGKILLs and reaps it. Returns its exit code, or -1
/// when it died of a signal or had to be killed.
inline int WaitFor(pid_t pid, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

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

/// Runs `command` through the shell; returns its stdout and sets *exit_code.
inline std::string RunCommand(const std::string& command, int* exit_code) {
  std::string output;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    *exit_code = -1;
    return output;
  }
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  const int status = ::pclose(pipe);
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return output;
}

/// Why the reference readers cannot run here ("" when they can).
inline std::string ReferenceReadersMissing() {
  namespace fs = std::filesystem;
  const fs::path js_dir = fs::path(H2R_SOURCE_DIR) / "tests/recorder/js";
  if (!fs::exists(js_dir / "node_modules/@mcap/core")) {
    return (js_dir / "node_modules").string() + " is absent: run `npm ci` in " + js_dir.string();
  }
  int rc = 0;
  RunCommand("node --version", &rc);
  return rc == 0 ? "" : "node is not installed";
}

/// The reference reader command over `files` (stderr merged into stdout).
inline std::string ReferenceReaderCommand(const std::vector<std::string>& files) {
  std::string command =
      "node '" + std::string(H2R_SOURCE_DIR) + "/tests/recorder/js/read_mcap.mjs'";
  for (const std::string& f : files) command += " '" + f + "'";
  return command + " 2>&1";
}

}  // namespace h2r::recorder::testing
