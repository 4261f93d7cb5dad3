// `h2r study --console`: the study with real people. The console (h2r-console) takes the
// simulated instructor's place; the participants pace the study from their browsers (each
// episode starts when its participant presses Start), and the study collects and reports the
// episodes as for a simulated panel.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "messages.h"
#include "study.h"

namespace h2r::front {

// Files a console study hands its services, under <out>/console/.
struct ConsoleStudy {
  std::string plan_path;         // console_plan.json: each participant place and its episodes
  std::string address_file;      // where h2r-console writes its URL and codes
  std::string simulator_config;  // real time (max_real_time_factor 1)
  std::string renderer_config;   // the observer camera on
  std::string recorder_config;   // a file stays open until the person's last rating
};

// Writes the plan and the configurations. False with *error when a file cannot be written.
bool PrepareConsoleStudy(const StudyOptions& options, const std::vector<EpisodeRequest>& plan,
                         ConsoleStudy* console, std::string* error);
// The service list of a console study: h2r-console in the instructor's place.
std::vector<std::string> ConsoleServices(std::vector<std::string> services);
// Extra command-line arguments of `service` in a console study.
std::vector<std::string> ConsoleServiceArgs(const std::string& service,
                                            const StudyOptions& options,
                                            const ConsoleStudy& console);
// The planned episodes nobody started, named as the console would have named them: a
// participant who entered their own id has their episodes renamed after it (a started request
// is matched to its planned episode by seed and case).
std::vector<EpisodeRequest> NotStarted(const std::vector<EpisodeRequest>& plan,
                                       const std::vector<EpisodeRequest>& started);
// Prints where participants and the researcher connect (and the access codes when the console
// listens beyond 127.0.0.1), once the console has written its address (up to `wait_s`).
bool AnnounceConsole(const ConsoleStudy& console, double wait_s, std::ostream& out);

}  // namespace h2r::front
