// `h2r dataset` end to end: simulator, renderer and reminder generator make labelled samples.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "model/dataset.h"

namespace {

// Runs `h2r dataset ARGS --out DIR` into a fresh per-process directory named after `name`.
std::string MakeDataset(const std::string& name, const std::string& args) {
  const std::string dir = std::filesystem::temp_directory_path() /
                          ("h2r-" + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::string cmd =
      std::string(H2R_BIN_DIR) + "/h2r dataset " + args + " --out " + dir + " 2>/dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return dir;
}

TEST(Dataset, MakesLabelledFramesFromTheSimulator) {
  const std::string dir = MakeDataset("dataset", "--samples 12 --seed 5");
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
  const std::string dir2 = MakeDataset("dataset-again", "--samples 12 --seed 5");
  auto again = h2r::model::DatasetReader::Open(dir2, &error);
  ASSERT_TRUE(again) << error;
  for (size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(again->Samples()[i].text, reader->Samples()[i].text);
    EXPECT_EQ(again->Samples()[i].focus_cells, reader->Samples()[i].focus_cells);
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir2);
}

// --mistake keeps to one mistake; every sample says where the correction acts, and for a
// wrong region that is another object than the one the person looks at (the one reached for).
TEST(Dataset, WrongRegionSamplesTargetTheObjectMeant) {
  const std::string dir = MakeDataset(
      "dataset-wr", "--samples 6 --seed 5 --mistake wrong_region --samples-per-episode 2");
  std::string error;
  auto reader = h2r::model::DatasetReader::Open(dir, &error);
  ASSERT_TRUE(reader) << error;
  ASSERT_EQ(reader->Samples().size(), 6u);
  std::set<std::string> episodes;
  for (const auto& s : reader->Samples()) {
    EXPECT_EQ(s.mistake, h2r::Mistake::kWrongRegion) << s.id;
    EXPECT_EQ(s.correction.kind, h2r::CorrectionKind::kRetarget) << s.id;
    ASSERT_FALSE(s.target_cells.empty()) << s.id;
    EXPECT_NE(s.target_cells, s.focus_cells) << s.id;
    episodes.insert(s.id.substr(0, s.id.rfind('-')));
  }
  EXPECT_EQ(episodes.size(), 3u) << "two samples from each episode";
  std::filesystem::remove_all(dir);
}

}  // namespace
