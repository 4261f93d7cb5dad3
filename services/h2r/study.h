// `h2r study`: the trust-repair study end to end, over the bus.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/security.h"
#include "messages.h"

namespace h2r::front {

struct StudyOptions {
  int participants = 0;            // 0: the default panel (README)
  std::string grid = "paper";      // "paper": the paper's 4 cases; "full": 2 scenarios x 4
  uint64_t seed = 1;
  uint32_t domain = 0;
  std::string out_dir = "study";
  bool launch = true;              // start the services (false: --no-launch)
  int concurrency = 1;             // episodes in flight at once
  // Simulators and renderers launched (--simulators N): the study hands each episode to the
  // least loaded simulator, and renderer k of N draws the episodes whose id hashes to k.
  // kLockstepSimulators in a lockstep study that launches its services, else 1.
  int simulators = 1;
  // The robot camera's frames per second of sim time (--camera-rate): the renderer draws at
  // it, the simulator's flow control and the fusion's choice of the alert's frame follow it.
  // 0: kLockstepCameraRateHz in lockstep, the renderer's own 15 Hz in real time (people watch).
  double camera_rate_hz = 0;
  // Lockstep (the default for a simulated panel): sim time is the only clock, so every decision
  // depends on the seeds and inputs alone (services/simulator/simulator_core.h). The simulator,
  // the attention fusion and the corrector run with --lockstep. Off (--real-time): paced by the
  // wall clock, as for people at the console and for latency studies.
  bool lockstep = true;
  double correction_deadline_s = 2.0;
  double episode_timeout_s = 90.0; // wall; an episode with no news (status) for this long fails
  double discovery_timeout_s = 30.0;
  // A service that stops cleanly (its last heartbeat says so) may be replaced by another
  // instance within this many wall seconds: no episode starts meanwhile, and an episode whose
  // reminder went uncorrected during the gap is reported with reason "service_gap". Past it,
  // the study stops as for a dead service.
  double swap_grace_s = 30.0;
  std::string reminders_file;      // --reminders FILE.jsonl: exactly these episodes
  // Which object a wrong region takes: "nearest" of the target's kind (the believable
  // confusion), "any" other of the kind, or "mix" (each episode one or the other, by its seed).
  // A --reminders file says it per line ("confusion", default nearest): its words were written
  // for those scenes.
  std::string confusion = "nearest";
  std::string model;               // passed to the encoder and fusion ("" : their default)
  // --explain: the corrector says in its log (logs/h2r-corrector.log) why it chose each
  // correction: the words as read, each candidate's share, looks and score.
  bool explain = false;
  std::vector<std::string> services;  // launch only these ("" : all eight)
  // --console: real people in browsers take the simulated instructor's place
  // (console_study.h); the participants start their episodes.
  bool console = false;
  std::string listen = "127.0.0.1:8080";  // where h2r-console serves
  std::string access_code;                // "" : h2r-console's default
  // The command as it was typed ("h2r study --reminders set.jsonl ..."), for the report;
  // "" : the report spells out the options instead.
  std::string command_line;
  // Robustness (docs/robustness.md). A launched service that dies is restarted (bounded, with
  // back-off) and the episodes in flight are run again from their seeds under attempt ids.
  int max_restarts = 5;            // per service within 5 minutes; then the study stops
  int max_attempts = 3;            // runs of one episode before it is marked "rerun_limit"
  // A service with no heartbeat for kHeartbeatLossSeconds is stalled: no episode starts and the
  // ones in flight are run again once it answers. Stalled this long, it is killed and restarted
  // (launched) or declared dead (--no-launch).
  double stall_timeout_s = 30.0;
  bool resume = false;             // --resume: continue the study in out_dir (study.json)
  // --secure DIR: every service, and the study itself, under its identity of this PKI.
  bus::Security security;
};

// Episodes in flight at once in a lockstep study unless --concurrency says otherwise.
inline constexpr int kLockstepConcurrency = 8;
// Simulators (and renderers) a lockstep study launches unless --simulators says otherwise: two
// keep both cores busy (62.8 against 56.8 episodes a minute with one, docs/results.md).
inline constexpr int kLockstepSimulators = 2;
// The robot camera's rate in a lockstep study unless --camera-rate says otherwise: half the
// renderer's 15 Hz, which drew 58 % of a study's CPU (docs/results.md, "Lockstep").
inline constexpr double kLockstepCameraRateHz = 7.5;

// A service silent this long (no heartbeat; they come once a second) is called stalled.
inline constexpr double kHeartbeatLossSeconds = 4.0;
// The service name a study announces itself under in its heartbeats (one study per domain).
inline constexpr const char* kStudyService = "h2r-study";

// The paper's case number of (scenario, mistake): 1..4 as in the paper, 5..8 for the rest
// of the full grid, 0 for no mistake.
int CaseNumber(Scenario scenario, Mistake mistake);

// The episodes of a study, in order: participant-major, case-minor.
std::vector<EpisodeRequest> PlanStudy(const StudyOptions& options);
// Episodes from a JSONL file of {"scenario", "mistake", "seed", "text"}; false with *error
// naming the line when a line is bad.
// Every other field of a line (a human-written set's "writer" and "sheet", ...) goes, when
// `kept` is given, into (*kept)[episode_id]; RunStudy copies it into that episode of
// report.json as "reminder_fields".
bool PlanFromReminders(const StudyOptions& options, std::vector<EpisodeRequest>* plan,
                       std::string* error,
                       std::map<std::string, nlohmann::json>* kept = nullptr);

// Copies `kept` (PlanFromReminders) into report.json's episodes, by episode id.
void AttachReminderFields(const std::map<std::string, nlohmann::json>& kept,
                          nlohmann::json* report);

// report.md of a study's report.json (with `trust_md`, the trust analysis as Markdown): the
// correction loop's figures, a table by scenario and mistake, and, when episodes carry a
// "writer" in their reminder_fields, a table by writer.
std::string ReportMarkdown(const nlohmann::json& report, const std::string& trust_md);

// Runs the study; writes out_dir/report.json, report.md, trust.csv, trust_curves.png and
// (through the recorder) out_dir/recordings/. Returns the exit code.
int RunStudy(const StudyOptions& options);

// The services of the system, as launched.
const std::vector<std::string>& AllServices();
// The services that take --lockstep (the simulator, the renderer, the attention fusion, the
// corrector).
bool LockstepService(const std::string& service);

// With --simulators N the study launches N simulators and N renderers: the services' list
// holds one name per child, the first as the service is named, the others "<service>-<k>"
// (k = 2..N, after the first; as `h2r launch` names a manifest's second simulator). ServiceOf
// gives the service a child name stands for.
std::vector<std::string> WithInstances(const std::vector<std::string>& services, int simulators);
std::string ServiceOf(const std::string& child);
// A frame rate as a service's --camera-rate takes it ("7.5", "15").
std::string FormatRate(double hz);

}  // namespace h2r::front
