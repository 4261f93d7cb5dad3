// The trust tracker's pure core: per-participant online trust estimates from TrustReports (and
// episode outcomes), and the store of every report for the study's analysis.
//
// Ports (wired by the process's main.cpp):
//   reads  TrustReport     -> TrustTracker::OnReport
//   reads  EpisodeOutcome  -> TrustTracker::OnOutcome
//   writes TrustEstimate   <- what either returns
//
// Model: Beta-distributed trust, after Guo & Yang 2021 ("Modeling and predicting trust dynamics
// in human-robot teaming: a Bayesian inference approach", IJSR). Trust t in [0, 1] is
// Beta(alpha, beta). Guo & Yang grow alpha by w_s * p and beta by w_f * (1 - p) for each robot
// performance p; here, in addition, each self-report is taken as direct evidence: a report at
// level l (1..5) is a success fraction s = (l - 1) / 4 worth `report_weight` pseudo-observations.
// Before each update the evidence decays towards the prior with a forgetting factor lambda:
//   alpha <- alpha0 + lambda (alpha - alpha0) + w s,   beta <- beta0 + lambda (beta - beta0)
//   + w (1 - s),
// so the estimate follows the recent reports (about 1 / (1 - lambda) of them) rather than the
// whole history. Mean = alpha / (alpha + beta); variance = alpha beta / ((alpha + beta)^2
// (alpha + beta + 1)).
//
// No DDS, no clock: stamps come from the messages.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "messages.h"
#include "analysis/trust_stats.h"

namespace h2r::trust {

/// Tracker parameters; the defaults are the documented choices below.
struct TrackerConfig {
  /// Prior Beta(alpha0, beta0): 1, 1 is uniform (no opinion before the first report).
  double prior_alpha = 1.0;
  double prior_beta = 1.0;
  /// Pseudo-observations per self-report. 2: one report moves a fresh participant's mean from
  /// 0.5 to 0.75 (level 5) or 0.25 (level 1).
  double report_weight = 2.0;
  /// Pseudo-observations per episode outcome (Guo & Yang's w_s, w_f): a success adds
  /// `success_weight` to alpha, a failure `failure_weight` to beta. A failure weighs twice a
  /// success: trust is lost faster than it is gained. 0 disables outcome updates.
  double success_weight = 0.5;
  double failure_weight = 1.0;
  /// Forgetting factor lambda in (0, 1]: 1 keeps all evidence; 0.8 remembers about 5 updates.
  double forgetting = 0.8;
};

/// Reads a TrackerConfig from a JSON object {prior_alpha, prior_beta, report_weight,
/// success_weight, failure_weight, forgetting} over `config`'s values. Unknown keys, non-numbers
/// and out-of-range values (priors > 0, weights >= 0, forgetting in (0, 1]) are refused with the
/// key path, e.g. "trust_tracker.forgetting: must be in (0, 1], got 1.5"; `config` is then left
/// unchanged. A null node keeps the defaults.
bool TrackerConfigFromJson(const nlohmann::json& node, TrackerConfig* config, std::string* error,
                           std::string_view path = "trust_tracker");

/// One participant's state.
struct ParticipantTrustState {
  double alpha = 1, beta = 1;
  uint32_t reports = 0;
  int32_t last_level = 0;  ///< 0 before the first report
};

/// Everything the tracker refused or could not place, so nothing is lost silently.
struct TrackerCounters {
  uint64_t accepted_reports = 0;
  uint64_t rejected_reports = 0;   ///< bad level, empty participant or episode id
  uint64_t duplicate_reports = 0;  ///< same episode, participant and phase seen before
  uint64_t outcomes_applied = 0;
  uint64_t unmatched_outcomes = 0;  ///< an outcome for an episode without any report yet
  uint64_t duplicate_outcomes = 0;
};

/// Mean and variance of Beta(alpha, beta).
double BetaMean(double alpha, double beta);
double BetaVariance(double alpha, double beta);
/// The success fraction of a level: (level - 1) / 4; level must be 1..5.
double LevelToFraction(int level);

/// The tracker. Deterministic: the same messages in the same order give the same estimates.
class TrustTracker final {
 public:
  explicit TrustTracker(TrackerConfig config = {});

  /// Takes one report: validates it (level 1..5, participant and episode id not empty, not a
  /// duplicate of an earlier (episode, participant, phase)), updates the participant's Beta and
  /// returns the new estimate, stamped with the report's episode and sim time. A refused report
  /// changes nothing and comes back as an error saying why.
  Result<TrustEstimate> OnReport(const TrustReport& report);

  /// Takes an episode outcome: the participant is the one whose reports carried that episode id.
  /// Applies the success / failure weight and returns the new estimate; nullopt (and counted)
  /// when no report of that episode has been seen, the episode's outcome was already applied, or
  /// both outcome weights are 0.
  std::optional<TrustEstimate> OnOutcome(const EpisodeOutcome& outcome);

  /// The participant's current state; nullopt for an unknown participant.
  std::optional<ParticipantTrustState> State(const std::string& participant) const;
  /// Every accepted report, in arrival order, as rows for Analyze() / WriteTrustCsv().
  std::vector<TrustRow> Reports() const;
  /// Every accepted report message, in arrival order.
  const std::vector<TrustReport>& RawReports() const { return reports_; }
  const TrackerCounters& counters() const { return counters_; }
  const TrackerConfig& config() const { return config_; }

 private:
  // Decays the evidence towards the prior, then adds (a, b) pseudo-observations.
  void Update(ParticipantTrustState& s, double add_alpha, double add_beta) const;
  TrustEstimate MakeEstimate(const std::string& episode_id, int64_t sim_time_ns,
                             const std::string& participant, const ParticipantTrustState& s) const;

  TrackerConfig config_;
  std::map<std::string, ParticipantTrustState> participants_;
  std::map<std::string, std::string> episode_participant_;    // episode id -> participant
  std::map<std::string, bool> outcome_applied_;               // episode id -> applied
  std::set<std::tuple<std::string, std::string, int>> seen_;  // (episode, participant, phase)
  std::vector<TrustReport> reports_;
  TrackerCounters counters_;
};

}  // namespace h2r::trust
