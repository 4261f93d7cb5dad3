#include "study.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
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
#include "score.h"
#include "secure_env.h"
#include "supervisor.h"
#include "analysis/trust_stats.h"

namespace h2r::front {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr double kHeartbeatLoss_s = 4.0;   // a service silent this long is dead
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
    r.correction_deadline_s = o.correction_deadline_s;
    r.episode_id = study_id + "-line" + Pad(line_no, 4) + "-" + std::string(Name(*sc)) + "-" +
                   std::string(Name(*mi));
    if (kept) {
      nlohmann::json rest = nlohmann::json::object();
      for (const auto& [key, value] : j.items()) {
        if (key != "scenario" && key != "mistake" && key != "seed" && key != "text" &&
            key != "participant") {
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
};

struct InFlight {
  EpisodeRequest request;
  Clock::time_point started;
  std::optional<Clock::time_point> outcome_at;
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
    md << st["participants"] << " participants, grid " << st["grid"].get<std::string>();
  }
  md << ", seed " << st["seed"] << ", concurrency "
     << st["concurrency"] << "), wall time " << Duration(st["wall_time_s"].get<double>())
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
  md << "\n## Trust\n\n" << trust_md << "\n![trust curves](trust_curves.png)\n\n";
  md << "## Services\n\n| service | version | instance |\n|---|---|---|\n";
  for (const auto& s : report["services"]) {
    md << "| " << s["service"].get<std::string>() << " | " << s["version"].get<std::string>()
       << " | " << s["instance"].get<std::string>() << " |\n";
  }
  std::map<std::string, int> reasons;
  for (const auto& e : report["episodes"]) {
    if (!e["success"].get<bool>()) ++reasons[e["reason"].get<std::string>()];
  }
  if (!reasons.empty()) {
    md << "\n## Failures by reason\n\n| reason | episodes |\n|---|---|\n";
    for (const auto& [r, n] : reasons) md << "| " << r << " | " << n << " |\n";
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

int RunStudy(const StudyOptions& o) {
  bus::ShutdownSignal shutdown;  // first: every thread after it inherits the blocked mask
  std::vector<EpisodeRequest> plan;
  std::map<std::string, nlohmann::json> reminder_fields;  // by episode id
  std::string error;
  if (!o.reminders_file.empty()) {
    if (!PlanFromReminders(o, &plan, &error, &reminder_fields)) {
      std::cerr << "h2r study: " << error << "\n";
      return bus::kExitUsage;
    }
  } else {
    plan = PlanStudy(o);
  }
  std::error_code ec;
  fs::create_directories(fs::path(o.out_dir) / "recordings", ec);
  fs::create_directories(fs::path(o.out_dir) / "logs", ec);
  if (ec) {
    std::cerr << "h2r study: cannot create " << o.out_dir << ": " << ec.message() << "\n";
    return bus::kExitUsage;
  }
  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  const auto t0 = Clock::now();

  // The services, as supervised children.
  Supervisor supervisor;
  std::vector<std::string> services = o.services.empty() ? AllServices() : o.services;
  ConsoleStudy console;
  if (o.console) {
    services = ConsoleServices(services);
    if (!PrepareConsoleStudy(o, plan, &console, &error)) {
      std::cerr << "h2r study: " << error << "\n";
      return bus::kExitFailure;
    }
  }
  SecureEnv secure;
  if (!secure.Prepare(o.security, o.domain, std::getenv("CYCLONEDDS_URI"),
                      o.launch ? services : std::vector<std::string>{}, "study", &error)) {
    std::cerr << "h2r study: " << error << "\n";
    return bus::kExitUsage;
  }
  if (o.launch) {
    const std::string bin = BinDir();
    for (const std::string& name : services) {
      ChildSpec spec;
      spec.name = name;
      spec.argv = {bin + "/" + name, "--domain", std::to_string(o.domain)};
      if (name == "h2r-recorder") {
        spec.argv.insert(spec.argv.end(), {"--out", (fs::path(o.out_dir) / "recordings").string()});
      }
      if (!o.model.empty() && (name == "h2r-language-encoder" || name == "h2r-attention-fusion")) {
        spec.argv.insert(spec.argv.end(), {"--model", o.model});
      }
      if (o.console) {
        for (std::string& a : ConsoleServiceArgs(name, o, console)) spec.argv.push_back(a);
      }
      spec.log_path = (fs::path(o.out_dir) / "logs" / (name + ".log")).string();
      spec.env = secure.ChildEnv(name);
      if (!supervisor.Start(spec, &error)) {
        std::cerr << "h2r study: " << error << "\n";
        return bus::kExitFailure;
      }
    }
  }

  secure.ApplySelf();
  auto bus = bus::CycloneBus::Create(o.domain, &error);
  if (!bus) {
    std::cerr << "h2r study: " << error << "\n";
    return bus::kExitFailure;
  }
  shutdown.OnSignal([&] { bus->Wake(); });
  EpisodeCollector collector;
  std::map<std::string, ServiceSeen> seen;  // by instance
  std::set<std::string> model_versions;
  bus->Subscribe<ServiceHeartbeat>([&](const ServiceHeartbeat& hb) {
    ServiceSeen& s = seen[hb.instance];
    s = {hb.service, hb.version, hb.host, Clock::now(), hb.stopping, hb.busy_episode};
  });
  bus->Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& m) { collector.Add(m); });
  bus->Subscribe<Reminder>([&](const Reminder& m) { collector.Add(m); });
  bus->Subscribe<HumanAnnotation>([&](const HumanAnnotation& m) { collector.Add(m); });
  bus->Subscribe<ReminderEncoding>([&](const ReminderEncoding& m) {
    collector.Add(m);
    model_versions.insert(m.model_version);
  });
  bus->Subscribe<AttentionMap>([&](const AttentionMap& m) { collector.Add(m); });
  bus->Subscribe<CorrectionCommand>([&](const CorrectionCommand& m) { collector.Add(m); });
  bus->Subscribe<TrustReport>([&](const TrustReport& m) { collector.Add(m); });
  // A console study: the participants start the episodes (h2r-console requests them).
  std::vector<EpisodeRequest> console_started, console_ran;
  if (o.console) {
    bus->Subscribe<EpisodeRequest>([&](const EpisodeRequest& r) { console_started.push_back(r); });
  }
  bus->Advertise<EpisodeRequest>();

  // Which required services are missing, or dead (with why). A service whose every instance
  // stopped cleanly is in a gap (being swapped) until another instance answers or the grace
  // runs out.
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
  std::vector<std::string> notes;
  auto check_deaths = [&] {
    for (const ChildExit& e : supervisor.Reap()) {
      // A clean exit after announcing it is a stop, judged by the heartbeats below.
      if (WIFEXITED(e.status) && WEXITSTATUS(e.status) == 0) {
        notes.push_back("stopped during the study: " + e.Describe());
      } else {
        dead[e.name] = e.Describe();
      }
    }
    const auto now = Clock::now();
    for (const std::string& name : services) {
      if (dead.contains(name)) continue;
      bool any = false, alive = false, stopped = false;
      for (const auto& [inst, s] : seen) {
        if (s.service != name) continue;
        any = true;
        const bool fresh = std::chrono::duration<double>(now - s.last).count() < kHeartbeatLoss_s;
        alive |= !s.stopping && fresh;
        stopped |= s.stopping;
      }
      Gap* gap = open_gap(name);
      if (alive) {
        if (gap) {
          gap->open = false;
          gap->to = now;
          std::cerr << "\nh2r study: " << name << " is back after "
                    << static_cast<int>(std::chrono::duration<double>(now - gap->from).count() + 0.5)
                    << " s\n";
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
      dead[name] = name + " stopped answering (no heartbeat for " +
                   std::to_string(static_cast<int>(kHeartbeatLoss_s)) + " s)";
    }
  };
  auto missing = [&] {
    std::vector<std::string> m;
    for (const std::string& name : services) {
      bool found = false;
      for (const auto& [inst, s] : seen) found |= s.service == name && !s.stopping;
      if (!found) m.push_back(name);
    }
    return m;
  };

  // Discovery: every service heard, and its readers matched.
  std::cerr << "h2r study: waiting for " << services.size() << " services on domain "
            << o.domain << "\n";
  const auto discovery_end = t0 + std::chrono::duration<double>(o.discovery_timeout_s);
  // The request's readers (simulator, instructor, recorder) must be matched before we send.
  uint32_t request_readers = 0;
  for (const std::string& name : services) {
    request_readers += name == "h2r-simulator" || name == "h2r-instructor" || name == "h2r-recorder";
  }
  while (!missing().empty() ||
         bus->MatchedReaders(bus::Topic<EpisodeRequest>()) < request_readers) {
    bus->Spin(std::chrono::milliseconds(20));
    check_deaths();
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
  // A moment for the services to discover each other, not only us.
  for (int i = 0; i < 25; ++i) bus->Spin(std::chrono::milliseconds(20));
  if (o.console && !AnnounceConsole(console, 10.0, std::cerr)) {
    std::cerr << "h2r study: h2r-console did not say where it listens; see " << o.out_dir
              << "/logs/h2r-console.log\n";
    supervisor.StopAll();
    return bus::kExitFailure;
  }
  // Episodes in the order they ran (a console study renames them after the entered ids).
  std::vector<std::string> ran;
  const double trust_grace_s = o.console ? o.episode_timeout_s : kTrustGrace_s;

  // Episodes, at most `concurrency` in flight, each on the least loaded simulator.
  std::map<std::string, InFlight> in_flight;
  std::map<std::string, int> sim_load;  // simulator instance -> episodes we gave it
  size_t next = 0, done = 0, successes = 0;
  std::string stop_reason;
  auto finish = [&](const std::string& id, const std::string& failure) {
    auto it = in_flight.find(id);
    if (it == in_flight.end()) return;
    if (!failure.empty()) collector.Get(id).failure = failure;
    // An episode whose reminder went uncorrected while a service was being swapped.
    EpisodeRecord& rec = collector.Get(id);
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
    if (sim_load.contains(it->second.request.simulator_id)) --sim_load[it->second.request.simulator_id];
    const EpisodeRecord* r = collector.Find(id);
    successes += r && r->failure.empty() && r->outcome && r->outcome->success;
    ++done;
    in_flight.erase(it);
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const double left = done ? elapsed / done * (plan.size() - done) : NAN;
    std::fprintf(stderr, "\r[%4zu/%zu] %zu successes, elapsed %s, ~%s left   ", done, plan.size(),
                 successes, Duration(elapsed).c_str(), Duration(left).c_str());
    if (done == plan.size()) std::fprintf(stderr, "\n");
  };
  const auto episodes_start = Clock::now();
  while (done < plan.size()) {
    check_deaths();
    if (!dead.empty() && stop_reason.empty()) {
      for (const auto& [name, d] : dead) stop_reason += (stop_reason.empty() ? "" : "; ") + d;
      stop_reason = "service died: " + stop_reason;
    }
    if (shutdown.requested() && stop_reason.empty()) stop_reason = "study interrupted by signal";
    if (!stop_reason.empty()) {
      std::vector<std::string> ids;
      for (const auto& [id, f] : in_flight) ids.push_back(id);
      for (const std::string& id : ids) finish(id, stop_reason);
      // What never started (a console study: the episodes nobody started).
      std::vector<EpisodeRequest> left(plan.begin() + static_cast<long>(next), plan.end());
      if (o.console) left = NotStarted(plan, console_ran);
      for (const EpisodeRequest& p : left) {
        ran.push_back(p.episode_id);
        collector.Add(p);
        collector.Get(p.episode_id).failure = "not run: " + stop_reason;
        ++next;
        ++done;
      }
      std::fprintf(stderr, "\n");
      break;
    }
    bool in_gap = false;
    for (const Gap& g : gaps) in_gap |= g.open;
    for (EpisodeRequest& r : console_started) {
      if (in_flight.contains(r.episode_id) || collector.Find(r.episode_id) || next >= plan.size()) {
        continue;
      }
      ++next;
      collector.Add(r);
      ran.push_back(r.episode_id);
      console_ran.push_back(r);
      in_flight[r.episode_id] = {r, Clock::now(), std::nullopt};
    }
    console_started.clear();
    while (!o.console && !in_gap && static_cast<int>(in_flight.size()) < o.concurrency &&
           next < plan.size()) {
      EpisodeRequest r = plan[next++];
      std::string best;
      for (const auto& [inst, s] : seen) {
        if (s.service != "h2r-simulator" || s.stopping) continue;
        if (best.empty() || sim_load[inst] < sim_load[best]) best = inst;
      }
      r.simulator_id = best;
      ++sim_load[best];
      collector.Add(r);
      ran.push_back(r.episode_id);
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
      } else if (std::chrono::duration<double>(now - f.started).count() > o.episode_timeout_s) {
        ended.emplace_back(id, "timeout: no outcome within " +
                                   std::to_string(static_cast<int>(o.episode_timeout_s)) + " s");
      }
    }
    for (const auto& [id, failure] : ended) finish(id, failure);
  }
  const double episodes_wall_s = std::chrono::duration<double>(Clock::now() - episodes_start).count();
  // Trailing messages (the last trust estimate) before the recorder is stopped.
  for (int i = 0; i < 10; ++i) bus->Spin(std::chrono::milliseconds(10));

  // Versions of everything that served, then stop what we started.
  nlohmann::json service_list = nlohmann::json::array();
  for (const auto& [inst, s] : seen) {
    service_list.push_back({{"service", s.service}, {"version", s.version}, {"instance", inst},
                            {"host", s.host}});
  }
  for (const ChildExit& e : supervisor.StopAll()) {
    const bool clean = WIFEXITED(e.status) && WEXITSTATUS(e.status) == 0;
    if (!clean && !dead.contains(e.name)) notes.push_back("at shutdown: " + e.Describe());
  }

  // The report: one scoring path with `h2r score`.
  const std::vector<EpisodeRecord> records = collector.Records(ran);
  nlohmann::json report = Score(records);
  AttachReminderFields(reminder_fields, &report);
  std::vector<trust::TrustRow> rows;
  for (const EpisodeRecord& r : records) {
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
    } else {
      command << "h2r study --reminders " << o.reminders_file;  // participants and grid unused
    }
    command << " --seed " << o.seed << " --concurrency " << o.concurrency;
    if (o.console) command << " --console --listen " << o.listen;
  }
  report["study"] = {
      {"command", command.str()},
      {"participants", o.participants},
      {"grid", o.grid},
      {"seed", o.seed},
      {"domain", o.domain},
      {"concurrency", o.concurrency},
      {"launched", o.launch},
      {"wall_time_s", std::chrono::duration<double>(Clock::now() - t0).count()},
      {"episodes_wall_time_s", episodes_wall_s},
      {"episodes_per_minute", episodes_wall_s > 0 ? done / episodes_wall_s * 60 : 0.0},
      {"stopped", stop_reason.empty() ? nlohmann::json() : nlohmann::json(stop_reason)},
  };
  nlohmann::json gap_list = nlohmann::json::array();
  for (const Gap& g : gaps) {
    gap_list.push_back(
        {{"service", g.service},
         {"from_s", std::chrono::duration<double>(g.from - t0).count()},
         {"to_s", g.open ? nlohmann::json() : nlohmann::json(std::chrono::duration<double>(g.to - t0).count())}});
  }
  report["study"]["service_gaps"] = gap_list;
  if (!o.reminders_file.empty()) report["study"]["reminders"] = o.reminders_file;
  report["services"] = service_list;
  report["model_versions"] = model_versions;
  report["notes"] = notes;
  report["study"]["security"] =
      o.security.enabled() ? nlohmann::json({{"pki", o.security.pki_dir},
                                             {"protection", o.security.protection}})
                           : nlohmann::json();

  const fs::path out(o.out_dir);
  std::ofstream(out / "report.json") << report.dump(2) << "\n";
  {
    std::ofstream csv(out / "trust.csv");
    trust::WriteTrustCsv(rows, csv);
  }
  if (!trust::WriteCurvesPng(analysis, (out / "trust_curves.png").string(), &error)) {
    notes.push_back("trust curves not drawn: " + error);
  }
  std::ofstream(out / "report.md") << ReportMarkdown(report, trust::ToMarkdown(analysis));
  const auto& m = report["metrics"];
  std::cerr << "h2r study: " << done << " episodes, " << successes << " successes; report in "
            << (out / "report.md").string() << "\n  attention transfer "
            << MetricCell(m["attention_transfer_accuracy"]) << ", failure avoidance "
            << MetricCell(m["failure_avoidance_accuracy"]) << ", latency p50 "
            << MetricCell(m["latency_ms"]["p50"], false) << " ms\n";
  if (!stop_reason.empty()) {
    std::cerr << "h2r study: stopped early: " << stop_reason << "\n";
    return bus::kExitFailure;
  }
  return bus::kExitOk;
}

}  // namespace h2r::front
