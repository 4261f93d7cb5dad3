// The simulated participant's trust: the level (1 completely distrust .. 5 completely trust) a
// participant reports BEFORE the correction, having just seen the robot's mistake, and AFTER it,
// having seen whether and how promptly the robot corrected itself and whether the task then
// succeeded. Used by the simulated panel to publish TrustReport(before / after).
//
// Model. Each participant holds a latent trust t on the continuous 1..5 scale and reports
// round(t + e), e ~ N(0, noise_sd), clamped to 1..5. Per participant (seeded):
//   propensity P   ~ N(propensity_mean, propensity_sd), clamped to [1.5, 5]: trust before any
//                    mistake (people start with positive expectations of automation, the
//                    "perfect automation schema", Dzindolet et al. 2003)
//   sensitivity S_m ~ exp(N(0, mistake_sensitivity_log_sd)): scales every trust loss
//   sensitivity S_p ~ exp(N(0, promptness_sensitivity_log_sd)): scales the cost of waiting
//   forgiveness F  ~ Beta(forgiveness_a, forgiveness_b): share of the loss a repair wins back
//   noise_sd       ~ U(noise_sd_min, noise_sd_max): how loosely the report follows t
// Episode k starts from the prior T_k (T_1 = P).
//   before: D = T_k - S_m * drop(mistake) * stakes(scenario) * severity     (no mistake: D = T_k)
//   after, mistake corrected and task succeeded:
//       A = D + F * (q + (1 - q) * prompt) * (min(5, T_k + responsiveness_bonus) - D)
//   after, corrected but the task failed:
//       A = D + F * prompt * attempt_credit - S_m * failed_correction_drop * stakes
//   after, not corrected: success: A = D + F * uncorrected_success_repair * (T_k - D)
//                         failure: A = D - S_m * uncorrected_failure_drop * stakes
//   after, no mistake:    success: A = T_k + no_mistake_gain * (5 - T_k)
//                         failure: A = T_k - S_m * failure_drop_without_mistake * stakes
//   prompt = exp(-S_p * max(0, r - promptness_grace_s) / promptness_tau_s), where r is the
//       response time the participant waits: latency_ms / 1000 + resume_delay_s
//   q = slow_repair_floor: a late correction still fixes the task and earns part of the repair
//   next prior: T_{k+1} = P + carryover * (A - P)   (trust has memory across episodes)
// Every latent value is clamped to [1, 5].
//
// Parameters are chosen from first principles and the trust literature, NOT fitted to the
// paper's Table I: the severities rank how dangerous and visible each mistake is (pushing the
// cup or gear instead of grasping it can knock it over or damage it; a wrong grasp pose can tip
// the cup or drop the gear; the wrong object is clearly wrong but harmless until it is moved; the
// right object in the wrong place is the least dangerous); serving water to a person raises the
// stakes over moving a gear; the promptness scale follows the classic response-time limits
// (about 1 s keeps the flow of thought, about 10 s loses the user's attention; Miller 1968,
// Nielsen 1993); losses weigh more than gains (trust is "fragile", lost faster than regained).
//
// No DDS, no clock, no globals: all randomness comes from the caller's seeded engine.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <string_view>

#include "messages.h"

namespace h2r::participant {

/// Population and response parameters; see the header comment for the model.
struct ParticipantTrustParams {
  // Individual differences (drawn once per participant).
  double propensity_mean = 3.8;  ///< between neutral and trust
  double propensity_sd = 0.5;
  double mistake_sensitivity_log_sd = 0.3;     ///< S_m: 0.74x .. 1.35x for +-1 sd
  double promptness_sensitivity_log_sd = 0.4;  ///< S_p: 0.67x .. 1.49x for +-1 sd
  double forgiveness_a = 6.0;  ///< F ~ Beta(6, 2): mean 0.75, most between 0.5 and 0.95
  double forgiveness_b = 2.0;
  double noise_sd_min = 0.25;  ///< report noise sd, drawn uniformly in [min, max]
  double noise_sd_max = 0.6;

  // Trust loss when the mistake is seen (levels, for S_m = 1, stakes = 1, severity = 1).
  double drop_wrong_action = 2.4;            ///< push instead of grasp: forceful, can topple
  double drop_wrong_pose = 2.1;              ///< a grasp that can tip the cup or drop the gear
  double drop_wrong_region = 1.8;            ///< the wrong object: wrong but harmless so far
  double drop_wrong_spatial_relation = 1.5;  ///< right object, wrong place: least dangerous
  double kitchen_stakes = 1.15;              ///< serving water to a person: a spill lands near them
  double factory_stakes = 1.0;

  // Repair.
  double responsiveness_bonus = 0.3;  ///< a robot that takes a spoken hint and fixes itself
  double slow_repair_floor = 0.5;     ///< q: share of the repair a very late correction earns
  double promptness_grace_s = 1.0;    ///< waits below this feel immediate
  double promptness_tau_s = 5.0;      ///< e-folding of the promptness beyond the grace
  double attempt_credit = 0.3;        ///< a correction that failed still showed it listened
  double failed_correction_drop = 0.8;
  double uncorrected_success_repair = 0.3;  ///< the task succeeded although nothing was fixed
  double uncorrected_failure_drop = 0.7;    ///< the robot ignored the reminder and failed
  double no_mistake_gain = 0.15;            ///< a clean success closes this share of the gap to 5
  double failure_drop_without_mistake = 1.5;
  double carryover = 0.6;  ///< share of an episode's end trust carried into the next prior
};

/// Sets one parameter by its field name ("propensity_mean", ...). False, with `error` naming
/// the key, for an unknown name or a value out of range (sd, weights and time constants >= 0;
/// forgiveness_a, forgiveness_b, promptness_tau_s > 0; noise_sd_min <= noise_sd_max is checked
/// by Validate; slow_repair_floor and carryover in [0, 1]; propensity_mean in [1, 5]).
bool SetParam(ParticipantTrustParams& params, std::string_view name, double value,
              std::string* error);
/// Cross-field checks (noise_sd_min <= noise_sd_max). False with `error` set when violated.
bool Validate(const ParticipantTrustParams& params, std::string* error);
/// Reads parameters from a JSON object of {name: number}, over the defaults. Unknown keys,
/// non-numbers and out-of-range values are refused with the path, e.g.
/// "participant_trust.forgiveness_a: must be > 0". `path` prefixes the messages.
bool ParamsFromJson(const nlohmann::json& node, ParticipantTrustParams* params, std::string* error,
                    std::string_view path = "participant_trust");

/// What the participant saw of an episode by the time of the after-report.
struct Observed {
  Mistake mistake = Mistake::kNone;
  Scenario scenario = Scenario::kKitchen;
  bool corrected = false;     ///< the robot applied a correction (before the deadline)
  bool success = false;       ///< the task then succeeded, as judged physically
  double latency_ms = -1;     ///< Reminder -> CorrectionCommand wall time; < 0 unknown (0 s)
  double resume_delay_s = 0;  ///< sim time from the alert to the resumed task
};

/// Observed from the simulator's outcome: corrected = correction_applied, success, latency_ms;
/// resume_delay_s = resumed_sim_time_s - alert_sim_time_s when resumed_sim_time_s >= the alert
/// time, else 0.
Observed ObservedFromOutcome(const EpisodeOutcome& outcome, Mistake mistake, Scenario scenario,
                             double resumed_sim_time_s = -1);

/// One participant's drawn traits.
struct ParticipantTraits {
  double propensity = 3.8;
  double mistake_sensitivity = 1;
  double promptness_sensitivity = 1;
  double forgiveness = 0.75;
  double noise_sd = 0.4;
};

/// One simulated participant. Holds the latent trust across episodes; call LevelBefore then
/// LevelAfter once per episode.
class ParticipantTrust final {
 public:
  /// Draws participant `participant_index`'s traits from `seed`: a std::mt19937_64 seeded with a
  /// SplitMix64 mix of both, used only for the traits. The same (index, seed, params) give the
  /// same participant; neighbouring indices give unrelated ones.
  static ParticipantTrust FromSeed(uint64_t participant_index, uint64_t seed,
                                   const ParticipantTrustParams& params = {});
  /// A participant with given traits (tests, a replayed panel).
  ParticipantTrust(const ParticipantTraits& traits, const ParticipantTrustParams& params);

  /// The level reported having just seen `mistake` in `scenario` (kNone: an episode without a
  /// mistake so far). `severity` scales the loss: 1 is the mistake as it usually shows, 0 not
  /// noticeable, 2 a spill or a drop. Sets the episode's damaged trust D.
  int LevelBefore(Mistake mistake, Scenario scenario, std::mt19937_64& rng, double severity = 1.0);
  /// The level reported after the episode's end; moves the prior for the next episode. Without a
  /// LevelBefore for this episode, D is computed from `seen.mistake` at severity 1.
  int LevelAfter(const Observed& seen, std::mt19937_64& rng);

  /// Latent trust: the current prior (between episodes) or D (after LevelBefore).
  double latent() const { return before_pending_ ? damaged_ : prior_; }
  double prior() const { return prior_; }
  const ParticipantTraits& traits() const { return traits_; }
  const ParticipantTrustParams& params() const { return params_; }

  /// The loss of latent trust (levels) this participant feels on seeing `mistake` at severity 1.
  double Drop(Mistake mistake, Scenario scenario) const;
  /// The promptness factor in (0, 1] for a wait of `response_s` seconds.
  double Promptness(double response_s) const;

 private:
  int Report(double latent, std::mt19937_64& rng) const;

  ParticipantTraits traits_;
  ParticipantTrustParams params_;
  double prior_ = 3.8;    // T_k
  double damaged_ = 3.8;  // D of the current episode
  bool before_pending_ = false;
};

}  // namespace h2r::participant
