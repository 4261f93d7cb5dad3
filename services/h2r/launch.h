// `h2r launch`: services as supervised child processes.
#pragma once

#include <string>
#include <vector>

namespace h2r::front {

struct LaunchOptions {
  std::vector<std::string> services;  // empty: all eight
  uint32_t domain = 0;
  std::string out_dir = "recordings";  // the recorder's --out
  std::string log_dir;                 // "" : children inherit our stdout/stderr
};

// Starts the services and supervises them until SIGINT/SIGTERM or until every one has
// ended; a child that dies is reported with its name and exit status. Returns the exit code:
// 0 after a signal with every child stopped, 1 when children died on their own.
int RunLaunch(const LaunchOptions& options);

}  // namespace h2r::front
