#include "study_robust.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "durable_file.h"
#include "recordings.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

constexpr const char* kStudyJsonFormat = "h2r.study/1";

bool Positive(double v, const std::string& flag, std::string* error) {
  if (std::isfinite(v) && v > 0) return true;
  *error = flag + " must be a positive number of seconds, got " + std::to_string(v);
  return false;
}

}  // namespace

bool CheckStudyOptions(const StudyOptions& o, std::string* error) {
  if (!Positive(o.correction_deadline_s, "--correction-deadline", error) ||
      !Positive(o.episode_timeout_s, "--episode-timeout", error) ||
      !Positive(o.discovery_timeout_s, "--discovery-timeout", error) ||
      !Positive(o.stall_timeout_s, "--stall-timeout", error)) {
    return false;
  }
  if (o.correction_deadline_s > 3600) {
    *error = "--correction-deadline must be at most 3600 s";
    return false;
  }
  if (o.episode_timeout_s <= o.correction_deadline_s) {
    *error = "--episode-timeout (" + std::to_string(o.episode_timeout_s) +
             " s) must be longer than --correction-deadline (" +
             std::to_string(o.correction_deadline_s) + " s): no episode could finish";
    return false;
  }
  if (o.stall_timeout_s < kHeartbeatLossSeconds) {
    *error = "--stall-timeout must be at least " + std::to_string(int(kHeartbeatLossSeconds)) +
             " s (a service is first called stalled after that long without a heartbeat)";
    return false;
  }
  if (!(std::isfinite(o.swap_grace_s) && o.swap_grace_s >= 0)) {
    *error = "--swap-grace must be >= 0 s";
    return false;
  }
  if (o.participants < 1) {
    *error = "--participants must be at least 1";
    return false;
  }
  if (o.concurrency < 1) {
    *error = "--concurrency must be at least 1";
    return false;
  }
  if (!(o.camera_rate_hz == 0 || (o.camera_rate_hz >= 1 && o.camera_rate_hz <= 120))) {
    *error = "--camera-rate must be 1..120 frames per second";
    return false;
  }
  if (o.simulators < 1 || o.simulators > 16) {
    *error = "--simulators must be 1..16";
    return false;
  }
  if (o.console && o.resume) {
    *error = "--resume continues a simulated panel's study; a console study is paced by its "
             "participants and is not resumed (start a new one with --out elsewhere)";
    return false;
  }
  if (o.max_restarts < 0 || o.max_restarts > 1000) {
    *error = "--max-restarts must be 0..1000";
    return false;
  }
  if (o.max_attempts < 1 || o.max_attempts > 100) {
    *error = "--max-attempts must be 1..100";
    return false;
  }
  if (o.out_dir.empty()) {
    *error = "--out must name a directory";
    return false;
  }
  std::error_code ec;
  if (fs::exists(o.out_dir, ec) && !fs::is_directory(o.out_dir, ec)) {
    *error = "--out " + o.out_dir + " exists and is not a directory";
    return false;
  }
  return true;
}

std::string AttemptId(const std::string& episode_id, int attempt) {
  return attempt <= 1 ? episode_id : episode_id + "-attempt" + std::to_string(attempt);
}

nlohmann::json SettingsJson(const StudyOptions& o) {
  return {{"participants", o.participants},
          {"grid", o.grid},
          {"confusion", o.confusion},
          {"seed", o.seed},
          {"concurrency", o.concurrency},
          {"simulators", o.simulators},
          {"camera_rate_hz", o.camera_rate_hz},
          {"lockstep", o.lockstep},
          {"correction_deadline_s", o.correction_deadline_s},
          {"episode_timeout_s", o.episode_timeout_s},
          {"discovery_timeout_s", o.discovery_timeout_s},
          {"swap_grace_s", o.swap_grace_s},
          {"stall_timeout_s", o.stall_timeout_s},
          {"max_restarts", o.max_restarts},
          {"max_attempts", o.max_attempts},
          {"reminders_file", o.reminders_file},
          {"model", o.model}};
}

bool LoadStudyJson(const std::string& dir, StudyOptions* o, nlohmann::json* restarts,
                   nlohmann::json* runs, std::string* error) {
  const fs::path path = fs::path(dir) / "study.json";
  std::ifstream in(path);
  if (!in) {
    *error = path.string() + ": cannot open (is " + dir + " the --out of a study?)";
    return false;
  }
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != kStudyJsonFormat ||
      !j.contains("settings") || !j["settings"].is_object()) {
    *error = path.string() + ": not a study state file (" + kStudyJsonFormat + ")";
    return false;
  }
  try {
    const nlohmann::json& s = j["settings"];
    o->participants = s.at("participants").get<int>();
    o->grid = s.at("grid").get<std::string>();
    o->confusion = s.value("confusion", "nearest");  // studies saved before --confusion
    o->seed = s.at("seed").get<uint64_t>();
    o->concurrency = s.at("concurrency").get<int>();
    o->simulators = s.value("simulators", 1);  // studies saved before --simulators
    // Studies saved before --camera-rate drew at the renderer's own 15 Hz.
    o->camera_rate_hz = s.value("camera_rate_hz", 15.0);
    o->lockstep = s.value("lockstep", false);  // studies saved before lockstep ran in real time
    o->correction_deadline_s = s.at("correction_deadline_s").get<double>();
    o->episode_timeout_s = s.at("episode_timeout_s").get<double>();
    o->discovery_timeout_s = s.at("discovery_timeout_s").get<double>();
    o->swap_grace_s = s.at("swap_grace_s").get<double>();
    o->stall_timeout_s = s.at("stall_timeout_s").get<double>();
    o->max_restarts = s.at("max_restarts").get<int>();
    o->max_attempts = s.at("max_attempts").get<int>();
    o->reminders_file = s.at("reminders_file").get<std::string>();
    o->model = s.at("model").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    *error = path.string() + ": settings: " + e.what();
    return false;
  }
  *restarts = j.value("restarts", nlohmann::json::array());
  *runs = j.value("runs", nlohmann::json::array());
  return true;
}

bool SaveStudyJson(const StudyOptions& o, const nlohmann::json& restarts,
                   const nlohmann::json& runs, std::string* error) {
  const nlohmann::json j = {{"format", kStudyJsonFormat},
                            {"settings", SettingsJson(o)},
                            {"restarts", restarts},
                            {"runs", runs}};
  return durable::WriteFile((fs::path(o.out_dir) / "study.json").string(), j.dump(2) + "\n", error);
}

bool EpisodeComplete(const EpisodeRecord& r, bool need_trust_after) {
  if (!r.request || !r.outcome || !r.failure.empty()) return false;
  if (!need_trust_after) return true;
  for (const TrustReport& t : r.trust) {
    if (t.phase == TrustPhase::kAfter) return true;
  }
  return false;
}

PriorRun ScanRecordings(const std::string& dir, const std::vector<EpisodeRequest>& plan) {
  PriorRun prior;
  std::set<std::string> planned;
  for (const EpisodeRequest& r : plan) planned.insert(r.episode_id);
  // "<planned>.mcap", "<planned>-attemptN.mcap", and the same with ".part".
  static const std::regex kName(R"(^(.*?)(-attempt([0-9]+))?\.mcap(\.part)?$)");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return prior;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file()) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    std::smatch m;
    const std::string name = f.filename().string();
    if (!std::regex_match(name, m, kName) || !planned.contains(m[1].str())) continue;
    const std::string id = m[1].str();
    const int attempt = m[3].matched ? std::stoi(m[3].str()) : 1;
    prior.last_attempt[id] = std::max(prior.last_attempt[id], attempt);
    if (m[4].matched) continue;  // a .part is never whole
    std::vector<EpisodeRecord> records;
    std::vector<SkippedFile> skipped;
    std::string error;
    LoadRecords({f.string()}, &records, &skipped, &error);
    for (const SkippedFile& s : skipped) prior.damaged.push_back(s.file + ": " + s.error);
    for (EpisodeRecord& r : records) {
      if (!r.request || r.request->episode_id != AttemptId(id, attempt)) continue;
      if (!EpisodeComplete(r, true)) continue;
      PriorEpisode& p = prior.done[id];
      if (attempt < p.attempt) continue;
      p.attempt = attempt;
      r.request->episode_id = id;
      p.record = std::move(r);
      p.recording = name;
    }
  }
  return prior;
}

std::vector<std::string> SettleRecordings(const std::string& dir,
                                          const std::vector<EpisodeRequest>& plan,
                                          const std::map<std::string, std::string>& kept) {
  std::vector<std::string> moved;
  std::set<std::string> planned;
  for (const EpisodeRequest& r : plan) planned.insert(r.episode_id);
  static const std::regex kName(R"(^(.*?)(-attempt[0-9]+)?\.mcap(\.part)?$)");
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file()) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    std::smatch m;
    const std::string name = f.filename().string();
    if (!std::regex_match(name, m, kName) || !planned.contains(m[1].str())) continue;
    const auto k = kept.find(m[1].str());
    if (k != kept.end() && k->second == name) continue;
    const fs::path aborted = fs::path(dir) / "aborted";
    fs::create_directories(aborted, ec);
    fs::path to = aborted / name;
    for (int n = 2; fs::exists(to, ec); ++n) to = aborted / (name + "." + std::to_string(n));
    fs::rename(f, to, ec);
    if (!ec) moved.push_back(f.filename().string() + " -> aborted/" + to.filename().string());
  }
  return moved;
}

}  // namespace h2r::front
