// `h2r dataset` end to end: simulator, renderer and reminder generator make labelled samples.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

#include "model/dataset.h"

namespace {

TEST(Dataset, MakesLabelledFramesFromTheSimulator) {
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("h2r-dataset-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string(H2R_BIN_DIR) + "/h2r dataset --samples 12 --seed 5 --out " +
                          dir + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::string error;
  auto reader = h2r::model::DatasetReader::Open(dir, &error);
  ASSERT_TRUE(reader) << error;
  ASSERT_EQ(reader->Samples().size(), 12u);
  std::set<h2r::Mistake> mistakes;
  for (const auto& s : reader->Samples()) {
    EXPECT_FALSE(s.text.empty());
    EXPECT_FALSE(s.focus_cells.empty()) << s.id << " has no focus region";
    EXPECT_NE(s.correction.kind, h2r::CorrectionKind::kNone) << s.id;
    EXPECT_NE(s.mistake, h2r::Mistake::kNone);
    mistakes.insert(s.mistake);
    std::vector<uint8_t> rgb;
    ASSERT_TRUE(reader->Frame(s.frame, &rgb, &error)) << error;
    // A rendered frame, not a blank one.
    std::set<uint8_t> values(rgb.begin(), rgb.end());
    EXPECT_GT(values.size(), 20u);
  }
  EXPECT_GE(mistakes.size(), 2u);
  // The same seed gives the same samples.
  const std::string dir2 = dir + "-again";
  std::filesystem::remove_all(dir2);
  ASSERT_EQ(std::system((std::string(H2R_BIN_DIR) + "/h2r dataset --samples 12 --seed 5 --out " +
                         dir2 + " 2>/dev/null").c_str()), 0);
  auto again = h2r::model::DatasetReader::Open(dir2, &error);
  ASSERT_TRUE(again) << error;
  for (size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(again->Samples()[i].text, reader->Samples()[i].text);
    EXPECT_EQ(again->Samples()[i].focus_cells, reader->Samples()[i].focus_cells);
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir2);
}

// The alerts of one episode after the first show the resting objects shuffled: a wrong-region
// reminder's meant object moves between them (so its focus cells differ), which is what
// keeps the network from remembering a layout's answer instead of reading the words.
TEST(Dataset, LaterAlertsOfAnEpisodeShuffleTheRestingObjects) {
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("h2r-dataset-shuffle-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string(H2R_BIN_DIR) + "/h2r dataset --samples 64 --seed 5 --out " +
                          dir + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::string error;
  auto reader = h2r::model::DatasetReader::Open(dir, &error);
  ASSERT_TRUE(reader) << error;
  // Samples "train-5-<episode>-<alert>", grouped by episode.
  std::map<std::string, std::vector<const h2r::model::Sample*>> episodes;
  for (const auto& s : reader->Samples()) {
    episodes[s.id.substr(0, s.id.rfind('-'))].push_back(&s);
  }
  int region_episodes = 0, moved = 0;
  for (const auto& [id, samples] : episodes) {
    if (samples.front()->mistake != h2r::Mistake::kWrongRegion || samples.size() < 2) continue;
    ++region_episodes;
    bool differs = false;
    for (size_t k = 1; k < samples.size(); ++k) {
      differs = differs || samples[k]->focus_cells != samples.front()->focus_cells;
      EXPECT_EQ(samples[k]->correction.target_object, samples.front()->correction.target_object)
          << "the meant object is the same object, wherever it now stands";
    }
    moved += differs ? 1 : 0;
  }
  ASSERT_GE(region_episodes, 2) << "seed 5 should give wrong-region episodes";
  EXPECT_GE(moved * 2, region_episodes) << moved << " of " << region_episodes
                                        << " wrong-region episodes moved the meant object";
  std::filesystem::remove_all(dir);
}

}  // namespace
