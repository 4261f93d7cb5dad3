#include "console_study.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "participant/console_plan.h"

namespace h2r::front {
namespace fs = std::filesystem;

bool PrepareConsoleStudy(const StudyOptions& o, const std::vector<EpisodeRequest>& plan,
                         ConsoleStudy* c, std::string* error) {
  const fs::path dir = fs::path(o.out_dir) / "console";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    *error = "cannot create " + dir.string() + ": " + ec.message();
    return false;
  }
  // One place per participant, their episodes in the plan's order.
  std::vector<participant::Slot> slots;
  for (const EpisodeRequest& r : plan) {
    if (slots.empty() || slots.back().participant != r.participant) {
      slots.push_back({r.participant, {}});
    }
    slots.back().episodes.push_back(r);
  }
  const std::string study_id = plan.empty() ? "s1" : plan.front().study_id;
  c->plan_path = (dir / "console_plan.json").string();
  c->address_file = (dir / "address.json").string();
  c->simulator_config = (dir / "simulator.yaml").string();
  c->renderer_config = (dir / "renderer.yaml").string();
  c->recorder_config = (dir / "recorder.yaml").string();
  fs::remove(c->address_file, ec);
  std::ofstream(c->plan_path) << participant::PlanToJson(study_id, slots).dump(2) << "\n";
  // People watch in real time, each participant on an episode of their own at once.
  const int at_once = std::clamp(static_cast<int>(slots.size()), 1, 8);
  std::ofstream(c->simulator_config) << "max_real_time_factor: 1\nmax_concurrent_episodes: "
                                     << at_once << "\n";
  std::ofstream(c->renderer_config) << "observer: true\n";  // the people's view too
  // A person rates their trust after the outcome in their own time: the episode's file stays
  // open for it (the recorder closes every file when the study stops it).
  std::ofstream(c->recorder_config) << "close_after_s: " << o.episode_timeout_s << "\n";
  for (const std::string& f :
       {c->plan_path, c->simulator_config, c->renderer_config, c->recorder_config}) {
    if (!fs::exists(f)) {
      *error = "cannot write " + f;
      return false;
    }
  }
  return true;
}

std::vector<std::string> ConsoleServices(std::vector<std::string> services) {
  for (std::string& s : services) {
    if (s == "h2r-instructor") s = "h2r-console";
  }
  return services;
}

std::vector<std::string> ConsoleServiceArgs(const std::string& service, const StudyOptions& o,
                                            const ConsoleStudy& c) {
  if (service == "h2r-console") {
    std::vector<std::string> args = {"--plan", c.plan_path, "--listen", o.listen,
                                     "--address-file", c.address_file};
    if (!o.access_code.empty()) args.insert(args.end(), {"--access-code", o.access_code});
    return args;
  }
  if (service == "h2r-simulator") return {"--config", c.simulator_config};
  if (service == "h2r-renderer") return {"--config", c.renderer_config};
  if (service == "h2r-recorder") return {"--config", c.recorder_config};
  return {};
}

std::vector<EpisodeRequest> NotStarted(const std::vector<EpisodeRequest>& plan,
                                       const std::vector<EpisodeRequest>& started) {
  std::map<std::string, std::string> renamed;  // planned participant -> the id they entered
  std::vector<bool> ran(plan.size(), false);
  for (const EpisodeRequest& s : started) {
    for (size_t i = 0; i < plan.size(); ++i) {
      if (plan[i].seed == s.seed && plan[i].case_number == s.case_number) {
        ran[i] = true;
        renamed[plan[i].participant] = s.participant;
      }
    }
  }
  std::vector<EpisodeRequest> left;
  for (size_t i = 0; i < plan.size(); ++i) {
    if (ran[i]) continue;
    EpisodeRequest r = plan[i];
    if (auto it = renamed.find(r.participant); it != renamed.end() && it->second != r.participant) {
      r.participant = it->second;
      r.episode_id = r.study_id + "-" + r.participant + "-" + std::string(Name(r.scenario)) + "-" +
                     std::string(Name(r.mistake));
    }
    left.push_back(std::move(r));
  }
  return left;
}

bool AnnounceConsole(const ConsoleStudy& c, double wait_s, std::ostream& out) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  nlohmann::json a;
  while (true) {
    std::ifstream in(c.address_file);
    if (in) a = nlohmann::json::parse(in, nullptr, false);
    if (a.is_object() && a.contains("url")) break;
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const std::string url = a.value("url", "");
  const std::string code = a.value("access_code", ""), monitor = a.value("monitor_code", "");
  out << "h2r study: participants, open " << url
      << (code.empty() ? "" : "  (access code " + code + ")") << "\n"
      << "h2r study: researcher, open " << url << "monitor"
      << (monitor.empty() ? "" : "  (monitor code " + monitor + ")") << "\n"
      << "h2r study: waiting for participants (Ctrl-C ends the study and writes the report)\n";
  return true;
}

}  // namespace h2r::front
