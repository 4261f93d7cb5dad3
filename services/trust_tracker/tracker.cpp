#include "tracker.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace h2r::trust {

double BetaMean(double alpha, double beta) { return alpha / (alpha + beta); }

double BetaVariance(double alpha, double beta) {
  const double s = alpha + beta;
  return alpha * beta / (s * s * (s + 1.0));
}

double LevelToFraction(int level) {
  return static_cast<double>(std::clamp(level, kMinLevel, kMaxLevel) - kMinLevel) /
         (kMaxLevel - kMinLevel);
}

bool TrackerConfigFromJson(const nlohmann::json& node, TrackerConfig* config, std::string* error,
                           std::string_view path) {
  auto fail = [&](const std::string& msg) {
    if (error) *error = std::string(path) + msg;
    return false;
  };
  if (node.is_null()) return true;
  if (!node.is_object()) return fail(": must be an object of {name: number}");
  TrackerConfig c = *config;
  for (const auto& [key, value] : node.items()) {
    if (!value.is_number()) return fail("." + key + ": must be a number");
    const double v = value.get<double>();
    const std::string got = ", got " + value.dump();
    if (!std::isfinite(v)) return fail("." + key + ": must be finite");
    if (key == "prior_alpha" || key == "prior_beta") {
      if (!(v > 0)) return fail("." + key + ": must be > 0" + got);
      (key == "prior_alpha" ? c.prior_alpha : c.prior_beta) = v;
    } else if (key == "report_weight" || key == "success_weight" || key == "failure_weight") {
      if (!(v >= 0)) return fail("." + key + ": must be >= 0" + got);
      (key == "report_weight"    ? c.report_weight
       : key == "success_weight" ? c.success_weight
                                 : c.failure_weight) = v;
    } else if (key == "forgetting") {
      if (!(v > 0 && v <= 1)) return fail("." + key + ": must be in (0, 1]" + got);
      c.forgetting = v;
    } else {
      return fail("." + key + ": unknown parameter");
    }
  }
  *config = c;
  return true;
}

TrustTracker::TrustTracker(TrackerConfig config) : config_(config) {
  // Keep the parameters in their meaningful ranges rather than fail later with NaNs.
  config_.prior_alpha = std::max(config_.prior_alpha, 1e-6);
  config_.prior_beta = std::max(config_.prior_beta, 1e-6);
  config_.report_weight = std::max(config_.report_weight, 0.0);
  config_.success_weight = std::max(config_.success_weight, 0.0);
  config_.failure_weight = std::max(config_.failure_weight, 0.0);
  config_.forgetting = std::clamp(config_.forgetting, 0.0, 1.0);
}

void TrustTracker::Update(ParticipantTrustState& s, double add_alpha, double add_beta) const {
  const double lambda = config_.forgetting;
  s.alpha = config_.prior_alpha + lambda * (s.alpha - config_.prior_alpha) + add_alpha;
  s.beta = config_.prior_beta + lambda * (s.beta - config_.prior_beta) + add_beta;
}

TrustEstimate TrustTracker::MakeEstimate(const std::string& episode_id, int64_t sim_time_ns,
                                         const std::string& participant,
                                         const ParticipantTrustState& s) const {
  TrustEstimate e;
  e.episode_id = episode_id;
  e.sim_time_ns = sim_time_ns;
  e.participant = participant;
  e.alpha = s.alpha;
  e.beta = s.beta;
  e.mean = BetaMean(s.alpha, s.beta);
  e.variance = BetaVariance(s.alpha, s.beta);
  e.reports = s.reports;
  e.last_level = s.last_level;
  return e;
}

Result<TrustEstimate> TrustTracker::OnReport(const TrustReport& report) {
  using R = Result<TrustEstimate>;
  // Validate.
  auto refuse = [&](const std::string& why) {
    ++counters_.rejected_reports;
    return R::Error("trust report of episode '" + report.episode_id + "': " + why);
  };
  if (report.level < kMinLevel || report.level > kMaxLevel) {
    return refuse("level " + std::to_string(report.level) + " is not 1..5");
  }
  if (report.participant.empty()) return refuse("empty participant");
  if (report.episode_id.empty()) return refuse("empty episode id");
  if (seen_.count({report.episode_id, report.participant, static_cast<int>(report.phase)})) {
    ++counters_.duplicate_reports;
    return R::Error("trust report of episode '" + report.episode_id + "': a '" +
                    std::string(h2r::Name(report.phase)) + "' report of participant '" +
                    report.participant + "' was already received");
  }
  // Update the participant's Beta with the report as evidence.
  ParticipantTrustState& s =
      participants_
          .try_emplace(report.participant,
                       ParticipantTrustState{config_.prior_alpha, config_.prior_beta, 0, 0})
          .first->second;
  const double frac = LevelToFraction(report.level);
  Update(s, config_.report_weight * frac, config_.report_weight * (1.0 - frac));
  ++s.reports;
  s.last_level = report.level;
  // Remember it for the analysis and for matching outcomes.
  episode_participant_.try_emplace(report.episode_id, report.participant);
  seen_.insert({report.episode_id, report.participant, static_cast<int>(report.phase)});
  reports_.push_back(report);
  ++counters_.accepted_reports;
  return MakeEstimate(report.episode_id, report.sim_time_ns, report.participant, s);
}

std::optional<TrustEstimate> TrustTracker::OnOutcome(const EpisodeOutcome& outcome) {
  const auto who = episode_participant_.find(outcome.episode_id);
  if (who == episode_participant_.end()) {
    ++counters_.unmatched_outcomes;
    return std::nullopt;
  }
  if (outcome_applied_[outcome.episode_id]) {
    ++counters_.duplicate_outcomes;
    return std::nullopt;
  }
  if (config_.success_weight == 0 && config_.failure_weight == 0) return std::nullopt;
  outcome_applied_[outcome.episode_id] = true;
  // Guo & Yang: performance p = 1 for a success, 0 for a failure.
  ParticipantTrustState& s = participants_.at(who->second);
  if (outcome.success) {
    Update(s, config_.success_weight, 0.0);
  } else {
    Update(s, 0.0, config_.failure_weight);
  }
  ++counters_.outcomes_applied;
  return MakeEstimate(outcome.episode_id, outcome.sim_time_ns, who->second, s);
}

std::optional<ParticipantTrustState> TrustTracker::State(const std::string& participant) const {
  const auto it = participants_.find(participant);
  if (it == participants_.end()) return std::nullopt;
  return it->second;
}

std::vector<TrustRow> TrustTracker::Reports() const {
  std::vector<TrustRow> rows;
  rows.reserve(reports_.size());
  for (const TrustReport& r : reports_) {
    TrustRow row;
    row.participant = r.participant;
    row.scenario = std::string(h2r::Name(r.scenario));
    row.case_number = r.case_number;
    row.phase = r.phase == TrustPhase::kBefore ? ReportPhase::kBefore : ReportPhase::kAfter;
    row.level = r.level;
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace h2r::trust
