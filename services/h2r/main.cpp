// h2r: the front end. `h2r <command> --help` for each command.
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "launch.h"
#include "study.h"
#include "trust_stats.h"

namespace {

using namespace h2r;

// The default panel of `h2r study` with no options: the largest panel that finishes within
// 15 minutes on a 2-core machine (README, "The main job").
constexpr int kDefaultParticipants = 25;

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? comma : comma - start);
    if (!item.empty()) out.push_back(item.rfind("h2r-", 0) == 0 ? item : "h2r-" + item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r: the H2R-AT trust-repair system (Luo et al.): a robot arm errs, a person "
               "says what is wrong,\nthe robot transfers the person's attention onto its "
               "camera image and corrects itself."};
  app.require_subcommand(1);
  uint32_t domain = 0;
  if (const char* env = std::getenv("H2R_DOMAIN")) domain = std::strtoul(env, nullptr, 10);

  // h2r study
  front::StudyOptions study;
  std::string study_services;
  bool no_launch = false;
  CLI::App* study_cmd = app.add_subcommand("study", "run the trust-repair study end to end");
  study_cmd->add_option("--participants", study.participants,
                        "simulated participants (default " + std::to_string(kDefaultParticipants) +
                            "; the paper had 252)")
      ->check(CLI::Range(1, 100000));
  study_cmd->add_option("--grid", study.grid, "paper: the paper's 4 cases; full: 2 scenarios x 4 "
                                              "mistakes")
      ->check(CLI::IsMember({"paper", "full"}));
  study_cmd->add_option("--seed", study.seed, "study seed (layouts, participants)");
  study_cmd->add_option("--domain", domain, "DDS domain (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));
  study_cmd->add_option("--out", study.out_dir, "output directory (report.json, report.md, "
                                                "trust.csv, trust_curves.png, recordings/)");
  study_cmd->add_flag("--no-launch", no_launch, "use services already running on the domain");
  study_cmd->add_option("--concurrency", study.concurrency, "episodes in flight at once")
      ->check(CLI::Range(1, 64));
  study_cmd->add_option("--reminders", study.reminders_file,
                        "JSONL of {scenario, mistake, seed, text}: run exactly these episodes "
                        "with these words")
      ->check(CLI::ExistingFile);
  study_cmd->add_option("--model", study.model, "model checkpoint for encoder and fusion, or "
                                                "'none'");
  study_cmd->add_option("--services", study_services, "launch only these services (a,b,...)");
  study_cmd->add_option("--correction-deadline", study.correction_deadline_s,
                        "wall seconds the paused arm waits for a correction");
  study_cmd->add_option("--episode-timeout", study.episode_timeout_s,
                        "wall seconds before an episode with no outcome fails");

  // h2r launch
  front::LaunchOptions launch;
  std::string launch_services;
  CLI::App* launch_cmd = app.add_subcommand("launch", "start services as supervised processes");
  launch_cmd->add_option("--services", launch_services, "comma-separated (default: all eight)");
  launch_cmd->add_option("--domain", domain, "DDS domain (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));
  launch_cmd->add_option("--out", launch.out_dir, "the recorder's output directory");
  launch_cmd->add_option("--logs", launch.log_dir, "write each service's output to DIR/<name>.log");

  // h2r trust-stats
  std::string csv;
  bool json = false;
  CLI::App* trust_cmd = app.add_subcommand("trust-stats", "the paper's trust analysis of a CSV "
                                                          "of trust reports");
  trust_cmd->add_option("--csv", csv, "CSV with participant,scenario,case,phase,level")
      ->required();
  trust_cmd->add_flag("--json", json, "print JSON instead of tables");

  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;

  if (study_cmd->parsed()) {
    study.domain = domain;
    study.launch = !no_launch;
    if (study.participants == 0) study.participants = kDefaultParticipants;
    study.services = SplitList(study_services);
    return front::RunStudy(study);
  }
  if (launch_cmd->parsed()) {
    launch.domain = domain;
    launch.services = SplitList(launch_services);
    return front::RunLaunch(launch);
  }
  if (trust_cmd->parsed()) return trust::TrustStatsMain(csv, json, std::cout, std::cerr);
  return bus::kExitUsage;
}
