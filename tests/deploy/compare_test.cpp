// `h2r score --compare A B`: episodes joined by id, each side's decisions, what differs, and
// the same metrics as `h2r score` for each side.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "score.h"

namespace {

using namespace h2r;
using front::EpisodeRecord;

EpisodeRecord Episode(const std::string& id, uint32_t peak, CorrectionKind kind,
                      const std::string& target, const std::string& version, bool outcome) {
  EpisodeRecord r;
  EpisodeRequest q;
  q.episode_id = id;
  q.scenario = Scenario::kKitchen;
  q.mistake = Mistake::kWrongRegion;
  r.request = q;
  Reminder m;
  m.episode_id = id;
  m.text = "not that cup, the blue one";
  r.reminder = m;
  HumanAnnotation a;
  a.episode_id = id;
  a.grid_cols = a.grid_rows = 8;
  a.focus_cells = {10, 11};
  a.expected.kind = CorrectionKind::kRetarget;
  a.expected.target_object = "cup_2";
  r.annotation = a;
  AttentionMap at;
  at.episode_id = id;
  at.grid_cols = at.grid_rows = 8;
  at.attention2.assign(64, 1.0f / 64);
  at.peak_cell = peak;
  r.attention = at;
  CorrectionCommand c;
  c.episode_id = id;
  c.choice.kind = kind;
  c.choice.target_object = target;
  c.probability = 0.9;
  c.served_by = {version, "h2r-attention-fusion@1", "h2r-corrector@1"};
  r.correction = c;
  if (outcome) {
    EpisodeOutcome o;
    o.episode_id = id;
    o.success = kind == CorrectionKind::kRetarget && target == "cup_2";
    o.reason = o.success ? "success" : "wrong_object";
    o.served_by = c.served_by;
    r.outcome = o;
  }
  return r;
}

TEST(Compare, EpisodeByEpisode) {
  const std::vector<EpisodeRecord> a = {
      Episode("e1", 10, CorrectionKind::kRetarget, "cup_2", "enc@lstm", true),
      Episode("e2", 11, CorrectionKind::kRetarget, "cup_2", "enc@lstm", true),
      Episode("e3", 11, CorrectionKind::kRetarget, "cup_2", "enc@lstm", true)};
  const std::vector<EpisodeRecord> b = {
      Episode("e1", 10, CorrectionKind::kRetarget, "cup_2", "enc@bow", false),
      Episode("e2", 40, CorrectionKind::kRetarget, "cup_1", "enc@bow", false)};
  const nlohmann::json c = front::Compare(a, b, "A", "B");
  ASSERT_EQ(c["episodes"].size(), 3u);
  EXPECT_EQ(c["summary"]["episodes_in_both"], 2);
  EXPECT_EQ(c["summary"]["only_a"], 1);
  EXPECT_EQ(c["summary"]["only_b"], 0);
  EXPECT_EQ(c["summary"]["differing"], 1);
  const auto& e1 = c["episodes"][0];
  EXPECT_EQ(e1["episode_id"], "e1");
  EXPECT_FALSE(e1["differs"].get<bool>()) << "B has no outcome: only decisions are compared";
  EXPECT_EQ(e1["a"]["outcome"], "success");
  EXPECT_TRUE(e1["b"]["outcome"].is_null());
  const auto& e2 = c["episodes"][1];
  EXPECT_TRUE(e2["differs"].get<bool>());
  EXPECT_EQ(e2["a"]["attention_transferred"], true);
  EXPECT_EQ(e2["b"]["attention_transferred"], false);
  EXPECT_EQ(e2["a"]["correction_as_expected"], true);
  EXPECT_EQ(e2["b"]["correction_as_expected"], false);
  EXPECT_EQ(e2["b"]["correction"], "retarget(cup_1)");
  EXPECT_TRUE(c["episodes"][2]["b"].is_null());
  EXPECT_EQ(c["a"]["versions"], (nlohmann::json{"enc@lstm", "h2r-attention-fusion@1", "h2r-corrector@1"}));
  EXPECT_EQ(c["b"]["versions"][0], "enc@bow");
  // The same metrics as `h2r score` gives for each set.
  EXPECT_EQ(c["a"]["metrics"], front::Metrics(a));
  EXPECT_EQ(c["b"]["metrics"]["attention_transfer_accuracy"], 0.5);
  EXPECT_EQ(c["b"]["metrics"]["correction_accuracy"], 0.5);
  const std::string md = front::CompareMarkdown(c);
  EXPECT_NE(md.find("| e2 | kitchen/wrong_region | 11 | yes | retarget(cup_2) | yes | success | 40 | no | "
                    "retarget(cup_1) | no | – | **yes** |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("(absent)"), std::string::npos) << md;
  EXPECT_NE(md.find("| correction_accuracy | 1.000 | 0.500 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| success_rate | 1.000 | – (no outcomes) |"), std::string::npos) << md;
}

TEST(Compare, ExpectedCorrection) {
  EpisodeRecord r = Episode("e", 10, CorrectionKind::kRetarget, "cup_2", "v", false);
  EXPECT_EQ(front::CorrectionAsExpected(r), true);
  r.correction->status = Status::kNoModel;
  EXPECT_EQ(front::CorrectionAsExpected(r), false) << "a hold is not the expected correction";
  r.annotation.reset();
  EXPECT_FALSE(front::CorrectionAsExpected(r).has_value());
}

TEST(Compare, CommandLineErrors) {
  const std::string h2r = std::string(H2R_BIN_DIR) + "/h2r score";
  auto code = [](const std::string& c) {
    const int s = std::system((c + " > /dev/null 2>&1").c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  EXPECT_EQ(code(h2r + " --compare /nonexistent/a /nonexistent/b"), 2);
  EXPECT_EQ(code(h2r), 2);
  EXPECT_EQ(code(h2r + " --compare /tmp"), 2) << "--compare takes two";
  const std::string empty = std::filesystem::temp_directory_path() / ("h2r-cmp-" + std::to_string(getpid()));
  std::filesystem::create_directories(empty);
  EXPECT_EQ(code(h2r + " --compare " + empty + " " + empty), 2) << "no episodes";
  std::filesystem::remove_all(empty);
}

}  // namespace
