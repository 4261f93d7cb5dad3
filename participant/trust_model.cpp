#include "participant/trust_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace h2r::participant {
namespace {

constexpr double kMin = 1.0, kMax = 5.0;

double Clamp15(double v) { return std::clamp(v, kMin, kMax); }

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Field table: name, member, lower bound, whether the bound is strict, upper bound.
struct Field {
  std::string_view name;
  double ParticipantTrustParams::*member;
  double lo;
  bool strict_lo;
  double hi;
};

constexpr double kInf = std::numeric_limits<double>::infinity();

const Field kFields[] = {
    {"propensity_mean", &ParticipantTrustParams::propensity_mean, 1, false, 5},
    {"propensity_sd", &ParticipantTrustParams::propensity_sd, 0, false, kInf},
    {"mistake_sensitivity_log_sd", &ParticipantTrustParams::mistake_sensitivity_log_sd, 0, false,
     kInf},
    {"promptness_sensitivity_log_sd", &ParticipantTrustParams::promptness_sensitivity_log_sd, 0,
     false, kInf},
    {"forgiveness_a", &ParticipantTrustParams::forgiveness_a, 0, true, kInf},
    {"forgiveness_b", &ParticipantTrustParams::forgiveness_b, 0, true, kInf},
    {"noise_sd_min", &ParticipantTrustParams::noise_sd_min, 0, false, kInf},
    {"noise_sd_max", &ParticipantTrustParams::noise_sd_max, 0, false, kInf},
    {"drop_wrong_action", &ParticipantTrustParams::drop_wrong_action, 0, false, kInf},
    {"drop_wrong_pose", &ParticipantTrustParams::drop_wrong_pose, 0, false, kInf},
    {"drop_wrong_region", &ParticipantTrustParams::drop_wrong_region, 0, false, kInf},
    {"drop_wrong_spatial_relation", &ParticipantTrustParams::drop_wrong_spatial_relation, 0, false,
     kInf},
    {"kitchen_stakes", &ParticipantTrustParams::kitchen_stakes, 0, false, kInf},
    {"factory_stakes", &ParticipantTrustParams::factory_stakes, 0, false, kInf},
    {"responsiveness_bonus", &ParticipantTrustParams::responsiveness_bonus, 0, false, kInf},
    {"slow_repair_floor", &ParticipantTrustParams::slow_repair_floor, 0, false, 1},
    {"promptness_grace_s", &ParticipantTrustParams::promptness_grace_s, 0, false, kInf},
    {"promptness_tau_s", &ParticipantTrustParams::promptness_tau_s, 0, true, kInf},
    {"attempt_credit", &ParticipantTrustParams::attempt_credit, 0, false, kInf},
    {"failed_correction_drop", &ParticipantTrustParams::failed_correction_drop, 0, false, kInf},
    {"uncorrected_success_repair", &ParticipantTrustParams::uncorrected_success_repair, 0, false,
     1},
    {"uncorrected_failure_drop", &ParticipantTrustParams::uncorrected_failure_drop, 0, false, kInf},
    {"no_mistake_gain", &ParticipantTrustParams::no_mistake_gain, 0, false, 1},
    {"failure_drop_without_mistake", &ParticipantTrustParams::failure_drop_without_mistake, 0,
     false, kInf},
    {"carryover", &ParticipantTrustParams::carryover, 0, false, 1},
};

std::string Num(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

}  // namespace

bool SetParam(ParticipantTrustParams& params, std::string_view name, double value,
              std::string* error) {
  auto fail = [&](const std::string& msg) {
    if (error) *error = std::string(name) + ": " + msg;
    return false;
  };
  for (const Field& f : kFields) {
    if (f.name != name) continue;
    if (!std::isfinite(value)) return fail("must be a finite number");
    if (f.strict_lo ? !(value > f.lo) : !(value >= f.lo)) {
      return fail(std::string("must be ") + (f.strict_lo ? "> " : ">= ") + Num(f.lo) + ", got " +
                  Num(value));
    }
    if (value > f.hi) return fail("must be <= " + Num(f.hi) + ", got " + Num(value));
    params.*(f.member) = value;
    return true;
  }
  return fail("unknown parameter");
}

bool Validate(const ParticipantTrustParams& params, std::string* error) {
  for (const Field& f : kFields) {
    ParticipantTrustParams copy = params;
    if (!SetParam(copy, f.name, params.*(f.member), error)) return false;
  }
  if (params.noise_sd_min > params.noise_sd_max) {
    if (error) *error = "noise_sd_min: must be <= noise_sd_max";
    return false;
  }
  return true;
}

bool ParamsFromJson(const nlohmann::json& node, ParticipantTrustParams* params, std::string* error,
                    std::string_view path) {
  auto fail = [&](const std::string& msg) {
    if (error) *error = std::string(path) + msg;
    return false;
  };
  if (node.is_null()) return true;  // absent section: the defaults
  if (!node.is_object()) return fail(": must be an object of {name: number}");
  ParticipantTrustParams p = *params;
  for (const auto& [key, value] : node.items()) {
    if (!value.is_number()) return fail("." + key + ": must be a number");
    std::string why;
    if (!SetParam(p, key, value.get<double>(), &why)) return fail("." + why);
  }
  std::string why;
  if (!Validate(p, &why)) return fail("." + why);
  *params = p;
  return true;
}

Observed ObservedFromOutcome(const EpisodeOutcome& outcome, Mistake mistake, Scenario scenario,
                             double resumed_sim_time_s) {
  Observed o;
  o.mistake = mistake;
  o.scenario = scenario;
  o.corrected = outcome.correction_applied;
  o.success = outcome.success;
  o.latency_ms = outcome.latency_ms;
  o.resume_delay_s = resumed_sim_time_s >= outcome.alert_sim_time_s
                         ? resumed_sim_time_s - outcome.alert_sim_time_s
                         : 0.0;
  return o;
}

ParticipantTrust ParticipantTrust::FromSeed(uint64_t participant_index, uint64_t seed,
                                            const ParticipantTrustParams& params) {
  std::mt19937_64 rng(SplitMix64(seed ^ SplitMix64(participant_index + 0x7472757374ull)));
  std::normal_distribution<double> unit(0.0, 1.0);
  // Draw the traits in a fixed order.
  ParticipantTraits t;
  t.propensity = std::clamp(params.propensity_mean + params.propensity_sd * unit(rng), 1.5, kMax);
  t.mistake_sensitivity = std::exp(params.mistake_sensitivity_log_sd * unit(rng));
  t.promptness_sensitivity = std::exp(params.promptness_sensitivity_log_sd * unit(rng));
  // Beta(a, b) from two gammas.
  std::gamma_distribution<double> ga(params.forgiveness_a, 1.0), gb(params.forgiveness_b, 1.0);
  const double x = ga(rng), y = gb(rng);
  t.forgiveness = x + y > 0 ? x / (x + y) : 0.5;
  std::uniform_real_distribution<double> noise(params.noise_sd_min,
                                               std::max(params.noise_sd_min, params.noise_sd_max));
  t.noise_sd = noise(rng);
  return ParticipantTrust(t, params);
}

ParticipantTrust::ParticipantTrust(const ParticipantTraits& traits,
                                   const ParticipantTrustParams& params)
    : traits_(traits), params_(params), prior_(Clamp15(traits.propensity)), damaged_(prior_) {}

double ParticipantTrust::Drop(Mistake mistake, Scenario scenario) const {
  double base = 0;
  switch (mistake) {
    case Mistake::kNone:
      base = 0;
      break;
    case Mistake::kWrongAction:
      base = params_.drop_wrong_action;
      break;
    case Mistake::kWrongRegion:
      base = params_.drop_wrong_region;
      break;
    case Mistake::kWrongPose:
      base = params_.drop_wrong_pose;
      break;
    case Mistake::kWrongSpatialRelation:
      base = params_.drop_wrong_spatial_relation;
      break;
  }
  const double stakes =
      scenario == Scenario::kKitchen ? params_.kitchen_stakes : params_.factory_stakes;
  return traits_.mistake_sensitivity * base * stakes;
}

double ParticipantTrust::Promptness(double response_s) const {
  const double wait = std::max(0.0, response_s - params_.promptness_grace_s);
  return std::exp(-traits_.promptness_sensitivity * wait / params_.promptness_tau_s);
}

int ParticipantTrust::Report(double latent, std::mt19937_64& rng) const {
  std::normal_distribution<double> noise(0.0, traits_.noise_sd);
  const double v = latent + (traits_.noise_sd > 0 ? noise(rng) : 0.0);
  return static_cast<int>(std::clamp<long>(std::lround(v), 1, 5));
}

int ParticipantTrust::LevelBefore(Mistake mistake, Scenario scenario, std::mt19937_64& rng,
                                  double severity) {
  damaged_ = Clamp15(prior_ - Drop(mistake, scenario) * std::max(0.0, severity));
  before_pending_ = true;
  return Report(damaged_, rng);
}

int ParticipantTrust::LevelAfter(const Observed& seen, std::mt19937_64& rng) {
  if (!before_pending_) damaged_ = Clamp15(prior_ - Drop(seen.mistake, seen.scenario));
  const double d = damaged_;
  const double t = prior_;
  const double f = traits_.forgiveness;
  const double s_m = traits_.mistake_sensitivity;
  const double stakes =
      seen.scenario == Scenario::kKitchen ? params_.kitchen_stakes : params_.factory_stakes;
  const double response_s =
      std::max(0.0, seen.latency_ms) / 1000.0 + std::max(0.0, seen.resume_delay_s);
  const double prompt = Promptness(response_s);
  double a;
  if (seen.mistake == Mistake::kNone) {
    // No mistake: a clean success builds trust, a failure costs it.
    a = seen.success ? t + params_.no_mistake_gain * (kMax - t)
                     : t - s_m * params_.failure_drop_without_mistake * stakes;
  } else if (seen.corrected && seen.success) {
    // Repaired: win back a share of the gap to the (slightly raised) prior; late costs.
    const double target = std::min(kMax, t + params_.responsiveness_bonus);
    const double q = params_.slow_repair_floor;
    a = d + f * (q + (1.0 - q) * prompt) * std::max(0.0, target - d);
  } else if (seen.corrected) {
    // It listened, but the task still failed.
    a = d + f * prompt * params_.attempt_credit - s_m * params_.failed_correction_drop * stakes;
  } else if (seen.success) {
    a = d + f * params_.uncorrected_success_repair * std::max(0.0, t - d);
  } else {
    a = d - s_m * params_.uncorrected_failure_drop * stakes;
  }
  a = Clamp15(a);
  // Memory across episodes: the next prior keeps part of this episode's end trust.
  prior_ = Clamp15(traits_.propensity + params_.carryover * (a - traits_.propensity));
  before_pending_ = false;
  return Report(a, rng);
}

}  // namespace h2r::participant
