#include "study.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bus/cli.h"
#include "bus/cyclone_bus.h"
#include "bus/service_host.h"
#include "console_study.h"
#include "durable_file.h"
#include "recording_status.h"
#include "score.h"
#include "secure_env.h"
#include "study_robust.h"
#include "supervisor.h"
#include "analysis/trust_stats.h"

namespace h2r::front {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr double kTrustGrace_s = 3.0;      // wait this long after an outcome for trust

struct Case {
  Scenario scenario;
  Mistake mistake;
};

std::vector<Case> GridCases(const std::string& grid) {
  if (grid == "full") {
    std::vector<Case> cases;
    for (Scenario s : {Scenario::kKitchen, Scenario::kFactory}) {
      for (Mistake m : {Mistake::kWrongAction, Mistake::kWrongRegion, Mistake::kWrongPose,
                        Mistake::kWrongSpatialRelation}) {
        cases.push_back({s, m});
      }
    }
    return cases;
  }
  return {{Scenario::kKitchen, Mistake::kWrongAction},
          {Scenario::kKitchen, Mistake::kWrongRegion},
          {Scenario::kFactory, Mistake::kWrongPose},
          {Scenario::kFactory, Mistake::kWrongSpatialRelation}};
}

uint64_t Mix(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  return x ^ (x >> 29);
}

std::string Pad(int v, int width) {
  std::string s = std::to_string(v);
  return std::string(width > static_cast<int>(s.size()) ? width - s.size() : 0, '0') + s;
}

std::string Duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const int t = static_cast<int>(s + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%d:%02d", t / 60, t % 60);
  return buf;
}

}  // namespace

const std::vector<std::string>& AllServices() {
  static const std::vector<std::string> all = {
      "h2r-simulator",        "h2r-renderer",  "h2r-instructor",    "h2r-language-encoder",
      "h2r-attention-fusion", "h2r-corrector", "h2r-trust-tracker", "h2r-recorder"};
  return all;
}

bool LockstepService(const std::string& service) {
  return service == "h2r-simulator" || service == "h2r-renderer" ||
         service == "h2r-attention-fusion" || service == "h2r-corrector";
}

std::string FormatRate(double hz) {
  std::ostringstream s;
  s << hz;  // 7.5, 15, 30: as typed
  return s.str();
}

std::vector<std::string> WithInstances(const std::vector<std::string>& services, int simulators) {
  std::vector<std::string> out;
  for (const std::string& name : services) {
    out.push_back(name);
    if (name != "h2r-simulator" && name != "h2r-renderer") continue;
    for (int k = 2; k <= simulators; ++k) out.push_back(name + "-" + std::to_string(k));
  }
  return out;
}

std::string ServiceOf(const std::string& child) {
  const size_t dot = child.rfind('-');
  if (dot == std::string::npos || dot + 1 == child.size()) return child;
  for (size_t i = dot + 1; i < child.size(); ++i) {
    if (child[i] < '0' || child[i] > '9') return child;
  }
  return child.substr(0, dot);
}

int CaseNumber(Scenario scenario, Mistake mistake) {
  const bool k = scenario == Scenario::kKitchen;
  switch (mistake) {
    case Mistake::kWrongAction: return k ? 1 : 7;
    case Mistake::kWrongRegion: return k ? 2 : 8;
    case Mistake::kWrongPose: return k ? 5 : 3;
    case Mistake::kWrongSpatialRelation: return k ? 6 : 4;
    default: return 0;
  }
}

// The number that picks a wrong region's object among the others of its kind (index: number
// modulo their count; never 0, which means the nearest), from the episode's seed: the same
// episode takes the same object anywhere. Odd and even alike, so that with two others either
// can be taken.
static uint64_t ConfusionNumber(uint64_t seed) { return 1 + Mix(seed, 0xc0f05e) % (1ull << 62); }

std::vector<EpisodeRequest> PlanStudy(const StudyOptions& o) {
  std::vector<EpisodeRequest> plan;
  const std::string study_id = "s" + std::to_string(o.seed);
  constexpr int width = 3;
  for (int p = 1; p <= o.participants; ++p) {
    for (const Case& c : GridCases(o.grid)) {
      EpisodeRequest r;
      r.study_id = study_id;
      r.participant = "p" + Pad(p, width);
      r.scenario = c.scenario;
      r.mistake = c.mistake;
      r.case_number = CaseNumber(c.scenario, c.mistake);
      r.seed = Mix(Mix(o.seed, static_cast<uint64_t>(p)), static_cast<uint64_t>(r.case_number));
      r.seed = r.seed % 1000000007ull + 1;  // keep seeds readable
      const bool any = o.confusion == "any" || (o.confusion == "mix" && (Mix(r.seed, 7) & 2));
      r.confusion = any ? ConfusionNumber(r.seed) : 0;
      r.correction_deadline_s = o.correction_deadline_s;
      r.episode_id = study_id + "-" + r.participant + "-" + std::string(Name(c.scenario)) + "-" +
                     std::string(Name(c.mistake));
      plan.push_back(std::move(r));
    }
  }
  return plan;
}

bool PlanFromReminders(const StudyOptions& o, std::vector<EpisodeRequest>* plan,
                       std::string* error, std::map<std::string, nlohmann::json>* kept) {
  std::ifstream in(o.reminders_file);
  if (!in) {
    *error = o.reminders_file + ": cannot open";
    return false;
  }
  const std::string study_id = "s" + std::to_string(o.seed);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = o.reminders_file + ":" + std::to_string(line_no) + ": ";
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      *error = where + "not a JSON object";
      return false;
    }
    for (const char* key : {"scenario", "mistake", "seed", "text"}) {
      if (!j.contains(key)) {
        *error = where + "missing \"" + key + "\"";
        return false;
      }
    }
    if (!j["scenario"].is_string() || !j["mistake"].is_string() || !j["text"].is_string() ||
        !j["seed"].is_number_unsigned()) {
      *error = where + "scenario, mistake and text must be strings, seed a non-negative integer";
      return false;
    }
    const auto sc = Parse<Scenario>(j["scenario"].get<std::string>());
    const auto mi = Parse<Mistake>(j["mistake"].get<std::string>());
    if (!sc) {
      *error = where + "unknown scenario \"" + j["scenario"].get<std::string>() + "\"";
      return false;
    }
    if (!mi) {
      *error = where + "unknown mistake \"" + j["mistake"].get<std::string>() + "\"";
      return false;
    }
    EpisodeRequest r;
    r.study_id = study_id;
    r.participant = j.value("participant", "r" + Pad(line_no, 4));
    r.scenario = *sc;
    r.mistake = *mi;
    r.case_number = CaseNumber(*sc, *mi);
    r.seed = j["seed"].get<uint64_t>();
    r.reminder_text = j["text"].get<std::string>();
    if (j.contains("confusion")) {
      const nlohmann::json& c = j["confusion"];
      if (!c.is_string() || (c != "nearest" && c != "any")) {
        *error = where + "\"confusion\" must be \"nearest\" or \"any\"";
        return false;
      }
      if (c == "any") r.confusion = ConfusionNumber(r.seed);
    }
    r.correction_deadline_s = o.correction_deadline_s;
    r.episode_id = study_id + "-line" + Pad(line_no, 4) + "-" + std::string(Name(*sc)) + "-" +
                   std::string(Name(*mi));
    if (kept) {
      nlohmann::json rest = nlohmann::json::object();
      for (const auto& [key, value] : j.items()) {
        if (key != "scenario" && key != "mistake" && key != "seed" && key != "text" &&
            key != "participant" && key != "confusion") {
          rest[key] = value;
        }
      }
      if (!rest.empty()) (*kept)[r.episode_id] = std::move(rest);
    }
    plan->push_back(std::move(r));
  }
  if (plan->empty()) {
    *error = o.reminders_file + ": no episodes";
    return false;
  }
  return true;
}

namespace {

struct ServiceSeen {
  std::string service, version, host;
  Clock::time_point last;
  bool stopping = false;
  std::string busy;
  int32_t pid = 0;
  std::string participant;           // DDS participant GUID
  bus::CycloneBus::Matches matched;  // what its endpoints have matched, as it last said
  uint64_t dropped = 0;              // messages it lost (DDS samples lost or rejected, and its own)
  uint64_t late = 0;                 // and those it handled late (frames skipped, waited out)
};

// Who has not yet matched every endpoint it should, as "service: readers r of R, writers w of
// W" (the study itself included); empty once discovery is complete. A service's counts come
// from its last heartbeat, at most a second old; the expectation from the built-in topics.
std::vector<std::string> Undiscovered(bus::CycloneBus& bus,
                                      const std::map<std::string, ServiceSeen>& seen) {
  const auto expected = bus.ExpectedMatches();
  std::vector<std::string> behind;
  auto check = [&](const std::string& who, const std::string& participant,
                   const bus::CycloneBus::Matches& m) {
    const auto it = expected.find(participant);
    if (it == expected.end()) {
      behind.push_back(who + ": not yet discovered by the study");
    } else if (m.readers != it->second.readers || m.writers != it->second.writers) {
      behind.push_back(who + ": readers matched " + std::to_string(m.readers) + " of " +
                       std::to_string(it->second.readers) + ", writers " +
                       std::to_string(m.writers) + " of " + std::to_string(it->second.writers));
    }
  };
  check(kStudyService, bus.ParticipantId(), bus.Matched());
  for (const auto& [instance, s] : seen) {
    // A service gone quiet is check_health's business, not discovery's.
    if (s.stopping || s.participant.empty() || Clock::now() - s.last > std::chrono::seconds(3)) {
      continue;
    }
    check(instance, s.participant, s.matched);
  }
  return behind;
}

// Longest wait, at the end of a study, for the recorder to close one more file.
constexpr double kRecorderCatchUp_s = 30.0;

struct InFlight {
  EpisodeRequest request;
  Clock::time_point started;
  std::optional<Clock::time_point> outcome_at;
  // When its simulator last said something (a phase change): an episode times out only after
  // episode_timeout_s without news. In lockstep a loaded machine slows every episode in flight,
  // and one counted from its dispatch would fail while it still runs.
  Clock::time_point last_news = started;  // set with `started` when none is given
};

std::string MetricCell(const nlohmann::json& v, bool percent = true) {
  if (v.is_null()) return "–";
  char buf[32];
  if (percent) std::snprintf(buf, sizeof(buf), "%.2f %%", v.get<double>() * 100);
  else std::snprintf(buf, sizeof(buf), "%.3f", v.get<double>());
  return buf;
}

}  // namespace

void AttachReminderFields(const std::map<std::string, nlohmann::json>& kept,
                          nlohmann::json* report) {
  for (auto& e : (*report)["episodes"]) {
    if (!e.contains("episode_id") || !e["episode_id"].is_string()) continue;
    auto it = kept.find(e["episode_id"].get<std::string>());
    if (it != kept.end()) e["reminder_fields"] = it->second;
  }
}

std::string ReportMarkdown(const nlohmann::json& report, const std::string& trust_md) {
  std::ostringstream md;
  const auto& st = report["study"];
  const auto& m = report["metrics"];
  md << "# H2R-AT trust-repair study\n\n";
  md << "Command: `" << st["command"].get<std::string>() << "`  \n";
  md << "Episodes: " << m["episodes"] << " (";
  if (st.contains("reminders") && st["reminders"].is_string()) {
    md << "one per line of " << st["reminders"].get<std::string>();
  } else {
    md << st["participants"] << (st["participants"] == 1 ? " participant" : " participants")
       << ", grid " << st["grid"].get<std::string>();
  }
  md << ", seed " << st["seed"] << ", concurrency " << st["concurrency"]
     << (st.value("clock", "") == "lockstep" ? ", lockstep" : ", real time") << "), wall time "
     << Duration(st["wall_time_s"].get<double>())
     << ", " << MetricCell(st["episodes_per_minute"], false) << " episodes per minute.\n\n";
  const auto& models = report["model_versions"];
  if (models.empty() || (models.size() == 1 && models[0] == "none")) {
    md << "**No model is loaded**: the language encoder and the attention fusion ran without a "
          "trained H2R-AT model, so every correction is a safe hold and no mistake is "
          "corrected.\n\n";
  } else {
    md << "Model: " << models.dump() << "\n\n";
  }
  md << "## Correction loop\n\n| metric | this study | paper |\n|---|---|---|\n";
  md << "| attention transfer accuracy | " << MetricCell(m["attention_transfer_accuracy"])
     << " | 73.68 % |\n";
  md << "| mean top solution probability | " << MetricCell(m["mean_top_solution_probability"])
     << " | 90.75 % |\n";
  md << "| failure avoidance accuracy | " << MetricCell(m["failure_avoidance_accuracy"])
     << " | 66.86 % |\n";
  md << "| failure avoidance, first time (the robot did not ask back) | "
     << MetricCell(m["failure_avoidance_first_time"]) << " | – |\n";
  md << "| episodes where the robot asked back (successes after the answer) | "
     << m["clarifications"] << " of " << m["episodes"] << " (" << m["clarified_successes"]
     << ") | – |\n";
  md << "| success rate (all episodes) | " << MetricCell(m["success_rate"]) << " | – |\n";
  const auto& lat = m["latency_ms"];
  md << "| latency p50 / p99 / max (ms) | " << MetricCell(lat["p50"], false) << " / "
     << MetricCell(lat["p99"], false) << " / " << MetricCell(lat["max"], false) << " | – |\n\n";
  md << "## By scenario and mistake\n\n"
        "| case | episodes | attention transfer | top probability | failure avoidance | "
        "latency p50 (ms) |\n|---|---|---|---|---|---|\n";
  for (const auto& [key, c] : m["by_case"].items()) {
    md << "| " << key << " | " << c["episodes"] << " | "
       << MetricCell(c["attention_transfer_accuracy"]) << " | "
       << MetricCell(c["mean_top_solution_probability"]) << " | "
       << MetricCell(c["failure_avoidance_accuracy"]) << " | "
       << MetricCell(c["latency_ms"]["p50"], false) << " |\n";
  }
  if (m.contains("wrong_region_by_confusion") && m["wrong_region_by_confusion"].contains("any")) {
    md << "\n## Wrong region, by the object the robot took\n\n"
          "| confusion | episodes | attention transfer | failure avoidance |\n|---|---|---|---|\n";
    for (const auto& [key, c] : m["wrong_region_by_confusion"].items()) {
      md << "| " << (key == "nearest" ? "the nearest of the kind" : "any other of the kind")
         << " | " << c["episodes"] << " | " << MetricCell(c["attention_transfer_accuracy"])
         << " | " << MetricCell(c["failure_avoidance_accuracy"]) << " |\n";
    }
  }
  md << "\n## Trust\n\n" << trust_md << "\n![trust curves](trust_curves.png)\n\n";
  md << "## Services\n\n| service | version | instance | messages lost | handled late |\n"
        "|---|---|---|---|---|\n";
  for (const auto& s : report["services"]) {
    md << "| " << s["service"].get<std::string>() << " | " << s["version"].get<std::string>()
       << " | " << s["instance"].get<std::string>() << " | " << s.value("dropped", 0) << " | "
       << s.value("late", 0) << " |\n";
  }
  std::map<std::string, int> reasons;
  for (const auto& e : report["episodes"]) {
    if (!e["success"].get<bool>()) ++reasons[e["reason"].get<std::string>()];
  }
  if (!reasons.empty()) {
    md << "\n## Failures by reason\n\n| reason | episodes |\n|---|---|\n";
    for (const auto& [r, n] : reasons) md << "| " << r << " | " << n << " |\n";
  }
  // What crashed, stalled or was lost: a reader of the report sees it, not only report.json.
  if (report.contains("restarts") && !report["restarts"].empty()) {
    md << "\n## Service restarts\n\n| service | at (s) | why | episodes run again |\n"
          "|---|---|---|---|\n";
    for (const auto& r : report["restarts"]) {
      char at[32];
      std::snprintf(at, sizeof(at), "%.1f", r.value("at_s", 0.0));
      md << "| " << r.value("service", "") << " | " << at << " | " << r.value("why", "")
         << " | " << r.value("episodes_rerun", nlohmann::json::array()).size() << " |\n";
    }
  }
  if (report.contains("stalls") && !report["stalls"].empty()) {
    md << "\nStalls (no heartbeat for 4 s or more): " << report["stalls"].size() << "\n";
  }
  if (report.contains("not_run") && !report["not_run"].empty()) {
    md << "\n## Not run (" << report["not_run"].size()
       << " episodes, in no figure above)\n\n";
    for (const auto& e : report["not_run"]) {
      md << "- " << e.value("episode_id", "") << ": " << e.value("why", "") << "\n";
    }
  }
  if (report.contains("lost") && !report["lost"].empty()) {
    md << "\n## Lost\n\n";
    for (const auto& l : report["lost"]) md << "- " << l.get<std::string>() << "\n";
  }
  // A human-written set: how each writer's words did.
  std::map<std::string, std::vector<const nlohmann::json*>> by_writer;
  for (const auto& e : report["episodes"]) {
    if (e.contains("reminder_fields") && e["reminder_fields"].contains("writer")) {
      const auto& w = e["reminder_fields"]["writer"];
      by_writer[w.is_string() ? w.get<std::string>() : w.dump()].push_back(&e);
    }
  }
  if (!by_writer.empty()) {
    md << "\n## By writer\n\n| writer | episodes | attention transfer | failure avoidance |\n"
          "|---|---|---|---|\n";
    for (const auto& [writer, es] : by_writer) {
      size_t n = 0, avoided = 0, annotated = 0, transferred = 0;
      for (const nlohmann::json* e : es) {
        ++n;
        avoided += (*e)["success"].get<bool>();
        if ((*e)["attention_transferred"].is_boolean()) {
          ++annotated;
          transferred += (*e)["attention_transferred"].get<bool>();
        }
      }
      md << "| " << writer << " | " << n << " | "
         << MetricCell(annotated ? nlohmann::json(double(transferred) / annotated)
                                 : nlohmann::json())
         << " | " << MetricCell(nlohmann::json(double(avoided) / n)) << " |\n";
    }
  }
  for (const auto& note : report["notes"]) md << "\n> " << note.get<std::string>() << "\n";
  return md.str();
}

int RunStudy(const StudyOptions& given) {
  bus::ShutdownSignal shutdown;  // first: every thread after it inherits the blocked mask
  // A file size limit (RLIMIT_FSIZE) fails a write (EFBIG), reported as lost, instead of
  // killing the study.
  signal(SIGXFSZ, SIG_IGN);
  StudyOptions o = given;
  std::map<std::string, nlohmann::json> reminder_fields;  // by episode id
  std::string error;
  // Restarts and runs of the study so far (from study.json when resuming).
  nlohmann::json restarts = nlohmann::json::array(), runs = nlohmann::json::array();
  if (o.resume && !LoadStudyJson(o.out_dir, &o, &restarts, &runs, &error)) {
    std::cerr << "h2r study: --resume: " << error << "\n";
    return bus::kExitUsage;
  }
  if (!CheckStudyOptions(o, &error)) {
    std::cerr << "h2r study: " << error << "\n";
    return bus::kExitUsage;
  }
  std::vector<EpisodeRequest> plan;
  if (!o.reminders_file.empty()) {
    if (!PlanFromReminders(o, &plan, &error, &reminder_fields)) {
      std::cerr << "h2r study: " << error << "\n";
      return bus::kExitUsage;
    }
  } else {
    plan = PlanStudy(o);
  }
  std::error_code ec;
  const fs::path out(o.out_dir);
  const fs::path recordings_dir = out / "recordings";
  fs::create_directories(recordings_dir, ec);
  if (!ec) fs::create_directories(out / "logs", ec);
  if (ec) {
    std::cerr << "h2r study: cannot create " << o.out_dir << ": " << ec.message() << "\n";
    return bus::kExitUsage;
  }
  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  const auto t0 = Clock::now();
  std::vector<std::string> services = o.services.empty() ? AllServices() : o.services;
  ConsoleStudy console;
  const std::vector<EpisodeRequest> planned_as = plan;  // a console study renames episodes
  if (o.launch) services = WithInstances(services, o.simulators);
  if (o.console) {
    services = ConsoleServices(services);
    if (!PrepareConsoleStudy(o, plan, &console, &error)) {
      std::cerr << "h2r study: " << error << "\n";
      return bus::kExitFailure;
    }
  }
  std::vector<std::string> programs;  // each service once, however many of it are launched
  for (const std::string& name : services) {
    if (std::find(programs.begin(), programs.end(), ServiceOf(name)) == programs.end()) {
      programs.push_back(ServiceOf(name));
    }
  }
  SecureEnv secure;
  if (!secure.Prepare(o.security, o.domain, std::getenv("CYCLONEDDS_URI"),
                      o.launch ? programs : std::vector<std::string>{}, "study", &error)) {
    std::cerr << "h2r study: " << error << "\n";
    return bus::kExitUsage;
  }
  const bool recording = o.launch && std::find(services.begin(), services.end(),
                                               "h2r-recorder") != services.end();

  // What an earlier run left: episodes whose recordings are whole are done.
  std::map<std::string, size_t> index_of;  // planned id -> plan index
  for (size_t i = 0; i < plan.size(); ++i) index_of[plan[i].episode_id] = i;
  std::map<std::string, EpisodeRecord> final_records;  // planned id -> what the report says
  std::map<std::string, int> attempts;                 // planned id -> attempts started
  std::map<std::string, int> final_attempt;            // planned id -> attempt reported
  std::vector<std::string> notes;
  if (o.resume) {
    PriorRun prior = ScanRecordings(recordings_dir.string(), plan);
    for (auto& [id, p] : prior.done) {
      final_records[id] = std::move(p.record);
      final_attempt[id] = p.attempt;
    }
    attempts = prior.last_attempt;
    for (const std::string& d : prior.damaged) notes.push_back("damaged recording, rerun: " + d);
    std::cerr << "h2r study: resuming " << o.out_dir << ": " << final_records.size() << " of "
              << plan.size() << " episodes done\n";
  }
  const size_t done_before = final_records.size();
  runs.push_back({{"started_wall_ns", WallNowNs()},
                  {"resumed", o.resume},
                  {"episodes_done_before", done_before}});
  if (!SaveStudyJson(o, restarts, runs, &error)) {
    std::cerr << "h2r study: cannot save the study's state: " << error << "\n";
    return bus::kExitFailure;
  }
  const bool work_left = done_before < plan.size();

  secure.ApplySelf();
  auto bus = bus::CycloneBus::Create(o.domain, &error);
  if (!bus) {
    std::cerr << "h2r study: " << error << "\n";
    return bus::kExitFailure;
  }
  shutdown.OnSignal([&] { bus->Wake(); });
  std::map<std::string, ServiceSeen> seen;  // by instance
  bus->Subscribe<ServiceHeartbeat>([&](const ServiceHeartbeat& hb) {
    ServiceSeen& s = seen[hb.instance];
    s = {hb.service,     hb.version, hb.host,        Clock::now(),
         hb.stopping,    hb.busy_episode, hb.pid, hb.participant,
         {hb.matched_readers, hb.matched_writers}, hb.dropped, hb.late};
  });
  // The study announces itself as the services do, so that a second study on this domain sees
  // it: one study per domain (two would record and score each other's episodes).
  bus->Advertise<ServiceHeartbeat>();
  ServiceHeartbeat self_beat;
  {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    self_beat.host = host;
    self_beat.pid = getpid();
    self_beat.service = kStudyService;
    self_beat.instance = std::string(kStudyService) + "@" + host + ":" + std::to_string(getpid());
    self_beat.version = bus::SoftwareVersion();
  }
  auto last_beat = Clock::now() - std::chrono::seconds(2);
  auto beat = [&](bool stopping = false) {
    if (!stopping && Clock::now() - last_beat < std::chrono::seconds(1)) return;
    last_beat = Clock::now();
    self_beat.wall_ns = WallNowNs();
    self_beat.stopping = stopping;
    bus->Publish(self_beat);
  };
  if (work_left) {
    // Heartbeats come once a second: listen a little longer for another study's.
    const auto listen_end = Clock::now() + std::chrono::milliseconds(1500);
    while (Clock::now() < listen_end && !shutdown.requested()) {
      beat();
      bus->Spin(std::chrono::milliseconds(20));
    }
    for (const auto& [inst, s] : seen) {
      if (s.service == kStudyService && inst != self_beat.instance && !s.stopping) {
        std::cerr << "h2r study: another study is running on domain " << o.domain << " ("
                  << inst << "); two studies on one domain would record and score each "
                  << "other's episodes. Use another --domain (or stop the other study)\n";
        return bus::kExitFailure;
      }
    }
  }

  // The services, as supervised children, restarted when they die.
  RestartPolicy policy;
  policy.enabled = true;
  policy.max_restarts = o.max_restarts;
  Supervisor supervisor(policy);
  if (o.launch && work_left) {
    const std::string bin = BinDir();
    int renderers = 0;
    for (const std::string& name : services) {
      const std::string program = ServiceOf(name);
      ChildSpec spec;
      spec.name = name;
      spec.argv = {bin + "/" + program, "--domain", std::to_string(o.domain)};
      if (program == "h2r-recorder") {
        spec.argv.insert(spec.argv.end(), {"--out", recordings_dir.string()});
      }
      if (!o.model.empty() &&
          (program == "h2r-language-encoder" || program == "h2r-attention-fusion")) {
        spec.argv.insert(spec.argv.end(), {"--model", o.model});
      }
      if (program == "h2r-renderer" && o.simulators > 1) {
        spec.argv.insert(spec.argv.end(),
                         {"--shard", std::to_string(renderers++) + "/" + std::to_string(o.simulators)});
      }
      if (o.lockstep && LockstepService(program)) spec.argv.push_back("--lockstep");
      if (o.explain && program == "h2r-corrector") spec.argv.push_back("--explain");
      if (o.camera_rate_hz > 0 && (program == "h2r-simulator" || program == "h2r-renderer" ||
                                   program == "h2r-attention-fusion")) {
        spec.argv.insert(spec.argv.end(), {"--camera-rate", FormatRate(o.camera_rate_hz)});
      }
      if (o.console) {
        for (std::string& a : ConsoleServiceArgs(program, o, console)) spec.argv.push_back(a);
      }
      spec.log_path = (out / "logs" / (name + ".log")).string();
      spec.env = secure.ChildEnv(program);
      if (!supervisor.Start(spec, &error)) {
        std::cerr << "h2r study: " << error << "\n";
        return bus::kExitFailure;
      }
    }
  }

  EpisodeCollector collector;
  std::set<std::string> model_versions;
  std::map<std::string, std::string> lost_recordings;  // bus episode id -> why
  // Defence in depth (with or without DDS Security): only messages of episodes this study
  // started count; an outcome only from the simulator the episode was given to, a correction
  // only from a corrector on the bus. What is ignored is counted in report.json.
  std::map<std::string, uint64_t> ignored;
  auto own = [&](const std::string& id, const char* topic) {
    if (collector.Find(id)) return true;
    ++ignored[std::string(topic) + " of an episode this study did not start"];
    return false;
  };
  // Episodes, at most `concurrency` in flight, each on the least loaded simulator. An episode
  // that a restart or a stall disturbed runs again (retry) under its next attempt id.
  std::map<std::string, InFlight> in_flight;  // by bus id
  std::map<std::string, int> tries;           // planned id -> attempts in this run
  std::set<std::string> kept_recordings;  // bus episode ids whose file the recorder kept
  // An episode of this run that ran and whose file the recorder has not (yet) kept.
  auto file_not_kept = [&](const std::string& planned, const EpisodeRecord& rec) {
    return tries.contains(planned) && Ran(rec) &&
           !kept_recordings.contains(AttemptId(planned, final_attempt[planned]));
  };
  bus->Subscribe<RecordingStatus>([&](const RecordingStatus& s) {
    if (!own(s.episode_id, "RecordingStatus")) return;
    if (!s.ok) lost_recordings.emplace(s.episode_id, s.error);
    if (s.ok && s.closed) kept_recordings.insert(s.episode_id);
  });
  bus->Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& m) {
    if (own(m.episode_id, "EpisodeOutcome") && !collector.Add(m)) {
      ++ignored["EpisodeOutcome not from the simulator the episode was given to"];
    }
  });
  bus->Subscribe<Reminder>([&](const Reminder& m) {
    if (own(m.episode_id, "Reminder")) collector.Add(m);
  });
  bus->Subscribe<HumanAnnotation>([&](const HumanAnnotation& m) {
    if (own(m.episode_id, "HumanAnnotation")) collector.Add(m);
  });
  bus->Subscribe<ReminderEncoding>([&](const ReminderEncoding& m) {
    if (!own(m.episode_id, "ReminderEncoding")) return;
    collector.Add(m);
    model_versions.insert(m.model_version);
  });
  bus->Subscribe<AttentionMap>([&](const AttentionMap& m) {
    if (own(m.episode_id, "AttentionMap")) collector.Add(m);
  });
  bus->Subscribe<CorrectionCommand>([&](const CorrectionCommand& m) {
    if (!own(m.episode_id, "CorrectionCommand")) return;
    // Served by a corrector this study hears: "h2r-corrector@<version>" of a live instance.
    bool known = false;
    for (const auto& [inst, s] : seen) {
      if (s.service != "h2r-corrector") continue;
      const std::string who = s.service + "@" + s.version;
      known |= std::find(m.served_by.begin(), m.served_by.end(), who) != m.served_by.end();
    }
    if (!known) {
      ++ignored["CorrectionCommand not from a corrector on the bus"];
      return;
    }
    collector.Add(m);
  });
  // The clock each episode ran under, from its simulator's "started" status: with --no-launch
  // the services are someone else's, and the report says what they did.
  std::map<std::string, uint64_t> clocks_seen;  // "lockstep" / "real_time" -> episodes
  bus->Subscribe<EpisodeStatus>([&](const EpisodeStatus& s) {
    if (!collector.Find(s.episode_id)) return;
    if (auto f = in_flight.find(s.episode_id); f != in_flight.end()) {
      f->second.last_news = Clock::now();
    }
    if (s.detail.rfind("started", 0) != 0) return;
    ++clocks_seen[s.detail.find("lockstep") != std::string::npos ? "lockstep" : "real_time"];
  });
  bus->Subscribe<TrustReport>([&](const TrustReport& m) {
    if (own(m.episode_id, "TrustReport")) collector.Add(m);
  });
  // A console study: the participants start the episodes (h2r-console requests them).
  std::vector<EpisodeRequest> console_started, console_ran;
  if (o.console) {
    bus->Subscribe<EpisodeRequest>([&](const EpisodeRequest& r) { console_started.push_back(r); });
  }
  bus->Advertise<EpisodeRequest>();

  // An instance counts for its service when it is our supervised child while that runs (not
  // the instance that died before it); with no child of that name running (--no-launch, or ours
  // stopped cleanly for a live swap) whichever instance serves counts.
  // With several children of a service (--simulators), an instance counts when it is any of
  // them, and for one child (counts_for) when it is that child.
  auto current = [&](const ServiceSeen& s) {
    if (!o.launch) return true;
    bool running = false;
    for (const std::string& name : services) {
      if (ServiceOf(name) != s.service) continue;
      const pid_t child = supervisor.pid(name);
      if (child != 0 && s.pid == child) return true;
      running |= child != 0;
    }
    return !running;
  };
  auto counts_for = [&](const ServiceSeen& s, const std::string& name) {
    if (s.service != ServiceOf(name)) return false;
    if (!o.launch) return true;
    const pid_t child = supervisor.pid(name);
    return child == 0 || s.pid == child;
  };
  auto fresh = [&](const ServiceSeen& s, Clock::time_point now) {
    return std::chrono::duration<double>(now - s.last).count() < kHeartbeatLossSeconds;
  };

  // Which required services are missing, or dead (with why). A service whose every instance
  // stopped cleanly is in a gap (being swapped) until another instance answers or the grace
  // runs out. A service that died is down until its restarted instance answers; one that is
  // silent but alive is stalled.
  std::map<std::string, std::string> dead;
  struct Gap {
    std::string service;
    Clock::time_point from, to;
    bool open = true;
  };
  std::vector<Gap> gaps;
  auto open_gap = [&](const std::string& name) -> Gap* {
    for (Gap& g : gaps) {
      if (g.open && g.service == name) return &g;
    }
    return nullptr;
  };
  std::vector<Gap> stalls;
  auto open_stall = [&](const std::string& name) -> Gap* {
    for (Gap& g : stalls) {
      if (g.open && g.service == name) return &g;
    }
    return nullptr;
  };
  std::map<std::string, Clock::time_point> down;  // restarting, since
  auto settle_until = t0;  // after a restart: others discover the new instance
  auto since_s = [&](Clock::time_point t) {
    return std::chrono::duration<double>(t - t0).count();
  };

  std::map<std::string, std::string> planned_of;  // bus id -> planned id
  std::deque<std::string> retry;
  std::map<std::string, int> sim_load;  // simulator instance -> episodes we gave it
  size_t next = 0, done = done_before, successes = 0;
  for (const auto& [id, r] : final_records) successes += r.outcome && r.outcome->success;
  std::string stop_reason;
  auto progress = [&] {
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const size_t here = done - done_before;
    const double left = here ? elapsed / here * (plan.size() - done) : NAN;
    std::fprintf(stderr, "\r[%4zu/%zu] %zu successes, elapsed %s, ~%s left   ", done, plan.size(),
                 successes, Duration(elapsed).c_str(), Duration(left).c_str());
    if (done == plan.size()) std::fprintf(stderr, "\n");
  };
  auto conclude = [&](const std::string& bus_id, EpisodeRecord rec) {
    const std::string planned = planned_of[bus_id];
    rec.request = plan[index_of[planned]];
    final_attempt[planned] = attempts[planned];
    successes += rec.failure.empty() && rec.outcome && rec.outcome->success;
    final_records[planned] = std::move(rec);
    ++done;
    progress();
  };
  auto release = [&](const std::string& bus_id) {
    auto it = in_flight.find(bus_id);
    if (sim_load.contains(it->second.request.simulator_id)) {
      --sim_load[it->second.request.simulator_id];
    }
    in_flight.erase(it);
  };
  auto finish = [&](const std::string& id, const std::string& failure,
                    const std::string& reason = "") {
    auto it = in_flight.find(id);
    if (it == in_flight.end()) return;
    EpisodeRecord& rec = collector.Get(id);
    if (!failure.empty()) {
      rec.failure = failure;
      rec.failure_reason = reason;
    }
    // An episode whose reminder went uncorrected while a service was being swapped.
    if (failure.empty() && rec.outcome && rec.outcome->reminder_received &&
        !rec.outcome->correction_received) {
      for (const Gap& g : gaps) {
        if (g.from <= Clock::now() && (g.open || g.to >= it->second.started)) {
          rec.failure = "reminder fell in the gap while " + g.service +
                        " was being swapped: no correction came";
          rec.failure_reason = "service_gap";
          break;
        }
      }
    }
    EpisodeRecord copy = rec;
    release(id);
    conclude(id, std::move(copy));
  };
  // Runs the episode again from its seed, or marks it when it has had its attempts.
  std::vector<std::string> disturbed;  // bus ids, for the restart or stall being handled
  auto rerun = [&](const std::string& id, const std::string& why) {
    if (!in_flight.contains(id)) return;
    const std::string planned = planned_of[id];
    disturbed.push_back(id);
    if (o.console || tries[planned] >= o.max_attempts) {
      // A person starts their own episodes: the study does not start one again for them.
      EpisodeRecord rec = collector.Get(id);
      rec.failure = o.console ? why + "; a console episode is not run again by the study"
                              : why + "; not run again: " + std::to_string(tries[planned]) +
                                    " attempts (--max-attempts)";
      rec.failure_reason = o.console ? "interrupted" : "rerun_limit";
      release(id);
      conclude(id, std::move(rec));
      return;
    }
    release(id);
    retry.push_back(planned);
  };
  auto record_restart = [&](nlohmann::json entry) {
    restarts.push_back(std::move(entry));
    std::string save_error;
    if (!SaveStudyJson(o, restarts, runs, &save_error)) {
      notes.push_back("could not save a restart to study.json: " + save_error);
    }
  };
  auto check_health = [&] {
    for (const ChildExit& e : supervisor.Reap()) {
      // A clean exit after announcing it is a stop, judged by the heartbeats below.
      if (!e.failed) {
        notes.push_back("stopped during the study: " + e.Describe());
        continue;
      }
      if (!e.restarting) {
        dead[e.name] = e.Describe() +
                       (e.gave_up ? "; given up after " + std::to_string(o.max_restarts) +
                                        " restarts within 5 minutes (--max-restarts)"
                                  : "");
        continue;
      }
      std::cerr << "\nh2r study: " << e.Describe() << "; restarting it in "
                << e.restart_in.count() / 1000.0 << " s\n";
      down[e.name] = Clock::now();
      disturbed.clear();
      std::vector<std::string> ids;
      for (const auto& [id, f] : in_flight) ids.push_back(id);
      for (const std::string& id : ids) rerun(id, e.name + " died mid-episode: " + e.Describe());
      if (e.name == "h2r-recorder" && !o.console) {
        // Episodes that ended but whose files the dead recorder had not yet closed (it closes
        // them a few seconds after the outcome) are not kept: they run again too.
        std::vector<std::string> unkept;
        for (const auto& [planned, rec] : final_records) {
          if (file_not_kept(planned, rec)) unkept.push_back(planned);
        }
        for (const std::string& planned : unkept) {
          const EpisodeRecord& rec = final_records[planned];
          successes -= rec.failure.empty() && rec.outcome && rec.outcome->success;
          final_records.erase(planned);
          final_attempt.erase(planned);
          --done;
          disturbed.push_back(AttemptId(planned, attempts[planned]));
          retry.push_back(planned);
        }
      }
      record_restart({{"service", e.name},
                      {"pid", e.pid},
                      {"why", e.Describe()},
                      {"at_s", since_s(Clock::now())},
                      {"run", runs.size()},
                      {"backoff_s", e.restart_in.count() / 1000.0},
                      {"episodes_rerun", disturbed}});
    }
    for (const ChildRestart& r : supervisor.RestartDue()) {
      if (r.pid == 0) {
        dead[r.name] = r.name + " could not be restarted: " + r.error;
        continue;
      }
      for (auto it = restarts.rbegin(); it != restarts.rend(); ++it) {
        if ((*it)["service"] == r.name && !it->contains("new_pid")) {
          (*it)["new_pid"] = r.pid;
          (*it)["restart"] = r.restart;
          break;
        }
      }
    }
    const auto now = Clock::now();
    for (const std::string& name : services) {
      if (dead.contains(name)) continue;
      bool any = false, alive = false, stopped = false;
      for (const auto& [inst, s] : seen) {
        if (!counts_for(s, name)) continue;
        any = true;
        alive |= !s.stopping && fresh(s, now);
        stopped |= s.stopping;
      }
      if (auto d = down.find(name); d != down.end()) {
        // Back when the restarted child itself answers.
        const pid_t child = supervisor.pid(name);
        bool back = false;
        for (const auto& [inst, s] : seen) {
          back |= s.service == ServiceOf(name) && child != 0 && s.pid == child && !s.stopping &&
                  fresh(s, now);
        }
        if (!back) continue;
        const double after = std::chrono::duration<double>(now - d->second).count();
        std::cerr << "h2r study: " << name << " is back after " << Duration(after) << "\n";
        for (auto it = restarts.rbegin(); it != restarts.rend(); ++it) {
          if ((*it)["service"] == name && !it->contains("back_after_s")) {
            (*it)["back_after_s"] = after;
            break;
          }
        }
        down.erase(d);
        settle_until = now + std::chrono::milliseconds(1500);
        continue;
      }
      Gap* gap = open_gap(name);
      Gap* stall = open_stall(name);
      if (alive) {
        if (gap) {
          gap->open = false;
          gap->to = now;
          std::cerr << "\nh2r study: " << name << " is back after "
                    << static_cast<int>(std::chrono::duration<double>(now - gap->from).count() + 0.5)
                    << " s\n";
        }
        if (stall) {
          stall->open = false;
          stall->to = now;
          std::cerr << "h2r study: " << name << " answers again after "
                    << Duration(std::chrono::duration<double>(now - stall->from).count() +
                                kHeartbeatLossSeconds)
                    << " of silence\n";
          settle_until = now + std::chrono::milliseconds(500);
        }
        continue;
      }
      if (!any) continue;
      if (stopped) {
        if (!gap) {
          gaps.push_back({name, now, now, true});
          std::cerr << "\nh2r study: " << name << " stopped; waiting up to "
                    << static_cast<int>(o.swap_grace_s) << " s for another instance\n";
        } else if (std::chrono::duration<double>(now - gap->from).count() > o.swap_grace_s) {
          dead[name] = name + " stopped and no other instance answered within " +
                       std::to_string(static_cast<int>(o.swap_grace_s)) + " s";
        }
        continue;
      }
      // Silent but not known to be gone: stalled. Its episodes in flight run again once it
      // answers; silent past the stall timeout, it is killed and restarted (or, not ours, dead).
      if (!stall) {
        stalls.push_back({name, now, now, true});
        std::cerr << "\nh2r study: " << name << " stalled (no heartbeat for "
                  << kHeartbeatLossSeconds << " s); waiting up to " << o.stall_timeout_s
                  << " s\n";
        std::vector<std::string> ids;
        for (const auto& [id, f] : in_flight) ids.push_back(id);
        for (const std::string& id : ids) rerun(id, name + " stalled mid-episode");
      } else if (std::chrono::duration<double>(now - stall->from).count() + kHeartbeatLossSeconds >
                 o.stall_timeout_s) {
        stall->open = false;
        stall->to = now;
        if (o.launch && supervisor.Signal(name, SIGKILL)) {
          std::cerr << "h2r study: " << name << " silent for " << o.stall_timeout_s
                    << " s: killed, to be restarted\n";
        } else {
          dead[name] = name + " stopped answering (no heartbeat for " +
                       std::to_string(static_cast<int>(o.stall_timeout_s)) + " s)";
        }
      }
    }
  };
  auto missing = [&] {  // as many live instances of each service as it has children
    std::map<std::string, int> want;
    for (const std::string& name : services) ++want[ServiceOf(name)];
    std::vector<std::string> m;
    for (const auto& [service, n] : want) {
      int found = 0;
      for (const auto& [inst, s] : seen) found += s.service == service && !s.stopping;
      if (found >= n) continue;
      m.push_back(n == 1 ? service
                         : service + " (" + std::to_string(found) + " of " + std::to_string(n) + ")");
    }
    return m;
  };

  // The request's readers (simulator, instructor, recorder) must be matched before we send.
  uint32_t request_readers = 0;
  for (const std::string& name : services) {
    const std::string program = ServiceOf(name);
    request_readers +=
        program == "h2r-simulator" || program == "h2r-instructor" || program == "h2r-recorder";
  }
  if (work_left) {
    // Discovery: every service heard, and its readers matched.
    std::cerr << "h2r study: waiting for " << services.size() << " services on domain "
              << o.domain << "\n";
    const auto discovery_end = t0 + std::chrono::duration<double>(o.discovery_timeout_s);
    while (!missing().empty() ||
           bus->MatchedReaders(bus::Topic<EpisodeRequest>()) < request_readers) {
      bus->Spin(std::chrono::milliseconds(20));
      beat();
      check_health();
      if (!dead.empty() || shutdown.requested() || Clock::now() > discovery_end) {
        std::string why;
        for (const auto& [name, d] : dead) why += "\n  " + d;
        for (const std::string& m : missing()) why += "\n  " + m + " not found on the bus";
        std::cerr << "h2r study: services not ready:" << why << "\n  logs: " << o.out_dir
                  << "/logs/\n";
        supervisor.StopAll();
        return bus::kExitFailure;
      }
    }
    // The services must also have found one another, not only us: a recorder that has not
    // yet matched the renderer's writers misses the first frames of the first episode, and
    // nothing tells it so. Each service says in its heartbeat how many endpoints it has
    // matched; the built-in topics say how many it should. Past the discovery timeout the
    // study goes on, saying who is behind.
    std::vector<std::string> behind;
    while (!(behind = Undiscovered(*bus, seen)).empty()) {
      if (shutdown.requested() || Clock::now() > discovery_end) {
        std::cerr << "h2r study: warning: discovery is not complete after "
                  << o.discovery_timeout_s << " s; the first messages may be missed:";
        for (const std::string& b : behind) std::cerr << "\n  " << b;
        std::cerr << "\n";
        break;
      }
      bus->Spin(std::chrono::milliseconds(20));
      beat();
      check_health();
    }
    if (o.console && !AnnounceConsole(console, 10.0, std::cerr)) {
      std::cerr << "h2r study: h2r-console did not say where it listens; see " << o.out_dir
                << "/logs/h2r-console.log\n";
      supervisor.StopAll();
      return bus::kExitFailure;
    }
  }
  const double trust_grace_s = o.console ? o.episode_timeout_s : kTrustGrace_s;

  std::set<std::string> dispatched;  // planned ids handed out once (reruns go through retry)
  auto next_planned = [&]() -> std::optional<std::string> {
    // A participant's episodes run one after another, in their order: their trust carries from
    // one episode to the next, so it must not depend on which finished first.
    std::set<std::string> busy;
    for (const auto& [id, f] : in_flight) busy.insert(f.request.participant);
    for (auto it = retry.begin(); it != retry.end(); ++it) {
      if (busy.contains(plan[index_of[*it]].participant)) continue;
      std::string id = *it;
      retry.erase(it);
      return id;
    }
    while (next < plan.size() && (final_records.contains(plan[next].episode_id) ||
                                  dispatched.contains(plan[next].episode_id))) {
      ++next;
    }
    for (size_t i = next; i < plan.size(); ++i) {
      const EpisodeRequest& r = plan[i];
      if (final_records.contains(r.episode_id) || dispatched.contains(r.episode_id)) continue;
      if (busy.contains(r.participant)) continue;
      bool earlier_pending = false;  // an earlier episode of theirs waits to run again
      for (const std::string& again : retry) {
        earlier_pending |= plan[index_of[again]].participant == r.participant;
      }
      if (earlier_pending) continue;
      dispatched.insert(r.episode_id);
      return r.episode_id;
    }
    return std::nullopt;
  };
  const auto episodes_start = Clock::now();
  while (done < plan.size()) {
    beat();
    check_health();
    if (!dead.empty() && stop_reason.empty()) {
      for (const auto& [name, d] : dead) stop_reason += (stop_reason.empty() ? "" : "; ") + d;
      stop_reason = "service died: " + stop_reason;
    }
    if (!lost_recordings.empty() && stop_reason.empty()) {
      const auto& [id, why] = *lost_recordings.begin();
      stop_reason = "recordings cannot be kept (" + id + ": " + why + ")";
    }
    if (shutdown.requested() && stop_reason.empty()) stop_reason = "study interrupted by signal";
    if (!stop_reason.empty()) {
      std::vector<std::string> ids;
      for (const auto& [id, f] : in_flight) ids.push_back(id);
      for (const std::string& id : ids) {
        finish(id, "interrupted: " + stop_reason, "interrupted");
      }
      std::fprintf(stderr, "\n");
      break;
    }
    bool blocked = !down.empty() || Clock::now() < settle_until ||
                   supervisor.restarts_pending() > 0;
    for (const Gap& g : gaps) blocked |= g.open;
    for (const Gap& g : stalls) blocked |= g.open;
    if (!blocked && static_cast<int>(in_flight.size()) < o.concurrency) {
      blocked = bus->MatchedReaders(bus::Topic<EpisodeRequest>()) < request_readers;
    }
    // A console study: the episode a participant started takes its planned place, under the id
    // the console gave it (after the participant's entered id).
    for (const EpisodeRequest& r : console_started) {
      if (in_flight.contains(r.episode_id) || collector.Find(r.episode_id)) continue;
      size_t i = 0;
      while (i < plan.size() && !(planned_as[i].seed == r.seed &&
                                  planned_as[i].case_number == r.case_number)) {
        ++i;
      }
      if (i == plan.size() || final_records.contains(plan[i].episode_id) ||
          attempts.contains(plan[i].episode_id)) {
        continue;  // not one of this study's episodes, or already started
      }
      index_of.erase(plan[i].episode_id);
      plan[i] = r;
      index_of[r.episode_id] = i;
      attempts[r.episode_id] = 1;
      tries[r.episode_id] = 1;
      planned_of[r.episode_id] = r.episode_id;
      collector.Add(r);
      console_ran.push_back(r);
      in_flight[r.episode_id] = {r, Clock::now(), std::nullopt};
    }
    console_started.clear();
    while (!o.console && !blocked && static_cast<int>(in_flight.size()) < o.concurrency) {
      const std::optional<std::string> planned = next_planned();
      if (!planned) break;
      EpisodeRequest r = plan[index_of[*planned]];
      const int attempt = ++attempts[*planned];
      ++tries[*planned];
      r.episode_id = AttemptId(*planned, attempt);
      planned_of[r.episode_id] = *planned;
      std::string best;
      const auto now = Clock::now();
      for (const auto& [inst, s] : seen) {
        if (s.service != "h2r-simulator" || s.stopping || !current(s) || !fresh(s, now)) continue;
        if (best.empty() || sim_load[inst] < sim_load[best]) best = inst;
      }
      r.simulator_id = best;
      ++sim_load[best];
      collector.Add(r);
      bus->Publish(r);
      in_flight[r.episode_id] = {r, Clock::now(), std::nullopt};
    }
    bus->Spin(std::chrono::milliseconds(5));
    const auto now = Clock::now();
    std::vector<std::pair<std::string, std::string>> ended;
    for (auto& [id, f] : in_flight) {
      const EpisodeRecord* rec = collector.Find(id);
      if (rec && rec->outcome && !f.outcome_at) f.outcome_at = now;
      bool after = false;
      if (rec) {
        for (const TrustReport& t : rec->trust) after |= t.phase == TrustPhase::kAfter;
      }
      if (f.outcome_at &&
          (after || std::chrono::duration<double>(now - *f.outcome_at).count() > trust_grace_s)) {
        ended.emplace_back(id, "");
      } else {
        if (std::chrono::duration<double>(now - f.last_news).count() > o.episode_timeout_s) {
          ended.emplace_back(id, "timeout: no news of the episode for " +
                                     std::to_string(static_cast<int>(o.episode_timeout_s)) +
                                     " s and no outcome");
        }
      }
    }
    for (const auto& [id, failure] : ended) finish(id, failure, failure.empty() ? "" : "timeout");
  }
  const double episodes_wall_s = std::chrono::duration<double>(Clock::now() - episodes_start).count();
  // Trailing messages (the last trust estimate) before the recorder is stopped.
  for (int i = 0; i < 10; ++i) bus->Spin(std::chrono::milliseconds(10));
  // The recorder closes a file a few seconds after its episode's outcome, and on a loaded
  // machine it may trail the episodes further: stopping it then would lose files it is still
  // writing. Wait until it has closed, or given up on, the file of every episode that ran this
  // run, as long as it keeps closing files (kRecorderCatchUp_s without one is enough).
  if (recording && !shutdown.requested() && !dead.contains("h2r-recorder")) {
    auto unclosed = [&] {
      size_t n = 0;
      for (const auto& [planned, rec] : final_records) {
        n += file_not_kept(planned, rec) && rec.outcome &&
             !lost_recordings.contains(AttemptId(planned, final_attempt[planned]));
      }
      return n;
    };
    size_t left = unclosed();
    auto last_change = Clock::now();
    bool said = false;
    while (left > 0 && !shutdown.requested() &&
           std::chrono::duration<double>(Clock::now() - last_change).count() < kRecorderCatchUp_s) {
      if (!said) {
        std::cerr << "h2r study: waiting for the recorder to close " << left << " file"
                  << (left == 1 ? "" : "s") << "\n";
        said = true;
      }
      bus->Spin(std::chrono::milliseconds(20));
      beat();
      const size_t now_left = unclosed();
      if (now_left != left) last_change = Clock::now();
      left = now_left;
    }
  }

  // Versions of everything that served, then stop what we started.
  nlohmann::json service_list = nlohmann::json::array();
  for (const auto& [inst, s] : seen) {
    if (s.service == kStudyService) continue;  // the study itself (or one refused at its start)
    // What each lost or handled late, as its last heartbeat said: a message lost is not silent.
    service_list.push_back({{"service", s.service}, {"version", s.version}, {"instance", inst},
                            {"host", s.host}, {"dropped", s.dropped}, {"late", s.late}});
    if (s.dropped > 0) {
      std::cerr << "h2r study: warning: " << inst << " lost " << s.dropped
                << " messages (its heartbeats' count of DDS samples lost or rejected)\n";
    }
  }
  beat(true);
  for (const ChildExit& e : supervisor.StopAll()) {
    if (e.failed && !dead.contains(e.name)) notes.push_back("at shutdown: " + e.Describe());
  }
  // What the recorder said during its shutdown (files it closed then).
  for (int i = 0; i < 10; ++i) bus->Spin(std::chrono::milliseconds(10));

  // Every episode that ran this run has its recording whole under its final name, or is
  // reported lost; then recordings/ holds exactly the files the report uses.
  std::map<std::string, std::string> kept;  // planned id -> file name
  std::vector<std::string> lost;            // what was lost, for the message at the end
  for (auto& [planned, rec] : final_records) {
    const std::string file = AttemptId(planned, final_attempt[planned]) + ".mcap";
    if (!recording || !Ran(rec)) continue;  // an interrupted episode's file goes to aborted/
    if (fs::exists(recordings_dir / file, ec)) {
      kept[planned] = file;
      continue;
    }
    if (!rec.outcome) continue;  // nothing to keep
    const auto why = lost_recordings.find(AttemptId(planned, final_attempt[planned]));
    rec.failure = "recording lost: " + (why != lost_recordings.end()
                                            ? why->second
                                            : "no " + file + " after the recorder stopped");
    rec.failure_reason = "recording_lost";
    lost.push_back("recording of " + planned + " (" + rec.failure + ")");
  }
  std::vector<std::string> moved;
  if (recording) moved = SettleRecordings(recordings_dir.string(), plan, kept);

  // A console study's episodes that nobody started, named as the console would have.
  if (o.console) {
    for (const EpisodeRequest& left : NotStarted(planned_as, console_ran)) {
      for (EpisodeRequest& p : plan) {
        if (p.seed == left.seed && p.case_number == left.case_number) p = left;
      }
    }
  }
  // The report: one scoring path with `h2r score`, the unrun listed apart.
  std::vector<EpisodeRecord> records;
  size_t not_run = 0;
  for (const EpisodeRequest& r : plan) {
    auto it = final_records.find(r.episode_id);
    if (it != final_records.end()) {
      records.push_back(it->second);
      continue;
    }
    EpisodeRecord rec;
    rec.request = r;
    rec.failure = "not run" + (stop_reason.empty() ? std::string() : ": " + stop_reason);
    records.push_back(std::move(rec));
    ++not_run;
  }
  nlohmann::json report = Score(records);
  // Which attempt each episode's entry is, and its recording (null: none kept), apart from
  // "episodes" so that those stay exactly what `h2r score` of the recordings gives.
  nlohmann::json files = nlohmann::json::object();
  for (const EpisodeRequest& r : plan) {
    const auto a = final_attempt.find(r.episode_id);
    files[r.episode_id] = {
        {"attempt", a == final_attempt.end() ? nlohmann::json() : nlohmann::json(a->second)},
        {"recording", kept.contains(r.episode_id)
                          ? nlohmann::json("recordings/" + kept[r.episode_id])
                          : nlohmann::json()}};
  }
  report["episode_files"] = files;
  AttachReminderFields(reminder_fields, &report);
  std::vector<trust::TrustRow> rows;
  for (const EpisodeRecord& r : records) {
    if (!Ran(r)) continue;
    for (const TrustReport& t : r.trust) {
      rows.push_back({t.participant, std::string(Name(t.scenario)), t.case_number,
                      t.phase == TrustPhase::kBefore ? trust::ReportPhase::kBefore
                                                     : trust::ReportPhase::kAfter,
                      t.level});
    }
  }
  const trust::TrustAnalysis analysis = trust::Analyze(rows);
  report["trust"] = trust::ToJson(analysis);
  // The command as typed; spelled out from the options when it is not known.
  std::ostringstream command;
  if (!o.command_line.empty()) {
    command << o.command_line;
  } else {
    if (o.reminders_file.empty()) {
      command << "h2r study --participants " << o.participants << " --grid " << o.grid;
      if (o.confusion != "nearest") command << " --confusion " << o.confusion;
    } else {
      command << "h2r study --reminders " << o.reminders_file;  // participants and grid unused
    }
    command << " --seed " << o.seed << " --concurrency " << o.concurrency;
    if (o.simulators > 1) command << " --simulators " << o.simulators;
    if (o.camera_rate_hz > 0) command << " --camera-rate " << FormatRate(o.camera_rate_hz);
    if (o.console) command << " --console --listen " << o.listen;
    if (!o.console) command << (o.lockstep ? " --lockstep" : " --real-time");
  }
  const size_t ran_here = done - done_before;
  report["study"] = {
      {"command", command.str()},
      {"participants", o.participants},
      {"grid", o.grid},
      {"confusion", o.reminders_file.empty() ? nlohmann::json(o.confusion)
                                             : nlohmann::json("per line of the reminders file")},
      {"seed", o.seed},
      {"domain", o.domain},
      {"concurrency", o.concurrency},
      {"simulators", o.simulators},
      {"camera_rate_hz", o.camera_rate_hz > 0 ? nlohmann::json(o.camera_rate_hz) : nlohmann::json()},
      {"clock", o.lockstep ? "lockstep" : "real_time"},
      {"clocks_seen", clocks_seen},
      {"launched", o.launch},
      {"wall_time_s", std::chrono::duration<double>(Clock::now() - t0).count()},
      {"episodes_wall_time_s", episodes_wall_s},
      {"episodes_per_minute", episodes_wall_s > 0 ? ran_here / episodes_wall_s * 60 : 0.0},
      {"stopped", stop_reason.empty() ? nlohmann::json() : nlohmann::json(stop_reason)},
      {"resumed", o.resume},
      {"episodes_done_before", done_before},
      {"runs", runs},
  };
  nlohmann::json gap_list = nlohmann::json::array();
  for (const Gap& g : gaps) {
    gap_list.push_back(
        {{"service", g.service},
         {"from_s", std::chrono::duration<double>(g.from - t0).count()},
         {"to_s", g.open ? nlohmann::json() : nlohmann::json(std::chrono::duration<double>(g.to - t0).count())}});
  }
  report["study"]["service_gaps"] = gap_list;
  nlohmann::json stall_list = nlohmann::json::array();
  for (const Gap& g : stalls) {
    stall_list.push_back({{"service", g.service},
                          {"from_s", since_s(g.from) - kHeartbeatLossSeconds},
                          {"to_s", g.open ? nlohmann::json() : nlohmann::json(since_s(g.to))}});
  }
  report["stalls"] = stall_list;
  report["restarts"] = restarts;
  if (!o.reminders_file.empty()) report["study"]["reminders"] = o.reminders_file;
  report["services"] = service_list;
  report["model_versions"] = model_versions;
  report["aborted_recordings"] = moved;
  nlohmann::json unrun = nlohmann::json::array();
  for (const EpisodeRecord& r : records) {
    if (!Ran(r)) unrun.push_back({{"episode_id", r.request->episode_id}, {"why", r.failure}});
  }
  report["not_run"] = unrun;
  {
    const std::string asked = o.lockstep ? "lockstep" : "real_time";
    for (const auto& [clock, n] : clocks_seen) {
      if (clock == asked || o.console) continue;
      const std::string note = std::to_string(n) + " episode(s) ran in " + clock + ", not " +
                               asked + ": the simulator on the bus was started " +
                               (o.lockstep ? "without" : "with") + " --lockstep";
      std::cerr << "h2r study: " << note << "\n";
      notes.push_back(note);
    }
  }
  report["notes"] = notes;
  report["ignored_messages"] = ignored;
  report["study"]["security"] =
      o.security.enabled() ? nlohmann::json({{"pki", o.security.pki_dir},
                                             {"protection", o.security.protection}})
                           : nlohmann::json();

  // The outputs, each whole or absent under its name; what could not be written is named.
  const auto write_csv = [&](const std::string& temp, std::string* e) {
    std::ofstream csv(temp);
    trust::WriteTrustCsv(rows, csv);
    csv.flush();
    if (!csv) *e = temp + ": cannot write";
    return static_cast<bool>(csv);
  };
  if (!durable::WriteVia((out / "trust.csv").string(), write_csv, &error)) {
    lost.push_back("trust.csv (" + error + ")");
  }
  std::string png_error;
  if (!durable::WriteVia((out / "trust_curves.png").string(),
                         [&](const std::string& temp, std::string* e) {
                           return trust::WriteCurvesPng(analysis, temp, e);
                         },
                         &png_error)) {
    // No cases to draw is not a loss; a failed write is.
    if (rows.empty()) {
      report["notes"].push_back("trust curves not drawn: " + png_error);
    } else {
      lost.push_back("trust_curves.png (" + png_error + ")");
    }
  }
  report["lost"] = lost;
  if (!durable::WriteFile((out / "report.md").string(),
                          ReportMarkdown(report, trust::ToMarkdown(analysis)), &error)) {
    lost.push_back("report.md (" + error + ")");
    report["lost"] = lost;
  }
  if (!durable::WriteFile((out / "report.json").string(), report.dump(2) + "\n", &error)) {
    lost.push_back("report.json (" + error + ")");
  }
  const auto& m = report["metrics"];
  std::cerr << "h2r study: " << done << " of " << plan.size() << " episodes done ("
            << done_before << " before this run), " << successes << " successes; report in "
            << (out / "report.md").string() << "\n  attention transfer "
            << MetricCell(m["attention_transfer_accuracy"]) << ", failure avoidance "
            << MetricCell(m["failure_avoidance_accuracy"]) << ", latency p50 "
            << MetricCell(m["latency_ms"]["p50"], false) << " ms (of the "
            << m["episodes"].get<int>() << " episodes that ran)\n";
  for (const auto& [what, n] : ignored) {
    std::cerr << "h2r study: ignored " << n << " x " << what << " (report.json \"ignored_messages\")\n";
  }
  if (!restarts.empty()) {
    std::cerr << "h2r study: " << restarts.size()
              << " service restarts (report.json \"restarts\")\n";
  }
  if (not_run > 0 || !lost.empty() || !stop_reason.empty()) {
    if (!stop_reason.empty()) std::cerr << "h2r study: stopped early: " << stop_reason << "\n";
    for (const std::string& l : lost) std::cerr << "h2r study: lost: " << l << "\n";
    if (not_run > 0) std::cerr << "h2r study: not run: " << not_run << " episodes\n";
    std::cerr << "h2r study: continue with: h2r study --resume " << o.out_dir << "\n";
    return bus::kExitFailure;
  }
  return bus::kExitOk;
}

}  // namespace h2r::front
