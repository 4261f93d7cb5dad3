// Tests of the trust tracker core: the Beta estimate follows the reports, outcomes move it as
// Guo & Yang's performance updates, bad and duplicate input is refused and counted, and the
// stored reports feed the analysis.
#include "tracker.h"

#include <gtest/gtest.h>

namespace h2r::trust {
namespace {

TrustReport Report(const std::string& episode, const std::string& who, TrustPhase phase, int level,
                   int case_number = 1) {
  TrustReport r;
  r.episode_id = episode;
  r.sim_time_ns = 1000;
  r.participant = who;
  r.phase = phase;
  r.level = level;
  r.case_number = case_number;
  r.scenario = case_number <= 2 ? Scenario::kKitchen : Scenario::kFactory;
  return r;
}

TEST(TrackerTest, FirstReportIsOneBetaUpdate) {
  TrustTracker t;  // prior Beta(1, 1), weight 2
  const auto e = t.OnReport(Report("e1", "p1", TrustPhase::kBefore, 4));
  ASSERT_TRUE(e.ok()) << e.error();
  // s = 0.75: alpha = 1 + 1.5, beta = 1 + 0.5.
  EXPECT_DOUBLE_EQ(e.value().alpha, 2.5);
  EXPECT_DOUBLE_EQ(e.value().beta, 1.5);
  EXPECT_DOUBLE_EQ(e.value().mean, 2.5 / 4.0);
  EXPECT_DOUBLE_EQ(e.value().variance, 2.5 * 1.5 / (16.0 * 5.0));
  EXPECT_EQ(e.value().reports, 1u);
  EXPECT_EQ(e.value().last_level, 4);
  EXPECT_EQ(e.value().episode_id, "e1");
  EXPECT_EQ(e.value().participant, "p1");
  EXPECT_EQ(e.value().sim_time_ns, 1000);
}

TEST(TrackerTest, RisingReportsRaiseTheMeanFallingLowerIt) {
  TrustTracker t;
  int n = 0;
  auto report = [&](int level) {
    return t.OnReport(Report("e" + std::to_string(n++), "p", TrustPhase::kAfter, level))
        .value()
        .mean;
  };
  // From a plateau of "completely distrust", each higher report raises the mean...
  double last = 0;
  for (int i = 0; i < 10; ++i) last = report(1);
  EXPECT_LT(last, 0.1);
  for (int level = 2; level <= 5; ++level) {
    const double mean = report(level);
    EXPECT_GT(mean, last) << "level " << level;
    last = mean;
  }
  // ...and from a plateau of "completely trust", each lower report lowers it.
  for (int i = 0; i < 10; ++i) last = report(5);
  EXPECT_GT(last, 0.85);
  for (int level = 4; level >= 1; --level) {
    const double mean = report(level);
    EXPECT_LT(mean, last) << "level " << level;
    last = mean;
  }
}

TEST(TrackerTest, ConstantReportsConvergeToTheForgettingFixedPoint) {
  TrackerConfig cfg;
  cfg.forgetting = 0.8;
  TrustTracker t(cfg);
  TrustEstimate e;
  for (int i = 0; i < 200; ++i) {
    e = t.OnReport(Report("e" + std::to_string(i), "p", TrustPhase::kBefore, 5)).value();
  }
  // alpha - 1 -> w s / (1 - lambda) = 10, beta - 1 -> 0.
  EXPECT_NEAR(e.alpha, 11.0, 1e-9);
  EXPECT_NEAR(e.beta, 1.0, 1e-9);
  EXPECT_NEAR(e.mean, 11.0 / 12.0, 1e-9);
}

TEST(TrackerTest, WithoutForgettingConsistentReportsShrinkTheVariance) {
  TrackerConfig cfg;
  cfg.forgetting = 1.0;
  TrustTracker t(cfg);
  double last_var = 1;
  for (int i = 0; i < 20; ++i) {
    const auto e = t.OnReport(Report("e" + std::to_string(i), "p", TrustPhase::kBefore, 3));
    EXPECT_LT(e.value().variance, last_var);
    EXPECT_NEAR(e.value().mean, 0.5, 1e-12);
    last_var = e.value().variance;
  }
}

TEST(TrackerTest, ParticipantsAreSeparate) {
  TrustTracker t;
  ASSERT_TRUE(t.OnReport(Report("e1", "low", TrustPhase::kBefore, 1)).ok());
  ASSERT_TRUE(t.OnReport(Report("e2", "high", TrustPhase::kBefore, 5)).ok());
  EXPECT_LT(BetaMean(t.State("low")->alpha, t.State("low")->beta), 0.5);
  EXPECT_GT(BetaMean(t.State("high")->alpha, t.State("high")->beta), 0.5);
  EXPECT_FALSE(t.State("nobody"));
}

TEST(TrackerTest, RefusesBadAndDuplicateReportsAndCountsThem) {
  TrustTracker t;
  const auto bad = t.OnReport(Report("e1", "p", TrustPhase::kBefore, 7));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("level 7"), std::string::npos);
  EXPECT_FALSE(t.OnReport(Report("e1", "p", TrustPhase::kBefore, 0)).ok());
  EXPECT_FALSE(t.OnReport(Report("e1", "", TrustPhase::kBefore, 3)).ok());
  EXPECT_FALSE(t.OnReport(Report("", "p", TrustPhase::kBefore, 3)).ok());
  EXPECT_FALSE(t.State("p"));  // nothing changed
  ASSERT_TRUE(t.OnReport(Report("e1", "p", TrustPhase::kBefore, 2)).ok());
  const auto dup = t.OnReport(Report("e1", "p", TrustPhase::kBefore, 3));
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error().find("already"), std::string::npos);
  ASSERT_TRUE(t.OnReport(Report("e1", "p", TrustPhase::kAfter, 4)).ok());
  EXPECT_EQ(t.counters().accepted_reports, 2u);
  EXPECT_EQ(t.counters().rejected_reports, 4u);
  EXPECT_EQ(t.counters().duplicate_reports, 1u);
  EXPECT_EQ(t.State("p")->reports, 2u);
  EXPECT_EQ(t.State("p")->last_level, 4);
}

TEST(TrackerTest, OutcomesMoveTheEstimateLikePerformance) {
  TrustTracker t;
  ASSERT_TRUE(t.OnReport(Report("ok", "p", TrustPhase::kBefore, 3)).ok());
  ASSERT_TRUE(t.OnReport(Report("bad", "q", TrustPhase::kBefore, 3)).ok());
  EpisodeOutcome success;
  success.episode_id = "ok";
  success.success = true;
  EpisodeOutcome failure;
  failure.episode_id = "bad";
  failure.success = false;
  const auto up = t.OnOutcome(success);
  const auto down = t.OnOutcome(failure);
  ASSERT_TRUE(up && down);
  EXPECT_GT(up->mean, 0.5);
  EXPECT_LT(down->mean, 0.5);
  EXPECT_EQ(up->participant, "p");
  EXPECT_EQ(down->participant, "q");
  // A failure weighs more than a success (defaults 1.0 vs 0.5).
  EXPECT_GT(0.5 - down->mean, up->mean - 0.5);
  EXPECT_FALSE(t.OnOutcome(success));  // applied once only
  EpisodeOutcome stranger;
  stranger.episode_id = "never-reported";
  EXPECT_FALSE(t.OnOutcome(stranger));
  EXPECT_EQ(t.counters().outcomes_applied, 2u);
  EXPECT_EQ(t.counters().duplicate_outcomes, 1u);
  EXPECT_EQ(t.counters().unmatched_outcomes, 1u);
}

TEST(TrackerTest, ZeroOutcomeWeightsIgnoreOutcomes) {
  TrackerConfig cfg;
  cfg.success_weight = 0;
  cfg.failure_weight = 0;
  TrustTracker t(cfg);
  ASSERT_TRUE(t.OnReport(Report("e", "p", TrustPhase::kBefore, 3)).ok());
  EpisodeOutcome o;
  o.episode_id = "e";
  EXPECT_FALSE(t.OnOutcome(o));
  EXPECT_DOUBLE_EQ(t.State("p")->alpha, 2.0);
}

TEST(TrackerTest, ReportsFeedTheAnalysis) {
  TrustTracker t;
  int e = 0;
  for (int p = 0; p < 6; ++p) {
    for (int c = 1; c <= 4; ++c) {
      const std::string ep = "ep" + std::to_string(e++);
      const std::string who = "p" + std::to_string(p);
      ASSERT_TRUE(t.OnReport(Report(ep, who, TrustPhase::kBefore, 1 + (p + c) % 2, c)).ok());
      ASSERT_TRUE(t.OnReport(Report(ep, who, TrustPhase::kAfter, 4 + (p + c) % 2, c)).ok());
    }
  }
  const auto rows = t.Reports();
  ASSERT_EQ(rows.size(), 48u);
  EXPECT_EQ(rows[0].scenario, "kitchen");
  EXPECT_EQ(rows[0].phase, ReportPhase::kBefore);
  EXPECT_EQ(rows[1].phase, ReportPhase::kAfter);
  EXPECT_EQ(rows[6].scenario, "factory");
  const TrustAnalysis a = Analyze(rows);
  ASSERT_EQ(a.cases.size(), 4u);
  for (const CaseStats& c : a.cases) {
    EXPECT_EQ(c.n_before, 6);
    EXPECT_EQ(c.n_after, 6);
    EXPECT_DOUBLE_EQ(*c.mean_before, 1.5);
    EXPECT_DOUBLE_EQ(*c.mean_after, 4.5);
    EXPECT_DOUBLE_EQ(c.test->u, 0.0);
  }
  EXPECT_EQ(a.n_participants, 6);
}

TEST(TrackerTest, DeterministicForTheSameMessages) {
  auto run = [] {
    TrustTracker t;
    std::vector<double> means;
    for (int i = 0; i < 30; ++i) {
      means.push_back(
          t.OnReport(Report("e" + std::to_string(i), "p", TrustPhase::kAfter, 1 + (i * 7) % 5))
              .value()
              .mean);
    }
    return means;
  };
  EXPECT_EQ(run(), run());
}

TEST(TrackerConfigTest, FromJsonAndRefusals) {
  TrackerConfig c;
  std::string error;
  ASSERT_TRUE(
      TrackerConfigFromJson(nlohmann::json{{"forgetting", 0.5}, {"report_weight", 3}}, &c, &error))
      << error;
  EXPECT_DOUBLE_EQ(c.forgetting, 0.5);
  EXPECT_DOUBLE_EQ(c.report_weight, 3.0);
  EXPECT_DOUBLE_EQ(c.failure_weight, 1.0);
  EXPECT_TRUE(TrackerConfigFromJson(nullptr, &c, &error));
  EXPECT_FALSE(TrackerConfigFromJson(nlohmann::json{{"forgetting", 1.5}}, &c, &error));
  EXPECT_EQ(error, "trust_tracker.forgetting: must be in (0, 1], got 1.5");
  EXPECT_FALSE(TrackerConfigFromJson(nlohmann::json{{"prior_beta", 0}}, &c, &error));
  EXPECT_FALSE(TrackerConfigFromJson(nlohmann::json{{"weight", 1}}, &c, &error));
  EXPECT_EQ(error, "trust_tracker.weight: unknown parameter");
  EXPECT_FALSE(TrackerConfigFromJson(nlohmann::json{{"report_weight", "2"}}, &c, &error, "cfg"));
  EXPECT_EQ(error, "cfg.report_weight: must be a number");
  EXPECT_FALSE(TrackerConfigFromJson(nlohmann::json{{"success_weight", -1}}, &c, &error));
  EXPECT_DOUBLE_EQ(c.forgetting, 0.5);  // refused configs change nothing
  EXPECT_DOUBLE_EQ(c.success_weight, 0.5);
}

}  // namespace
}  // namespace h2r::trust
