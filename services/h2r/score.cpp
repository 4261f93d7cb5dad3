#include "score.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <set>
#include <sstream>

#include "bus/cli.h"
#include "recordings.h"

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

std::optional<bool> CorrectionAsExpected(const EpisodeRecord& r) {
  if (!r.annotation || r.annotation->expected.kind == CorrectionKind::kNone || !r.correction) {
    return std::nullopt;
  }
  return r.correction->status == Status::kOk &&
         Describe(r.correction->choice) == Describe(r.annotation->expected);
}

namespace {

// Which object a wrong region took (h2r study --confusion): the nearest of the kind, or another.
const char* ConfusionName(const EpisodeRequest& r) { return r.confusion == 0 ? "nearest" : "any"; }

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
  size_t expected = 0, as_expected = 0, clarified = 0, clarified_successes = 0;
  size_t avoided_first_time = 0;
  std::vector<double> latency, top;
  for (const EpisodeRecord* r : rs) {
    ++n;
    const bool success = r->outcome && r->outcome->success && r->failure.empty();
    successes += success;
    clarified += r->answer.has_value();
    clarified_successes += success && r->answer;
    if (r->request && r->request->mistake != Mistake::kNone) {
      ++mistakes;
      avoided += success;
      avoided_first_time += success && !r->answer;
    }
    if (auto t = AttentionTransferred(*r)) {
      ++annotated;
      transferred += *t;
    }
    if (auto c = CorrectionAsExpected(*r)) {
      ++expected;
      as_expected += *c;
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
      // Successes without the robot asking back, and the episodes where it asked.
      {"failure_avoidance_first_time", ratio(avoided_first_time, mistakes)},
      {"clarifications", clarified},
      {"clarification_share", ratio(clarified, n)},
      {"clarified_successes", clarified_successes},
      {"attention_episodes", annotated},
      {"attention_transfer_accuracy", ratio(transferred, annotated)},
      {"correction_episodes", expected},
      {"correction_accuracy", ratio(as_expected, expected)},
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
    if (r.request->mistake == Mistake::kWrongRegion) {
      j["confusion"] = ConfusionName(*r.request);
    }
  }
  const bool ran = r.failure.empty() && r.outcome;
  j["success"] = ran && r.outcome->success;
  j["reason"] = !r.failure.empty() ? (r.failure_reason.empty() ? "not_run" : r.failure_reason) : r.outcome ? r.outcome->reason : "no_outcome";
  j["detail"] = !r.failure.empty() ? r.failure : r.outcome ? r.outcome->detail : "";
  j["latency_ms"] = r.outcome && r.outcome->latency_ms >= 0 ? nlohmann::json(r.outcome->latency_ms)
                                                            : nlohmann::json();
  j["reminder"] = r.reminder ? nlohmann::json(r.reminder->text) : nlohmann::json();
  j["clarification"] = r.answer ? nlohmann::json(r.answer->text) : nlohmann::json();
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

bool Ran(const EpisodeRecord& r) {
  return r.failure.empty() || !(r.failure_reason.empty() || r.failure_reason == "not_run" ||
                                r.failure_reason == "interrupted" ||
                                r.failure_reason == "recording_lost");
}

nlohmann::json Metrics(const std::vector<EpisodeRecord>& records) {
  std::vector<const EpisodeRecord*> all;
  std::map<std::string, std::vector<const EpisodeRecord*>> by_case, by_confusion;
  nlohmann::json unrun = nlohmann::json::array();
  for (const EpisodeRecord& r : records) {
    // Only what ran is a figure; the rest is listed apart.
    if (!Ran(r)) {
      unrun.push_back(r.request ? r.request->episode_id : std::string());
      continue;
    }
    all.push_back(&r);
    if (r.request) {
      by_case[std::string(Name(r.request->scenario)) + "/" + std::string(Name(r.request->mistake))]
          .push_back(&r);
      if (r.request->mistake == Mistake::kWrongRegion) {
        by_confusion[ConfusionName(*r.request)].push_back(&r);
      }
    }
  }
  nlohmann::json m = Figures(all);
  nlohmann::json cases = nlohmann::json::object();
  for (const auto& [key, rs] : by_case) cases[key] = Figures(rs);
  m["by_case"] = cases;
  // A wrong region takes the nearest object of the kind, or any other (h2r study --confusion):
  // apart, since "the one next to it" is only right for the nearest.
  nlohmann::json confusions = nlohmann::json::object();
  for (const auto& [key, rs] : by_confusion) confusions[key] = Figures(rs);
  m["wrong_region_by_confusion"] = confusions;
  m["not_run"] = unrun;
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

namespace {

// One side of a compared episode.
nlohmann::json Side(const EpisodeRecord& r) {
  nlohmann::json j;
  j["encoding_status"] = r.encoding ? nlohmann::json(Name(r.encoding->status)) : nlohmann::json();
  j["attention_peak_cell"] = r.attention ? nlohmann::json(r.attention->peak_cell) : nlohmann::json();
  const auto transferred = AttentionTransferred(r);
  j["attention_transferred"] = transferred ? nlohmann::json(*transferred) : nlohmann::json();
  j["correction"] = r.correction ? nlohmann::json(r.correction->status == Status::kOk
                                                      ? Describe(r.correction->choice)
                                                      : "hold: " + r.correction->reason)
                                 : nlohmann::json();
  j["correction_kind"] = r.correction && r.correction->status == Status::kOk
                            ? nlohmann::json(Name(r.correction->choice.kind))
                            : nlohmann::json();
  const auto as_expected = CorrectionAsExpected(r);
  j["correction_as_expected"] = as_expected ? nlohmann::json(*as_expected) : nlohmann::json();
  j["correction_probability"] = r.correction ? nlohmann::json(r.correction->probability)
                                             : nlohmann::json();
  j["outcome"] = r.outcome ? nlohmann::json(r.outcome->success ? "success" : r.outcome->reason)
                           : nlohmann::json();
  std::vector<std::string> served;
  if (r.correction) served = r.correction->served_by;
  if (served.empty() && r.outcome) served = r.outcome->served_by;
  j["served_by"] = served;
  return j;
}

std::string Cell(const nlohmann::json& v) {
  if (v.is_null()) return "–";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3f", v.get<double>());
    return buf;
  }
  return v.dump();
}

nlohmann::json SideSummary(const std::vector<EpisodeRecord>& records, const std::string& name) {
  std::set<std::string> versions;
  for (const EpisodeRecord& r : records) {
    const nlohmann::json side = Side(r);
    for (const auto& s : side["served_by"]) versions.insert(s.get<std::string>());
  }
  return {{"path", name}, {"versions", versions}, {"metrics", Metrics(records)}};
}

}  // namespace

nlohmann::json Compare(const std::vector<EpisodeRecord>& a, const std::vector<EpisodeRecord>& b,
                       const std::string& a_name, const std::string& b_name) {
  std::map<std::string, const EpisodeRecord*> by_a, by_b;
  auto id = [](const EpisodeRecord& r) { return r.request ? r.request->episode_id : std::string(); };
  for (const EpisodeRecord& r : a) by_a[id(r)] = &r;
  for (const EpisodeRecord& r : b) by_b[id(r)] = &r;
  std::set<std::string> ids;
  for (const auto& [k, r] : by_a) ids.insert(k);
  for (const auto& [k, r] : by_b) ids.insert(k);
  nlohmann::json episodes = nlohmann::json::array();
  size_t both = 0, only_a = 0, only_b = 0, differing = 0;
  for (const std::string& k : ids) {
    const EpisodeRecord* ra = by_a.contains(k) ? by_a[k] : nullptr;
    const EpisodeRecord* rb = by_b.contains(k) ? by_b[k] : nullptr;
    const EpisodeRecord& any = ra ? *ra : *rb;
    nlohmann::json e = {{"episode_id", k}};
    if (any.request) {
      e["case"] = std::string(Name(any.request->scenario)) + "/" +
                  std::string(Name(any.request->mistake));
    }
    e["reminder"] = any.reminder ? nlohmann::json(any.reminder->text) : nlohmann::json();
    e["a"] = ra ? Side(*ra) : nlohmann::json();
    e["b"] = rb ? Side(*rb) : nlohmann::json();
    bool differs = false;
    if (ra && rb) {
      ++both;
      const nlohmann::json &sa = e["a"], &sb = e["b"];
      differs = sa["attention_peak_cell"] != sb["attention_peak_cell"] ||
                sa["correction"] != sb["correction"] ||
                (!sa["outcome"].is_null() && !sb["outcome"].is_null() &&
                 sa["outcome"] != sb["outcome"]);
      differing += differs;
    } else {
      only_a += ra != nullptr;
      only_b += rb != nullptr;
    }
    e["differs"] = differs;
    episodes.push_back(std::move(e));
  }
  return {{"a", SideSummary(a, a_name)},
          {"b", SideSummary(b, b_name)},
          {"episodes", episodes},
          {"summary",
           {{"episodes_in_both", both}, {"only_a", only_a}, {"only_b", only_b},
            {"differing", differing}}}};
}

std::string CompareMarkdown(const nlohmann::json& c) {
  std::ostringstream md;
  for (const char* side : {"a", "b"}) {
    md << (side[0] == 'a' ? "A" : "B") << ": " << c[side]["path"].get<std::string>() << "  ("
       << c[side]["versions"].size() << " versions: ";
    bool first = true;
    for (const auto& v : c[side]["versions"]) {
      md << (first ? "" : ", ") << v.get<std::string>();
      first = false;
    }
    md << ")\n";
  }
  md << "\n| episode | case | A peak | A on focus | A correction | A ok | A outcome | B peak | "
        "B on focus | B correction | B ok | B outcome | differs |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& e : c["episodes"]) {
    md << "| " << e["episode_id"].get<std::string>() << " | " << Cell(e.value("case", nlohmann::json()));
    for (const char* side : {"a", "b"}) {
      const auto& s = e[side];
      if (s.is_null()) {
        md << " | (absent) | | | | ";
        continue;
      }
      md << " | " << Cell(s["attention_peak_cell"]) << " | " << Cell(s["attention_transferred"])
         << " | " << Cell(s["correction"]) << " | " << Cell(s["correction_as_expected"]) << " | "
         << Cell(s["outcome"]);
    }
    md << " | " << (e["differs"].get<bool>() ? "**yes**" : "") << " |\n";
  }
  const auto& ma = c["a"]["metrics"];
  const auto& mb = c["b"]["metrics"];
  md << "\n| metric | A | B |\n|---|---|---|\n";
  // A side without outcomes (an offline replay) has no success rate, not a zero one.
  auto has_outcomes = [&](const char* side) {
    for (const auto& e : c["episodes"]) {
      if (!e[side].is_null() && !e[side]["outcome"].is_null()) return true;
    }
    return false;
  };
  for (const char* key : {"episodes", "attention_transfer_accuracy", "correction_accuracy",
                          "mean_top_solution_probability", "success_rate"}) {
    const bool outcome_only = std::string(key) == "success_rate";
    md << "| " << key << " | "
       << (outcome_only && !has_outcomes("a") ? "– (no outcomes)" : Cell(ma[key])) << " | "
       << (outcome_only && !has_outcomes("b") ? "– (no outcomes)" : Cell(mb[key])) << " |\n";
  }
  const auto& s = c["summary"];
  md << "\n" << s["episodes_in_both"] << " episodes in both, " << s["differing"]
     << " differ (peak cell, correction or outcome); only in A: " << s["only_a"]
     << ", only in B: " << s["only_b"] << ".\n";
  md << "success_rate needs outcomes: an offline replay of the correction path has none (the "
        "arm never moved), so compare it only between two live studies.\n";
  return md.str();
}

int RunCompare(const std::string& a, const std::string& b, bool json) {
  std::vector<EpisodeRecord> ra, rb;
  std::string error;
  if (!LoadRecords({a}, &ra, &error) || !LoadRecords({b}, &rb, &error)) {
    std::cerr << "h2r score: " << error << "\n";
    return bus::kExitUsage;
  }
  if (ra.empty() || rb.empty()) {
    std::cerr << "h2r score: no episodes in " << (ra.empty() ? a : b) << "\n";
    return bus::kExitUsage;
  }
  const nlohmann::json c = Compare(ra, rb, a, b);
  if (json) {
    std::cout << c.dump(2) << "\n";
  } else {
    std::cout << CompareMarkdown(c);
  }
  return bus::kExitOk;
}

}  // namespace h2r::front
