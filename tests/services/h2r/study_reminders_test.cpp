// `h2r study --reminders`: a human-written set's lines ({scenario, mistake, seed, text,
// writer, sheet}) plan exactly their episodes, keep their other fields for report.json, and
// report.md tabulates the set by scenario x mistake and by writer.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "score.h"
#include "study.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

std::string WriteTemp(const std::string& name, const std::string& text) {
  const fs::path path = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()));
  std::ofstream(path) << text;
  return path.string();
}

constexpr const char* kSet =
    R"({"scenario": "kitchen", "mistake": "wrong_region", "seed": 3000000001, "text": "not that cup, the red one", "writer": "ab", "sheet": "k-wr-001"})"
    "\n\n"
    R"({"scenario": "factory", "mistake": "wrong_pose", "seed": 3000000006, "text": "grab it from the top", "writer": "cd", "sheet": "f-wp-001"})"
    "\n"
    R"({"scenario": "kitchen", "mistake": "wrong_region", "seed": 3000000009, "text": "the other mug", "writer": "cd", "sheet": "k-wr-002", "participant": "w2"})"
    "\n";

TEST(StudyReminders, AHumanWrittenSetIsReadWithItsWritersAndSheets) {
  StudyOptions o;
  o.reminders_file = WriteTemp("h2r-human-set", kSet);
  std::vector<EpisodeRequest> plan;
  std::map<std::string, nlohmann::json> kept;
  std::string error;
  ASSERT_TRUE(PlanFromReminders(o, &plan, &error, &kept)) << error;
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_EQ(plan[0].scenario, Scenario::kKitchen);
  EXPECT_EQ(plan[0].mistake, Mistake::kWrongRegion);
  EXPECT_EQ(plan[0].seed, 3000000001ull);
  EXPECT_EQ(plan[0].reminder_text, "not that cup, the red one");
  EXPECT_EQ(plan[1].mistake, Mistake::kWrongPose);
  EXPECT_EQ(plan[2].participant, "w2");
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[plan[0].episode_id], (nlohmann::json{{"writer", "ab"}, {"sheet", "k-wr-001"}}));
  EXPECT_EQ(kept[plan[1].episode_id]["sheet"], "f-wp-001");
  EXPECT_FALSE(kept[plan[2].episode_id].contains("participant"));

  // The study's report: its episodes keep the fields; report.md has both tables.
  std::vector<EpisodeRecord> records;
  for (size_t i = 0; i < plan.size(); ++i) {
    EpisodeRecord r;
    r.request = plan[i];
    r.outcome = EpisodeOutcome{};
    r.outcome->success = i != 2;
    r.outcome->reason = r.outcome->success ? "success" : "wrong_object";
    records.push_back(r);
  }
  nlohmann::json report = Score(records);
  AttachReminderFields(kept, &report);
  for (const auto& e : report["episodes"]) {
    ASSERT_TRUE(e.contains("reminder_fields")) << e.dump();
    EXPECT_TRUE(e["reminder_fields"].contains("writer"));
  }
  report["study"] = {{"command", "h2r study --reminders x"}, {"participants", 3},
                     {"grid", "paper"}, {"seed", 1}, {"concurrency", 1},
                     {"wall_time_s", 10.0}, {"episodes_per_minute", 18.0},
                     {"reminders", "human-dev.jsonl"}};
  report["model_versions"] = nlohmann::json::array({"m"});
  report["services"] = nlohmann::json::array();
  report["notes"] = nlohmann::json::array();
  const std::string md = ReportMarkdown(report, "");
  EXPECT_NE(md.find("| kitchen/wrong_region | 2 | – | – | 50.00 % |"), std::string::npos) << md;
  EXPECT_NE(md.find("| factory/wrong_pose | 1 | – | – | 100.00 % |"), std::string::npos) << md;
  EXPECT_NE(md.find("Episodes: 3 (one per line of human-dev.jsonl"), std::string::npos) << md;
  EXPECT_NE(md.find("## By writer"), std::string::npos) << md;
  EXPECT_NE(md.find("| ab | 1 | – | 100.00 % |"), std::string::npos) << md;
  EXPECT_NE(md.find("| cd | 2 | – | 50.00 % |"), std::string::npos) << md;
  fs::remove(o.reminders_file);
}

TEST(StudyReminders, ABadLineIsNamed) {
  StudyOptions o;
  o.reminders_file = WriteTemp(
      "h2r-bad-set", R"({"scenario": "kitchen", "mistake": "wrong_region", "text": "x"})" "\n");
  std::vector<EpisodeRequest> plan;
  std::string error;
  EXPECT_FALSE(PlanFromReminders(o, &plan, &error));
  EXPECT_NE(error.find(":1: missing \"seed\""), std::string::npos) << error;
  fs::remove(o.reminders_file);
}

TEST(StudyConfusion, AWrongRegionTakesTheNearestAnyOrAMixOfBoth) {
  StudyOptions o;
  o.participants = 40;
  o.grid = "full";
  auto region = [](const std::vector<EpisodeRequest>& plan) {
    std::vector<const EpisodeRequest*> r;
    for (const EpisodeRequest& e : plan) {
      if (e.mistake == Mistake::kWrongRegion) r.push_back(&e);
    }
    return r;
  };
  const std::vector<EpisodeRequest> nearest = PlanStudy(o);
  for (const EpisodeRequest* e : region(nearest)) EXPECT_EQ(e->confusion, 0u);
  o.confusion = "any";
  const std::vector<EpisodeRequest> any = PlanStudy(o);
  for (const EpisodeRequest* e : region(any)) EXPECT_NE(e->confusion, 0u) << e->episode_id;
  o.confusion = "mix";
  const std::vector<EpisodeRequest> mix = PlanStudy(o);
  size_t n_any = 0, n_nearest = 0;
  for (size_t i = 0; i < mix.size(); ++i) {
    // The same episodes, seeds and ids: only what a wrong region takes differs.
    ASSERT_EQ(mix[i].episode_id, any[i].episode_id);
    ASSERT_EQ(mix[i].seed, any[i].seed);
    if (mix[i].mistake != Mistake::kWrongRegion) continue;
    if (mix[i].confusion == 0) {
      ++n_nearest;
    } else {
      ++n_any;
      EXPECT_EQ(mix[i].confusion, any[i].confusion);
    }
  }
  EXPECT_GT(n_any, 20u);
  EXPECT_GT(n_nearest, 20u);

  // Scored apart: report.json's metrics and report.md.
  std::vector<EpisodeRecord> records;
  for (const EpisodeRequest* e : region(mix)) {
    EpisodeRecord r;
    r.request = *e;
    r.outcome = EpisodeOutcome{};
    r.outcome->success = e->confusion == 0;
    r.outcome->reason = r.outcome->success ? "success" : "wrong_object";
    records.push_back(r);
  }
  nlohmann::json report = Score(records);
  const nlohmann::json by = report["metrics"]["wrong_region_by_confusion"];
  ASSERT_TRUE(by.contains("nearest") && by.contains("any")) << by.dump();
  EXPECT_EQ(by["nearest"]["episodes"], n_nearest);
  EXPECT_EQ(by["nearest"]["failure_avoidance_accuracy"], 1.0);
  EXPECT_EQ(by["any"]["episodes"], n_any);
  EXPECT_EQ(by["any"]["failure_avoidance_accuracy"], 0.0);
  EXPECT_EQ(report["episodes"][0]["confusion"].is_string(), true);
  report["study"] = {{"command", "h2r study --confusion mix"}, {"participants", 40},
                     {"grid", "full"}, {"seed", 1}, {"concurrency", 1},
                     {"wall_time_s", 10.0}, {"episodes_per_minute", 18.0}};
  report["model_versions"] = nlohmann::json::array({"m"});
  report["services"] = nlohmann::json::array();
  report["notes"] = nlohmann::json::array();
  const std::string md = ReportMarkdown(report, "");
  EXPECT_NE(md.find("| any other of the kind | " + std::to_string(n_any) + " | – | 0.00 % |"),
            std::string::npos)
      << md;
}

TEST(StudyConfusion, ARemindersLineSaysItsOwnAndABadOneIsNamed) {
  StudyOptions o;
  o.reminders_file = WriteTemp(
      "h2r-confusion-set",
      R"({"scenario": "kitchen", "mistake": "wrong_region", "seed": 5, "text": "the red one"})" "\n"
      R"({"scenario": "kitchen", "mistake": "wrong_region", "seed": 5, "text": "the red one", "confusion": "any"})" "\n");
  std::vector<EpisodeRequest> plan;
  std::map<std::string, nlohmann::json> kept;
  std::string error;
  ASSERT_TRUE(PlanFromReminders(o, &plan, &error, &kept)) << error;
  ASSERT_EQ(plan.size(), 2u);
  EXPECT_EQ(plan[0].confusion, 0u);
  EXPECT_NE(plan[1].confusion, 0u);
  EXPECT_TRUE(kept.empty()) << "confusion is part of the episode, not a kept field";
  fs::remove(o.reminders_file);
  o.reminders_file = WriteTemp(
      "h2r-confusion-bad",
      R"({"scenario": "kitchen", "mistake": "wrong_region", "seed": 5, "text": "x", "confusion": "far"})" "\n");
  plan.clear();
  EXPECT_FALSE(PlanFromReminders(o, &plan, &error));
  EXPECT_NE(error.find(":1: \"confusion\" must be"), std::string::npos) << error;
  fs::remove(o.reminders_file);
}

}  // namespace
}  // namespace h2r::front
