#include "score.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace h2r::front {

const EpisodeRecord* EpisodeCollector::Find(const std::string& episode_id) const {
  auto it = records_.find(episode_id);
  return it == records_.end() ? nullptr : &it->second;
}

std::vector<EpisodeRecord> EpisodeCollector::Records(const std::vector<std::string>& order) const {
  std::vector<EpisodeRecord> out;
  if (order.empty()) {
    for (const auto& [id, r] : records_) out.push_back(r);
  } else {
    for (const std::string& id : order) {
      if (const EpisodeRecord* r = Find(id)) out.push_back(*r);
    }
  }
  return out;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

std::optional<bool> AttentionTransferred(const EpisodeRecord& r) {
  if (!r.annotation || r.annotation->focus_cells.empty()) return std::nullopt;
  if (!r.attention || r.attention->status != Status::kOk || r.attention->attention2.empty()) {
    return false;
  }
  const auto& cells = r.annotation->focus_cells;
  return r.attention->grid_cols == r.annotation->grid_cols &&
         r.attention->grid_rows == r.annotation->grid_rows &&
         std::find(cells.begin(), cells.end(), r.attention->peak_cell) != cells.end();
}

namespace {

nlohmann::json OrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

// The probability of the solution the robot would adopt: its choice, or when it held, the
// best alternative it turned down.
std::optional<double> TopProbability(const EpisodeRecord& r) {
  if (!r.correction) return std::nullopt;
  if (r.correction->status == Status::kOk) return r.correction->probability;
  if (!r.correction->alternatives.empty()) return r.correction->alternatives.front().probability;
  return std::nullopt;
}

nlohmann::json CorrectionJson(const Correction& c) {
  nlohmann::json j = {{"kind", Name(c.kind)}, {"describe", Describe(c)}};
  if (c.kind == CorrectionKind::kChangeAction) j["action"] = Name(c.action);
  if (c.kind == CorrectionKind::kChangeGrasp) j["grasp"] = Name(c.grasp);
  if (!c.target_object.empty()) j["target_object"] = c.target_object;
  if (c.kind == CorrectionKind::kChangePlacement) {
    j["relation"] = Name(c.relation);
    j["target_place"] = c.target_place;
  }
  return j;
}

nlohmann::json Figures(const std::vector<const EpisodeRecord*>& rs) {
  size_t n = 0, successes = 0, mistakes = 0, avoided = 0, annotated = 0, transferred = 0;
  std::vector<double> latency, top;
  for (const EpisodeRecord* r : rs) {
    ++n;
    const bool success = r->outcome && r->outcome->success && r->failure.empty();
    successes += success;
    if (r->request && r->request->mistake != Mistake::kNone) {
      ++mistakes;
      avoided += success;
    }
    if (auto t = AttentionTransferred(*r)) {
      ++annotated;
      transferred += *t;
    }
    if (r->outcome && r->outcome->latency_ms >= 0) latency.push_back(r->outcome->latency_ms);
    if (auto p = TopProbability(*r)) top.push_back(*p);
  }
  auto ratio = [](size_t a, size_t b) { return b ? nlohmann::json(double(a) / b) : nlohmann::json(); };
  double top_mean = 0;
  for (double p : top) top_mean += p;
  return {
      {"episodes", n},
      {"successes", successes},
      {"success_rate", ratio(successes, n)},
      {"mistake_episodes", mistakes},
      {"failure_avoidance_accuracy", ratio(avoided, mistakes)},
      {"attention_episodes", annotated},
      {"attention_transfer_accuracy", ratio(transferred, annotated)},
      {"mean_top_solution_probability",
       top.empty() ? nlohmann::json() : nlohmann::json(top_mean / top.size())},
      {"latency_ms",
       {{"n", latency.size()},
        {"p50", OrNull(Percentile(latency, 50))},
        {"p99", OrNull(Percentile(latency, 99))},
        {"max", latency.empty() ? nlohmann::json()
                                : nlohmann::json(*std::max_element(latency.begin(), latency.end()))}}},
  };
}

}  // namespace

nlohmann::json EpisodeJson(const EpisodeRecord& r) {
  nlohmann::json j;
  if (r.request) {
    j["episode_id"] = r.request->episode_id;
    j["participant"] = r.request->participant;
    j["case"] = r.request->case_number;
    j["scenario"] = Name(r.request->scenario);
    j["mistake"] = Name(r.request->mistake);
    j["seed"] = r.request->seed;
  }
  const bool ran = r.failure.empty() && r.outcome;
  j["success"] = ran && r.outcome->success;
  j["reason"] = !r.failure.empty() ? "not_run" : r.outcome ? r.outcome->reason : "no_outcome";
  j["detail"] = !r.failure.empty() ? r.failure : r.outcome ? r.outcome->detail : "";
  j["latency_ms"] = r.outcome && r.outcome->latency_ms >= 0 ? nlohmann::json(r.outcome->latency_ms)
                                                            : nlohmann::json();
  j["reminder"] = r.reminder ? nlohmann::json(r.reminder->text) : nlohmann::json();
  j["alert_sim_time_s"] = r.reminder ? nlohmann::json(r.reminder->sim_time_ns * 1e-9) : nlohmann::json();
  if (r.encoding) j["encoding_status"] = Name(r.encoding->status);
  if (r.attention) {
    j["attention_status"] = Name(r.attention->status);
    j["attention_peak_cell"] = r.attention->peak_cell;
  }
  const auto transferred = AttentionTransferred(r);
  j["attention_transferred"] = transferred ? nlohmann::json(*transferred) : nlohmann::json();
  if (r.annotation) {
    j["focus_object"] = r.annotation->focus_object;
    j["focus_cells"] = r.annotation->focus_cells;
    j["expected_correction"] = CorrectionJson(r.annotation->expected);
  }
  if (r.correction) {
    j["correction_status"] = Name(r.correction->status);
    j["correction"] = CorrectionJson(r.correction->choice);
    j["correction_probability"] = r.correction->probability;
    if (!r.correction->reason.empty()) j["correction_reason"] = r.correction->reason;
  }
  const auto top = TopProbability(r);
  j["top_solution_probability"] = top ? nlohmann::json(*top) : nlohmann::json();
  j["served_by"] = r.outcome ? r.outcome->served_by : std::vector<std::string>{};
  nlohmann::json trust = nlohmann::json::object();
  for (const TrustReport& t : r.trust) trust[std::string(Name(t.phase))] = t.level;
  j["trust"] = trust;
  return j;
}

nlohmann::json Metrics(const std::vector<EpisodeRecord>& records) {
  std::vector<const EpisodeRecord*> all;
  std::map<std::string, std::vector<const EpisodeRecord*>> by_case;
  for (const EpisodeRecord& r : records) {
    all.push_back(&r);
    if (r.request) {
      by_case[std::string(Name(r.request->scenario)) + "/" + std::string(Name(r.request->mistake))]
          .push_back(&r);
    }
  }
  nlohmann::json m = Figures(all);
  nlohmann::json cases = nlohmann::json::object();
  for (const auto& [key, rs] : by_case) cases[key] = Figures(rs);
  m["by_case"] = cases;
  return m;
}

nlohmann::json Score(const std::vector<EpisodeRecord>& records) {
  // One canonical order (by episode id), so a live study and its recordings, however the
  // files are listed, give the same episodes and bit-identical metrics.
  std::vector<EpisodeRecord> sorted = records;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return (a.request ? a.request->episode_id : "") < (b.request ? b.request->episode_id : "");
  });
  nlohmann::json episodes = nlohmann::json::array();
  for (const EpisodeRecord& r : sorted) episodes.push_back(EpisodeJson(r));
  return {{"episodes", episodes}, {"metrics", Metrics(sorted)}};
}

}  // namespace h2r::front
