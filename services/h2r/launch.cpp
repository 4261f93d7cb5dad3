#include "launch.h"

#include <cstdlib>
#include <iostream>
#include <thread>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "study.h"
#include "supervisor.h"

namespace h2r::front {

int RunLaunch(const LaunchOptions& o) {
  bus::ShutdownSignal shutdown;
  for (const std::string& s : o.services) {
    bool known = false;
    for (const std::string& a : AllServices()) known |= a == s;
    if (!known) {
      std::cerr << "h2r launch: unknown service '" << s << "'; services:";
      for (const std::string& a : AllServices()) std::cerr << " " << a;
      std::cerr << "\n";
      return bus::kExitUsage;
    }
  }
  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  Supervisor supervisor;
  const std::string bin = BinDir();
  for (const std::string& name : o.services.empty() ? AllServices() : o.services) {
    ChildSpec spec;
    spec.name = name;
    spec.argv = {bin + "/" + name, "--domain", std::to_string(o.domain)};
    if (name == "h2r-recorder") spec.argv.insert(spec.argv.end(), {"--out", o.out_dir});
    if (!o.log_dir.empty()) spec.log_path = o.log_dir + "/" + name + ".log";
    std::string error;
    if (!supervisor.Start(spec, &error)) {
      std::cerr << "h2r launch: " << error << "\n";
      supervisor.StopAll();
      return bus::kExitFailure;
    }
    std::cerr << "h2r launch: started " << name << "\n";
  }
  bool died = false;
  while (!shutdown.requested() && supervisor.running() > 0) {
    for (const ChildExit& e : supervisor.Reap()) {
      std::cerr << "h2r launch: " << e.Describe() << "\n";
      died = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (const ChildExit& e : supervisor.StopAll()) {
    std::cerr << "h2r launch: stopped " << e.Describe() << "\n";
  }
  return died && !shutdown.requested() ? bus::kExitFailure : bus::kExitOk;
}

}  // namespace h2r::front
