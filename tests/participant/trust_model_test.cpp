// Tests of the simulated participants' trust: repair after a successful prompt correction,
// further loss when it fails, promptness, individual differences, determinism, parameters.
#include "participant/trust_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

namespace h2r::participant {
namespace {

constexpr Mistake kMistakes[] = {Mistake::kWrongAction, Mistake::kWrongRegion, Mistake::kWrongPose,
                                 Mistake::kWrongSpatialRelation};

struct Means {
  double before = 0, after = 0;
};

// Mean before / after levels over a panel of `n` fresh participants, one episode each.
Means Panel(Mistake mistake, Scenario scenario, bool corrected, bool success, double latency_ms,
            int n = 600, uint64_t seed = 7) {
  Means m;
  std::mt19937_64 rng(seed);
  for (int i = 0; i < n; ++i) {
    ParticipantTrust p = ParticipantTrust::FromSeed(static_cast<uint64_t>(i), seed);
    m.before += p.LevelBefore(mistake, scenario, rng);
    Observed o;
    o.mistake = mistake;
    o.scenario = scenario;
    o.corrected = corrected;
    o.success = success;
    o.latency_ms = latency_ms;
    m.after += p.LevelAfter(o, rng);
  }
  m.before /= n;
  m.after /= n;
  return m;
}

TEST(ParticipantTrustTest, SuccessfulPromptCorrectionRaisesTrustOnAverage) {
  for (Scenario s : {Scenario::kKitchen, Scenario::kFactory}) {
    for (Mistake mk : kMistakes) {
      const Means m = Panel(mk, s, /*corrected=*/true, /*success=*/true, 300);
      SCOPED_TRACE(std::string(Name(mk)) + " " + std::string(Name(s)));
      EXPECT_GT(m.after, m.before + 1.0);
      EXPECT_LT(m.before, 3.0);  // the mistake hurts
    }
  }
}

TEST(ParticipantTrustTest, FailedCorrectionLeavesTrustLower) {
  for (Mistake mk : kMistakes) {
    SCOPED_TRACE(Name(mk));
    const Means ok = Panel(mk, Scenario::kKitchen, true, true, 300);
    const Means failed = Panel(mk, Scenario::kKitchen, true, false, 300);
    const Means ignored = Panel(mk, Scenario::kKitchen, false, false, -1);
    EXPECT_LT(failed.after, ok.after - 1.0);
    EXPECT_LE(failed.after, failed.before);  // a failure after the reminder is another loss
    EXPECT_LT(ignored.after, ok.after - 1.0);
    // Same participants and seed: the before levels agree whatever happens afterwards.
    EXPECT_DOUBLE_EQ(ok.before, failed.before);
  }
}

TEST(ParticipantTrustTest, PromptCorrectionRepairsMoreThanASlowOne) {
  const Means prompt = Panel(Mistake::kWrongPose, Scenario::kFactory, true, true, 200);
  const Means slow = Panel(Mistake::kWrongPose, Scenario::kFactory, true, true, 20000);
  EXPECT_GT(prompt.after, slow.after + 0.2);
  // Still a repair, even when slow.
  EXPECT_GT(slow.after, slow.before);
  const ParticipantTrust p = ParticipantTrust::FromSeed(0, 1);
  EXPECT_DOUBLE_EQ(p.Promptness(0.5), 1.0);  // within the grace period
  EXPECT_LT(p.Promptness(10), p.Promptness(3));
}

TEST(ParticipantTrustTest, MistakesAreWorseThanNoneAndSeverityScales) {
  const Means none = Panel(Mistake::kNone, Scenario::kKitchen, false, true, -1);
  const Means action = Panel(Mistake::kWrongAction, Scenario::kKitchen, true, true, 300);
  EXPECT_GT(none.before, action.before + 1.5);
  EXPECT_GE(none.after, none.before);  // a clean success does not cost trust
  ParticipantTrust p = ParticipantTrust::FromSeed(3, 11);
  EXPECT_GT(p.Drop(Mistake::kWrongAction, Scenario::kKitchen),
            p.Drop(Mistake::kWrongSpatialRelation, Scenario::kKitchen));
  EXPECT_GT(p.Drop(Mistake::kWrongRegion, Scenario::kKitchen),
            p.Drop(Mistake::kWrongRegion, Scenario::kFactory));
  EXPECT_EQ(p.Drop(Mistake::kNone, Scenario::kKitchen), 0.0);
  std::mt19937_64 rng(1);
  const double prior = p.prior();
  p.LevelBefore(Mistake::kWrongRegion, Scenario::kFactory, rng, 2.0);
  EXPECT_NEAR(p.latent(),
              std::max(1.0, prior - 2.0 * p.Drop(Mistake::kWrongRegion, Scenario::kFactory)),
              1e-12);
}

TEST(ParticipantTrustTest, IndividualDifferencesExist) {
  std::vector<double> propensity, forgiveness, sensitivity, noise;
  std::set<int> before_levels;
  std::mt19937_64 rng(5);
  for (uint64_t i = 0; i < 300; ++i) {
    ParticipantTrust p = ParticipantTrust::FromSeed(i, 42);
    propensity.push_back(p.traits().propensity);
    forgiveness.push_back(p.traits().forgiveness);
    sensitivity.push_back(p.traits().mistake_sensitivity);
    noise.push_back(p.traits().noise_sd);
    before_levels.insert(p.LevelBefore(Mistake::kWrongRegion, Scenario::kFactory, rng));
    EXPECT_GE(p.traits().forgiveness, 0.0);
    EXPECT_LE(p.traits().forgiveness, 1.0);
    EXPECT_GT(p.traits().mistake_sensitivity, 0.0);
  }
  auto sd = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
  };
  const ParticipantTrustParams d;
  EXPECT_NEAR(sd(propensity), d.propensity_sd, 0.1);
  EXPECT_GT(sd(forgiveness), 0.05);
  EXPECT_GT(sd(sensitivity), 0.15);
  EXPECT_GT(sd(noise), 0.05);
  EXPECT_GE(before_levels.size(), 3u);  // the panel does not answer as one
}

TEST(ParticipantTrustTest, DeterministicBySeed) {
  auto run = [](uint64_t seed) {
    std::vector<int> levels;
    std::mt19937_64 rng(seed);
    for (uint64_t i = 0; i < 20; ++i) {
      ParticipantTrust p = ParticipantTrust::FromSeed(i, seed);
      for (Mistake mk : kMistakes) {
        levels.push_back(p.LevelBefore(mk, Scenario::kKitchen, rng));
        Observed o{mk, Scenario::kKitchen, true, (i % 3) != 0, 100.0 * static_cast<double>(i), 0};
        levels.push_back(p.LevelAfter(o, rng));
      }
    }
    return levels;
  };
  EXPECT_EQ(run(9), run(9));
  EXPECT_NE(run(9), run(10));
  const auto a = ParticipantTrust::FromSeed(4, 77), b = ParticipantTrust::FromSeed(4, 77);
  EXPECT_EQ(a.traits().propensity, b.traits().propensity);
  EXPECT_EQ(a.traits().forgiveness, b.traits().forgiveness);
  EXPECT_NE(ParticipantTrust::FromSeed(5, 77).traits().propensity, a.traits().propensity);
}

TEST(ParticipantTrustTest, LevelsStayOnTheScaleAndTrustCarriesOver) {
  // A participant who watches four failed corrections in a row ends lower than one who watches
  // four repairs; every level is on the scale.
  ParticipantTrustParams params;
  ParticipantTrust good = ParticipantTrust::FromSeed(1, 3, params);
  ParticipantTrust bad = ParticipantTrust::FromSeed(1, 3, params);
  std::mt19937_64 rng_good(8), rng_bad(8);
  for (Mistake mk : kMistakes) {
    for (auto* p : {&good, &bad}) {
      std::mt19937_64& rng = p == &good ? rng_good : rng_bad;
      const int before = p->LevelBefore(mk, Scenario::kKitchen, rng, 3.0);
      EXPECT_GE(before, 1);
      EXPECT_LE(before, 5);
      const int after = p->LevelAfter({mk, Scenario::kKitchen, true, p == &good, 50, 0}, rng);
      EXPECT_GE(after, 1);
      EXPECT_LE(after, 5);
    }
  }
  EXPECT_GT(good.prior(), bad.prior() + 0.5);
  EXPECT_LT(bad.prior(), bad.traits().propensity);
}

TEST(ParticipantTrustTest, AfterWithoutBeforeUsesTheUsualDrop) {
  ParticipantTrust a = ParticipantTrust::FromSeed(2, 2), b = ParticipantTrust::FromSeed(2, 2);
  std::mt19937_64 r1(4), r2(4), scratch(99);
  b.LevelBefore(Mistake::kWrongPose, Scenario::kFactory, scratch);  // severity 1, other rng
  const Observed o{Mistake::kWrongPose, Scenario::kFactory, true, true, 400, 0.5};
  EXPECT_EQ(a.LevelAfter(o, r1), b.LevelAfter(o, r2));
  EXPECT_DOUBLE_EQ(a.prior(), b.prior());
}

TEST(ParticipantTrustTest, ObservedFromOutcome) {
  EpisodeOutcome out;
  out.correction_applied = true;
  out.success = true;
  out.latency_ms = 123;
  out.alert_sim_time_s = 4.0;
  const Observed o = ObservedFromOutcome(out, Mistake::kWrongRegion, Scenario::kFactory, 5.5);
  EXPECT_TRUE(o.corrected);
  EXPECT_TRUE(o.success);
  EXPECT_DOUBLE_EQ(o.latency_ms, 123);
  EXPECT_DOUBLE_EQ(o.resume_delay_s, 1.5);
  EXPECT_EQ(o.mistake, Mistake::kWrongRegion);
  EXPECT_DOUBLE_EQ(ObservedFromOutcome(out, Mistake::kNone, Scenario::kKitchen).resume_delay_s, 0);
}

TEST(ParticipantTrustParamsTest, FromJsonAndRefusals) {
  ParticipantTrustParams p;
  std::string error;
  ASSERT_TRUE(
      ParamsFromJson(nlohmann::json{{"propensity_mean", 3.2}, {"carryover", 0}}, &p, &error))
      << error;
  EXPECT_DOUBLE_EQ(p.propensity_mean, 3.2);
  EXPECT_DOUBLE_EQ(p.carryover, 0.0);
  EXPECT_DOUBLE_EQ(p.forgiveness_a, 6.0);  // untouched: default
  ASSERT_TRUE(ParamsFromJson(nullptr, &p, &error));

  const ParticipantTrustParams before = p;
  EXPECT_FALSE(ParamsFromJson(nlohmann::json{{"propensity_men", 3.0}}, &p, &error));
  EXPECT_EQ(error, "participant_trust.propensity_men: unknown parameter");
  EXPECT_FALSE(ParamsFromJson(nlohmann::json{{"forgiveness_a", 0}}, &p, &error));
  EXPECT_EQ(error, "participant_trust.forgiveness_a: must be > 0, got 0");
  EXPECT_FALSE(ParamsFromJson(nlohmann::json{{"carryover", 1.5}}, &p, &error));
  EXPECT_NE(error.find("carryover: must be <= 1"), std::string::npos);
  EXPECT_FALSE(ParamsFromJson(nlohmann::json{{"propensity_sd", "wide"}}, &p, &error, "cfg.trust"));
  EXPECT_EQ(error, "cfg.trust.propensity_sd: must be a number");
  EXPECT_FALSE(
      ParamsFromJson(nlohmann::json{{"noise_sd_min", 0.9}, {"noise_sd_max", 0.2}}, &p, &error));
  EXPECT_NE(error.find("noise_sd_min"), std::string::npos);
  EXPECT_FALSE(ParamsFromJson(nlohmann::json::array({1, 2}), &p, &error));
  // A refused config leaves the parameters as they were.
  EXPECT_DOUBLE_EQ(p.propensity_mean, before.propensity_mean);
  EXPECT_DOUBLE_EQ(p.noise_sd_min, before.noise_sd_min);
  EXPECT_TRUE(Validate(ParticipantTrustParams{}, &error)) << error;
}

}  // namespace
}  // namespace h2r::participant
