// The one scoring path: metrics from episode records.
#include <gtest/gtest.h>

#include <cmath>

#include "score.h"

namespace h2r::front {
namespace {

EpisodeRecord Episode(const std::string& id, Mistake mistake, bool success, double latency,
                      uint32_t peak, std::vector<uint32_t> focus) {
  EpisodeRecord r;
  r.request = EpisodeRequest{};
  r.request->episode_id = id;
  r.request->scenario = Scenario::kKitchen;
  r.request->mistake = mistake;
  r.outcome = EpisodeOutcome{};
  r.outcome->success = success;
  r.outcome->reason = success ? "success" : "tipped";
  r.outcome->latency_ms = latency;
  r.annotation = HumanAnnotation{};
  r.annotation->grid_cols = r.annotation->grid_rows = 8;
  r.annotation->focus_cells = std::move(focus);
  r.attention = AttentionMap{};
  r.attention->grid_cols = r.attention->grid_rows = 8;
  r.attention->attention2.assign(64, 1.0f / 64);
  r.attention->peak_cell = peak;
  r.correction = CorrectionCommand{};
  r.correction->probability = 0.8;
  return r;
}

TEST(Score, MetricsCountWhatHappened) {
  std::vector<EpisodeRecord> rs = {
      Episode("a", Mistake::kWrongRegion, true, 1.0, 5, {5, 6}),
      Episode("b", Mistake::kWrongRegion, false, 3.0, 9, {5, 6}),
      Episode("c", Mistake::kWrongPose, true, 2.0, 6, {6}),
  };
  rs[1].correction->status = Status::kLowConfidence;  // a hold: its best alternative counts
  rs[1].correction->alternatives = {{Correction{}, 0.2}};
  const auto j = Score(rs);
  const auto& m = j["metrics"];
  EXPECT_EQ(m["episodes"], 3);
  EXPECT_DOUBLE_EQ(m["failure_avoidance_accuracy"].get<double>(), 2.0 / 3);
  EXPECT_DOUBLE_EQ(m["attention_transfer_accuracy"].get<double>(), 2.0 / 3);
  EXPECT_DOUBLE_EQ(m["mean_top_solution_probability"].get<double>(), (0.8 + 0.2 + 0.8) / 3);
  EXPECT_DOUBLE_EQ(m["latency_ms"]["p50"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(m["latency_ms"]["max"].get<double>(), 3.0);
  EXPECT_EQ(m["by_case"]["kitchen/wrong_region"]["episodes"], 2);
  EXPECT_EQ(j["episodes"][1]["attention_transferred"], false);
}

// An episode where the robot asked back and the answer led to success counts in failure
// avoidance, not in failure avoidance the first time; the collector tells the answer from the
// first reminder and from a copy of it.
TEST(Score, ClarifiedSuccessesAreCountedApart) {
  std::vector<EpisodeRecord> rs = {
      Episode("a", Mistake::kWrongRegion, true, 1.0, 5, {5}),
      Episode("b", Mistake::kWrongRegion, true, 1.0, 5, {5}),
      Episode("c", Mistake::kWrongRegion, false, 1.0, 5, {5}),
      Episode("d", Mistake::kWrongRegion, false, 1.0, 5, {5}),
  };
  EpisodeCollector collector;
  Reminder first;
  first.episode_id = "b";
  first.text = "the other cup";
  first.published_wall_ns = 10;
  collector.Add(first);
  collector.Add(first);  // the same reminder again is no answer
  Reminder answer = first;
  answer.text = "the blue one on my left";
  answer.published_wall_ns = 20;
  collector.Add(answer);
  const std::vector<EpisodeRecord> collected = collector.Records();
  ASSERT_EQ(collected.size(), 1u);
  ASSERT_TRUE(collected[0].reminder && collected[0].answer);
  EXPECT_EQ(collected[0].reminder->text, "the other cup");
  EXPECT_EQ(collected[0].answer->text, "the blue one on my left");
  rs[1].reminder = collected[0].reminder;
  rs[1].answer = collected[0].answer;
  rs[2].answer = answer;  // asked back, and failed all the same
  const auto j = Score(rs);
  const auto& m = j["metrics"];
  EXPECT_DOUBLE_EQ(m["failure_avoidance_accuracy"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(m["failure_avoidance_first_time"].get<double>(), 0.25);
  EXPECT_EQ(m["clarifications"], 2);
  EXPECT_DOUBLE_EQ(m["clarification_share"].get<double>(), 0.5);
  EXPECT_EQ(m["clarified_successes"], 1);
  EXPECT_EQ(j["episodes"][1]["clarification"], "the blue one on my left");
  EXPECT_TRUE(j["episodes"][0]["clarification"].is_null());
}

TEST(Score, EpisodesThatDidNotRunAreListedApartNotCountedAsFailures) {
  EpisodeRecord r;
  r.request = EpisodeRequest{};
  r.request->episode_id = "x";
  r.request->mistake = Mistake::kWrongAction;
  r.failure = "not run: service died: h2r-corrector";
  const auto j = Score({r});
  EXPECT_EQ(j["episodes"][0]["success"], false);
  EXPECT_EQ(j["episodes"][0]["reason"], "not_run");
  EXPECT_EQ(j["metrics"]["episodes"], 0);
  EXPECT_TRUE(j["metrics"]["failure_avoidance_accuracy"].is_null());
  EXPECT_EQ(j["metrics"]["not_run"], nlohmann::json::array({"x"}));
  EXPECT_TRUE(j["metrics"]["latency_ms"]["p50"].is_null());
}

// The case: a study stopped after 3 successes of 3 run out of 16 planned reports 100 %,
// not 18.75 %. An episode that ran into a timeout still counts (it ran and failed).
TEST(Score, AStoppedStudyCountsOnlyWhatRan) {
  std::vector<EpisodeRecord> rs;
  for (int i = 0; i < 16; ++i) {
    EpisodeRecord r;
    r.request = EpisodeRequest{};
    r.request->episode_id = "e" + std::to_string(100 + i);
    r.request->mistake = Mistake::kWrongAction;
    if (i < 3) {
      r.outcome = EpisodeOutcome{};
      r.outcome->success = true;
    } else if (i == 3) {
      r.failure = "stopped mid-episode";
      r.failure_reason = "interrupted";
    } else {
      r.failure = "not run: out of disk";
    }
    rs.push_back(r);
  }
  auto j = Score(rs);
  EXPECT_EQ(j["metrics"]["episodes"], 3);
  EXPECT_EQ(j["metrics"]["failure_avoidance_accuracy"], 1.0);
  EXPECT_EQ(j["metrics"]["not_run"].size(), 13u);
  rs[4].failure = "timeout: no outcome within 90 s";
  rs[4].failure_reason = "timeout";
  j = Score(rs);
  EXPECT_EQ(j["metrics"]["episodes"], 4);
  EXPECT_EQ(j["metrics"]["failure_avoidance_accuracy"], 0.75);
}

TEST(Score, PercentileInterpolatesLikeNumpy) {
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({10}, 99), 10);
  EXPECT_NEAR(Percentile({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 99), 9.91, 1e-12);
  EXPECT_TRUE(std::isnan(Percentile({}, 50)));
}

}  // namespace
}  // namespace h2r::front
