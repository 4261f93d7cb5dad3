// h2r: the front end. `h2r <command> --help` for each command.
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "dataset.h"
#include "diff.h"
#include "foxglove_bridge.h"
#include "recordings.h"
#include "model/train.h"
#include "model/model_flag.h"
#include "launch.h"
#include "sheets.h"
#include "secure_env.h"
#include "study.h"
#include "analysis/trust_stats.h"

namespace {

using namespace h2r;

// The default panel of `h2r study` with no options: the paper's 252 participants (1,008
// episodes of its four cases; docs/notebook.md, "The default study size").
constexpr int kDefaultParticipants = 252;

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

// "h2r study --reminders 'my set.jsonl'": argv as typed, each argument quoted for a POSIX shell
// where it needs it, so that the report's command can be pasted back. An access code is not
// written down.
std::string CommandLine(int argc, char** argv) {
  std::string line = "h2r";
  for (int i = 1; i < argc; ++i) {
    const bool secret = std::string_view(argv[i - 1]) == "--access-code";
    const std::string a = secret ? "<hidden>"
                          : std::string_view(argv[i]).starts_with("--access-code=")
                              ? "--access-code=<hidden>"
                              : argv[i];
    const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyz"
                                                         "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                         "0123456789-_./=:,+@%") == std::string::npos;
    line += ' ';
    if (plain) {
      line += a;
      continue;
    }
    line += '\'';
    for (char c : a) line += c == '\'' ? std::string("'\\''") : std::string(1, c);
    line += '\'';
  }
  return line;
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
                            ", the paper's panel)")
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
  study_cmd->add_option("--concurrency", study.concurrency,
                        "episodes in flight at once (default: " +
                            std::to_string(front::kLockstepConcurrency) +
                            " in lockstep, 1 in real time); a participant's own episodes run one "
                            "after another")
      ->check(CLI::Range(1, 64));
  study_cmd->add_option("--simulators", study.simulators,
                        "simulators and renderers to launch (default 2 in lockstep, 1 in real "
                        "time): each episode goes to the "
                        "least loaded simulator, and renderer k of N draws the episodes whose id "
                        "hashes to k")
      ->check(CLI::Range(1, 16));
  study_cmd->add_option("--camera-rate", study.camera_rate_hz,
                        "robot camera frames per second of sim time (default " +
                            front::FormatRate(front::kLockstepCameraRateHz) +
                            " in lockstep, 15 in real time); the fusion still takes the frame "
                            "shown 2/15 s before the alert")
      ->check(CLI::Range(1.0, 120.0));
  study_cmd->add_flag("--explain", study.explain,
                      "the corrector says in logs/h2r-corrector.log why it chose each correction "
                      "(the words as read, each candidate's attention share, looks and grounding "
                      "score)");
  bool real_time = false, lockstep_flag = false;
  study_cmd->add_flag("--lockstep", lockstep_flag,
                      "sim time is the only clock (the default for the simulated panel): the "
                      "simulator waits for the frames, the participant's reminder and the "
                      "correction, so the outcome is the same on any machine under any load; "
                      "the correction path's wall-clock latency is still measured");
  study_cmd->add_flag("--real-time", real_time,
                      "paced by the wall clock (max 5x real time), as with people at the console "
                      "(always for --console); for latency studies")
      ->excludes("--lockstep");
  study_cmd->add_option("--confusion", study.confusion,
                        "which object a wrong region takes: nearest of the kind (default), any "
                        "other, or mix (each episode one or the other); reported apart")
      ->check(CLI::IsMember({"nearest", "any", "mix"}));
  study_cmd->add_option("--reminders", study.reminders_file,
                        "JSONL of {scenario, mistake, seed, text}: run exactly these episodes "
                        "with these words (other fields, e.g. writer and sheet, are kept in "
                        "report.json)")
      ->check(CLI::ExistingFile);
  study_cmd->add_option("--model", study.model, "model checkpoint for encoder and fusion, or "
                                                "'none'");
  study_cmd->add_option("--services", study_services, "launch only these services (a,b,...)");
  study_cmd->add_option("--correction-deadline", study.correction_deadline_s,
                        "wall seconds the paused arm waits for a correction");
  study_cmd->add_option("--episode-timeout", study.episode_timeout_s,
                        "wall seconds without news of an episode (a phase change) before it fails");
  study_cmd->add_option("--swap-grace", study.swap_grace_s,
                        "wall seconds a cleanly stopped service may take to be replaced "
                        "(live swap) before the study stops")
      ->check(CLI::Range(0.0, 3600.0));
  study_cmd->add_flag("--console", study.console,
                      "real people: h2r-console serves a page in the browser in place of the "
                      "simulated instructor; each participant starts their own episodes "
                      "(docs/console.md)");
  study_cmd->add_option("--listen", study.listen,
                        "with --console: ADDR:PORT the console serves on (default "
                        "127.0.0.1:8080; beyond 127.0.0.1 it asks for an access code)");
  front::AddSecurityOptions(study_cmd, &study.security);
  study_cmd->add_option("--access-code", study.access_code,
                        "with --console: the participants' access code (default: random "
                        "beyond 127.0.0.1)");
  std::string resume_dir;
  study_cmd->add_option("--resume", resume_dir,
                        "continue the stopped study in DIR (killed, crashed, out of disk) with the "
                        "settings it saved in DIR/study.json; what is done is not run again");
  study_cmd->add_option("--stall-timeout", study.stall_timeout_s,
                        "wall seconds a silent service may stall before it is killed and "
                        "restarted (default 30)");
  study_cmd->add_option("--max-restarts", study.max_restarts,
                        "restarts of one service within 5 minutes before the study stops "
                        "(default 5)");
  study_cmd->add_option("--max-attempts", study.max_attempts,
                        "runs of one episode that crashes or stalls disturb before it is marked "
                        "rerun_limit (default 3)");

  // h2r launch
  front::LaunchOptions launch;
  std::string launch_services;
  CLI::App* launch_cmd = app.add_subcommand("launch", "start services as supervised processes");
  launch_cmd->add_option("--services", launch_services, "comma-separated (default: all eight)");
  launch_cmd->add_option("--domain", domain, "DDS domain (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));
  launch_cmd->add_option("--out", launch.out_dir, "the recorder's output directory");
  launch_cmd->add_option("--logs", launch.log_dir, "write each service's output to DIR/<name>.log");
  launch_cmd->add_option("--manifest", launch.manifest, "launch manifest (deploy/manifests/)")
      ->check(CLI::ExistingFile);
  launch_cmd->add_option("--host", launch.host, "with --manifest: the host group to start");
  launch_cmd->add_flag("--print-cyclonedds", launch.print_cyclonedds,
                       "with --manifest: print the group's Cyclone DDS configuration and exit");
  launch_cmd->add_flag("--dry-run", launch.dry_run, "print the command lines and exit");
  launch_cmd->add_flag("--lockstep", launch.lockstep,
                       "run the simulator, the attention fusion and the corrector with --lockstep, "
                       "for `h2r study --no-launch` in lockstep (the default study clock)");
  launch_cmd->add_option("--camera-rate", launch.camera_rate_hz,
                         "robot camera frames per second of sim time for the simulator, the "
                         "renderer and the fusion (default with --lockstep: " +
                             front::FormatRate(front::kLockstepCameraRateHz) +
                             ", as h2r study; else the services' own, 15)")
      ->check(CLI::Range(1.0, 120.0));
  front::AddSecurityOptions(launch_cmd, &launch.security);

  // h2r trust-stats
  std::string csv;
  bool json = false;
  CLI::App* trust_cmd = app.add_subcommand("trust-stats", "the paper's trust analysis of a CSV "
                                                          "of trust reports");
  trust_cmd->add_option("--csv", csv, "CSV with participant,scenario,case,phase,level")
      ->required();
  trust_cmd->add_flag("--json", json, "print JSON instead of tables");

  // h2r dataset / train / eval
  front::DatasetOptions dataset;
  CLI::App* dataset_cmd = app.add_subcommand("dataset", "labelled samples from the simulator, "
                                                        "renderer and reminder generator");
  dataset_cmd->add_option("--samples", dataset.samples, "samples to make")
      ->check(CLI::Range(1, 10000000));
  dataset_cmd->add_option("--seed", dataset.seed, "layouts, mistakes, people");
  dataset_cmd->add_option("--split", dataset.split, "train: training paraphrase families; "
                                                    "test: only the held-out ones")
      ->check(CLI::IsMember({"train", "test"}));
  dataset_cmd->add_option("--out", dataset.out_dir, "output directory")->required();
  dataset_cmd->add_option("--threads", dataset.threads, "simulation threads")
      ->check(CLI::Range(1, 64));
  std::vector<std::string> dataset_mistakes;
  dataset_cmd->add_option("--mistake", dataset_mistakes,
                          "only episodes with this mistake; repeat for several (default: all four)")
      ->check(CLI::IsMember({"wrong_action", "wrong_region", "wrong_pose",
                             "wrong_spatial_relation"}));
  std::vector<std::string> dataset_scenarios;
  dataset_cmd->add_option("--scenario", dataset_scenarios,
                          "only episodes in this scenario; repeat for both (default: both)")
      ->check(CLI::IsMember({"kitchen", "factory"}));
  dataset_cmd->add_option("--samples-per-episode", dataset.samples_per_episode,
                          "alert moments taken from each episode (different reaction times)")
      ->check(CLI::Range(1, 64));
  dataset_cmd->add_option("--reminders-per-frame", dataset.reminders_per_frame,
                          "samples made from each alert moment's frame, each with its own "
                          "writer and words (the simulation and the rendering are shared)")
      ->check(CLI::Range(1, 16));
  dataset_cmd->add_flag("--any-wrong-object", dataset.any_wrong_object,
                        "a wrong region takes any other object of the kind, not the nearest "
                        "(the study's episodes always take the nearest)");
  dataset_cmd->add_option("--frame-size", dataset.frame_size,
                          "stored frame size in pixels (square; the model resizes to its input)")
      ->check(CLI::Range(8, 1024));
  std::vector<std::string> train_data;
  std::string train_out;
  model::TrainOptions train;
  CLI::App* train_cmd = app.add_subcommand("train", "train the H2R-AT model from scratch");
  train_cmd->add_option("--data", train_data, "dataset directory (h2r dataset); repeat to train on several")->required();
  train_cmd->add_option("--out", train_out, "checkpoint to write")->required();
  train_cmd->add_option("--seed", train.seed, "initialisation and shuffling seed");
  train_cmd->add_option("--epochs", train.epochs, "passes over the training samples")
      ->check(CLI::Range(1, 1000));
  train_cmd->add_option("--attention-dim", train.arch.attention_dim,
                        "size of each attention layer (default 64; the default model: 128)")
      ->check(CLI::Range(1, 1024));
  train_cmd->add_option("--target-layer", train.arch.target_layer,
                        "1: a target attention layer; 2: with a bilinear match of words and "
                        "regions; 0: none")
      ->check(CLI::Range(0, 2));
  std::string eval_model = DefaultModelPath(), eval_data, eval_split = "all";
  CLI::App* eval_cmd = app.add_subcommand("eval", "score a model on held-out samples");
  eval_cmd->add_option("--model", eval_model, "checkpoint (default: the default model)");
  eval_cmd->add_option("--data", eval_data, "dataset directory")->required();
  eval_cmd->add_option("--split", eval_split, "which samples: all|train|val|test");
  std::string eval_misses;
  eval_cmd->add_option("--misses", eval_misses,
                       "also write one JSON line per sample that failed a check to this file");
  bool eval_json = false;
  eval_cmd->add_flag("--json", eval_json, "print one JSON line (the only output format)");

  // h2r sheets
  front::SheetsOptions sheets;
  CLI::App* sheets_cmd = front::AddSheetsCommand(app, &sheets);

  // h2r info / recover / score / replay
  std::string info_file;
  bool info_json = false;
  CLI::App* info_cmd = app.add_subcommand("info", "summary of a recording");
  info_cmd->add_option("FILE", info_file, "an .mcap recording")->required();
  info_cmd->add_flag("--json", info_json, "print JSON");
  std::string recover_in, recover_out;
  CLI::App* recover_cmd = app.add_subcommand("recover", "restore what can be saved of a "
                                                        "damaged recording");
  recover_cmd->add_option("IN", recover_in, "damaged .mcap")->required();
  recover_cmd->add_option("OUT", recover_out, "repaired .mcap to write")->required();
  std::vector<std::string> score_paths;
  bool score_json = false;
  CLI::App* score_cmd = app.add_subcommand("score", "the study's episodes and metrics from "
                                                    "recordings alone");
  score_cmd->add_option("PATHS", score_paths, "recordings or directories of them");
  score_cmd->add_flag("--json", score_json, "print {episodes, metrics} as JSON");
  std::vector<std::string> compare_dirs;
  score_cmd->add_option("--compare", compare_dirs, "A B: episode-by-episode table of two "
                                                   "recording sets (versions)")
      ->expected(2);
  front::DiffOptions diff;
  CLI::App* diff_cmd = app.add_subcommand(
      "diff", "whether two studies came out the same apart from the wall clock: report.json's "
              "episodes and every recording, message by message (exit 0 the same, 1 not)");
  diff_cmd->add_option("A", diff.a, "a study's --out folder, or a folder of recordings")
      ->required();
  diff_cmd->add_option("B", diff.b, "the other")->required();
  diff_cmd->add_option("--tolerance", diff.tolerance,
                       "relative tolerance for report.json's numbers (default 1e-9)")
      ->check(CLI::NonNegativeNumber);
  diff_cmd->add_option("--show", diff.shown, "differences printed (default 10; all are counted)");
  front::ReplayOptions replay;
  CLI::App* replay_cmd = app.add_subcommand("replay", "re-publish recordings with their timing");
  replay_cmd->add_option("FILES", replay.files, "recordings")->required()->check(CLI::ExistingFile);
  replay_cmd->add_option("--rate", replay.rate,
                         "speed factor (0: as fast as possible); the gaps between messages are "
                         "kept: a message sent late delays the rest, it is not caught up")
      ->check(CLI::Range(0.0, 1000.0));
  replay_cmd->add_option("--topics", replay.topics, "only topics matching this regex");
  replay_cmd->add_option("--exclude", replay.exclude, "leave out topics matching this regex");
  replay_cmd->add_option("--start-offset", replay.start_offset_s, "skip this many seconds");
  replay_cmd->add_flag("--loop", replay.loop, "start again at the end");
  front::AddSecurityOptions(replay_cmd, &replay.security);
  replay_cmd->add_option("--domain", domain, "DDS domain (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));

  // h2r bridge
  front::BridgeOptions bridge;
  bool bridge_no_views = false;
  CLI::App* bridge_cmd = app.add_subcommand(
      "bridge", "serve the bus live to Foxglove (Foxglove WebSocket protocol, "
                "foxglove.websocket.v1): every h2r topic and the Foxglove views; clients may "
                "publish h2r/Reminder (cdr, or json with episode_id and text)");
  bridge_cmd->add_option("--address", bridge.address, "address to listen on")
      ->capture_default_str();
  bridge_cmd->add_option("--port", bridge.port, "TCP port (0: any free one)")
      ->capture_default_str();
  bridge_cmd->add_flag("--no-views", bridge_no_views,
                       "offer only the h2r topics, not the Foxglove views");
  bridge_cmd->add_option("--domain", domain, "DDS domain (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));

  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  if (bridge_cmd->parsed()) {
    bridge.domain = domain;
    bridge.views = !bridge_no_views;
    return front::RunBridge(bridge);
  }
  if (info_cmd->parsed()) return front::RunInfo(info_file, info_json);
  if (diff_cmd->parsed()) return front::RunDiff(diff, std::cout, std::cerr);
  if (sheets_cmd->parsed()) return front::RunSheets(sheets);
  if (recover_cmd->parsed()) return front::RunRecover(recover_in, recover_out);
  if (score_cmd->parsed()) {
    if (!compare_dirs.empty()) {
      if (!score_paths.empty()) {
        std::cerr << "h2r score: give either PATHS or --compare A B\n";
        return bus::kExitUsage;
      }
      return front::RunCompare(compare_dirs[0], compare_dirs[1], score_json);
    }
    if (score_paths.empty()) {
      std::cerr << "h2r score: PATHS or --compare A B is required (h2r score --help)\n";
      return bus::kExitUsage;
    }
    return front::RunScore(score_paths, score_json);
  }
  if (replay_cmd->parsed()) {
    replay.domain = domain;
    return front::RunReplay(replay);
  }
  if (dataset_cmd->parsed()) {
    // The names were checked by CLI11 against the printed names Parse<> reads.
    for (const std::string& name : dataset_mistakes) dataset.mistakes.push_back(*Parse<Mistake>(name));
    for (const std::string& name : dataset_scenarios) {
      dataset.scenarios.push_back(*Parse<Scenario>(name));
    }
    return front::RunDataset(dataset);
  }
  if (train_cmd->parsed()) return model::TrainMain(train_data, train_out, train, std::cout, std::cerr);
  if (eval_cmd->parsed()) return model::EvalMain(eval_model, eval_data, eval_split, std::cout, std::cerr, eval_misses);

  if (study_cmd->parsed()) {
    if (!resume_dir.empty()) {
      // A resumed study runs as it was planned: its settings come from DIR/study.json.
      for (const char* flag : {"--participants", "--grid", "--confusion", "--seed", "--out",
                               "--concurrency", "--simulators", "--camera-rate",
                               "--lockstep", "--real-time",
                               "--reminders", "--model", "--correction-deadline",
                               "--episode-timeout", "--swap-grace", "--stall-timeout",
                               "--max-restarts", "--max-attempts"}) {
        if (study_cmd->count(flag) > 0) {
          std::cerr << "h2r study: --resume takes the study's settings from " << resume_dir
                    << "/study.json; leave out " << flag << "\n";
          return bus::kExitUsage;
        }
      }
      study.resume = true;
      study.out_dir = resume_dir;
    }
    study.domain = domain;
    study.launch = !no_launch;
    if (no_launch && (study_cmd->count("--simulators") || study_cmd->count("--camera-rate"))) {
      std::cerr << "h2r study: --simulators and --camera-rate set up the services it launches; "
                   "with --no-launch the manifest does (deploy/manifests/two-simulators.yaml; "
                   "camera_rate_hz, rate_hz and frame_period_s in their config)\n";
      return bus::kExitUsage;
    }
    if (!study.console && (study_cmd->count("--listen") || study_cmd->count("--access-code"))) {
      std::cerr << "h2r study: --listen and --access-code need --console\n";
      return bus::kExitUsage;
    }
    if (study.console && !study.reminders_file.empty()) {
      std::cerr << "h2r study: --console and --reminders exclude each other (people write "
                   "their own words)\n";
      return bus::kExitUsage;
    }
    if (study_cmd->count("--confusion") && !study.reminders_file.empty()) {
      std::cerr << "h2r study: a --reminders file says each line's confusion (\"confusion\": "
                   "\"any\", default nearest): its words were written for those scenes; leave "
                   "out --confusion\n";
      return bus::kExitUsage;
    }
    if (study.console && lockstep_flag) {
      std::cerr << "h2r study: --console runs in real time (people are not paced by sim "
                   "time); leave out --lockstep\n";
      return bus::kExitUsage;
    }
    study.lockstep = !real_time && !study.console;
    if (!study_cmd->count("--concurrency") && study.lockstep) {
      study.concurrency = front::kLockstepConcurrency;
    }
    if (!study_cmd->count("--simulators") && study.lockstep && !no_launch) {
      study.simulators = front::kLockstepSimulators;
    }
    if (!study_cmd->count("--camera-rate") && study.lockstep && !no_launch) {
      study.camera_rate_hz = front::kLockstepCameraRateHz;
    }
    // People take their time: one participant by default, and an episode may last minutes.
    if (study.participants == 0) study.participants = study.console ? 1 : kDefaultParticipants;
    if (study.console && !study_cmd->count("--episode-timeout")) study.episode_timeout_s = 900;
    study.services = SplitList(study_services);
    study.command_line = CommandLine(argc, argv);
    return front::RunStudy(study);
  }
  if (launch_cmd->parsed()) {
    launch.domain = domain;
    launch.domain_given = launch_cmd->count("--domain") > 0 || std::getenv("H2R_DOMAIN");
    launch.services = SplitList(launch_services);
    if (launch.lockstep && !launch_cmd->count("--camera-rate")) {
      launch.camera_rate_hz = front::kLockstepCameraRateHz;
    }
    return front::RunLaunch(launch);
  }
  if (trust_cmd->parsed()) return trust::TrustStatsMain(csv, json, std::cout, std::cerr);
  return bus::kExitUsage;
}
