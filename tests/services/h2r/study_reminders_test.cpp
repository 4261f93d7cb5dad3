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

}  // namespace
}  // namespace h2r::front
