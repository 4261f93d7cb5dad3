// `h2r sheets` end to end: one sheet per cell, both scenarios; the frames are the person's
// view at moments after the mistake shows, and the same options give the same sheets.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "participant/briefing.h"
#include "sheets.h"
#include "sim/offline.h"
#include "tests/support/process.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

using h2r::testing::Slurp;

std::string TempDir(const std::string& name) {
  return h2r::testing::TempPath("sheets", name).string();
}

int RunH2r(const std::string& args) {
  const std::string cmd = std::string(H2R_BIN_DIR) + "/h2r sheets " + args + " 2>/dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<nlohmann::json> ReadLines(const fs::path& path) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

// Width and height from a PNG's IHDR chunk (0 x 0 when it is not a PNG).
std::pair<uint32_t, uint32_t> PngSize(const std::string& bytes) {
  if (bytes.size() < 24 || bytes.compare(1, 3, "PNG") != 0 || bytes.compare(12, 4, "IHDR") != 0) {
    return {0, 0};
  }
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  return {be32(16), be32(20)};
}

TEST(SheetSeeds, GrowingTheGridKeepsEarlierSeedsAndCellsNeverShare) {
  std::set<uint64_t> seen;
  for (int cell = 0; cell < 8; ++cell) {
    for (uint64_t i = 0; i < 50; ++i) {
      const uint64_t seed = SheetSeed(kSheetSeedBase, cell, i);
      EXPECT_GT(seed, kLargestStudySeed);
      EXPECT_TRUE(seen.insert(seed).second) << seed;
    }
  }
  EXPECT_EQ(SheetCell(Scenario::kFactory, Mistake::kWrongPose), 6);
  EXPECT_EQ(SheetName(Scenario::kKitchen, Mistake::kWrongRegion, 3), "k-wr-003");
  EXPECT_EQ(SheetName(Scenario::kFactory, Mistake::kWrongSpatialRelation, 12), "f-ws-012");
}

TEST(Sheets, OnePerCellFramesAfterTheMistakeShows) {
  const std::string dir = TempDir("sheets");
  ASSERT_EQ(RunH2r("--per-cell 1 --out " + dir), 0);
  const auto lines = ReadLines(fs::path(dir) / "sheets.jsonl");
  ASSERT_EQ(lines.size(), 8u);
  std::set<std::string> cells;
  for (const auto& j : lines) {
    const std::string sheet = j["sheet"];
    const auto scenario = Parse<Scenario>(j["scenario"].get<std::string>());
    const auto mistake = Parse<Mistake>(j["mistake"].get<std::string>());
    ASSERT_TRUE(scenario && mistake) << j.dump();
    cells.insert(std::string(Name(*scenario)) + "/" + std::string(Name(*mistake)));
    const uint64_t seed = j["seed"];
    EXPECT_GT(seed, kLargestStudySeed) << sheet;
    EXPECT_EQ(j["briefing"], participant::TaskBriefing(sim::MakeLayout(*scenario, seed)));
    EXPECT_EQ(j["what_went_wrong"], WhatWentWrong(*mistake));
    // When the mistake shows, found independently of the command.
    sim::EpisodeConfig config;
    config.scenario = *scenario;
    config.mistake = *mistake;
    config.seed = seed;
    const sim::OfflineResult run = sim::RunOffline(config, false);
    ASSERT_GE(run.visible_at_s, 0) << sheet;
    ASSERT_EQ(j["frames"].size(), 3u);
    ASSERT_EQ(j["frame_times_s"].size(), 3u);
    const double first = j["frame_times_s"][0], second = j["frame_times_s"][1];
    const double last = j["frame_times_s"][2];
    EXPECT_GE(first, run.visible_at_s + 0.55 - 1e-6) << sheet << ": before the alert";
    EXPECT_GT(second, first) << sheet;
    EXPECT_GE(last, second) << sheet;
    EXPECT_NEAR(last, run.sim_time_s, 1e-3) << sheet << ": not the episode's end";
    EXPECT_EQ(j["outcome"], run.reason) << sheet;
    for (const auto& f : j["frames"]) {
      const std::string png = Slurp(fs::path(dir) / f.get<std::string>());
      EXPECT_EQ(PngSize(png), std::make_pair(640u, 480u)) << f;
    }
  }
  EXPECT_EQ(cells.size(), 8u);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "index.html"));
  const std::string readme = Slurp(fs::path(dir) / "README.md");
  EXPECT_NE(readme.find("disjoint from every study and every dataset"), std::string::npos);

  // The same options give the same sheet, bit for bit; a used folder is refused.
  const std::string again = TempDir("sheets-again");
  ASSERT_EQ(RunH2r("--per-cell 1 --scenario factory --mistake wrong_pose --out " + again), 0);
  const auto one = ReadLines(fs::path(again) / "sheets.jsonl");
  ASSERT_EQ(one.size(), 1u);
  bool found = false;
  for (const auto& j : lines) {
    if (j["sheet"] != one[0]["sheet"]) continue;
    found = true;
    EXPECT_EQ(j, one[0]);
    for (const auto& f : j["frames"]) {
      EXPECT_EQ(Slurp(fs::path(dir) / f.get<std::string>()),
                Slurp(fs::path(again) / f.get<std::string>()))
          << f;
    }
  }
  EXPECT_TRUE(found) << one[0].dump();
  EXPECT_EQ(RunH2r("--per-cell 1 --out " + again), 2);
  EXPECT_EQ(RunH2r("--per-cell 0 --out " + TempDir("sheets-bad")), 2);
  fs::remove_all(dir);
  fs::remove_all(again);
}

TEST(Sheets, FirstDrawsOnlyTheLaterSheetsWithTheirOwnNumbersAndSeeds) {
  const std::string all = TempDir("sheets-all"), later = TempDir("sheets-later");
  const std::string cell = " --scenario factory --mistake wrong_pose";
  ASSERT_EQ(RunH2r("--per-cell 2" + cell + " --out " + all), 0);
  ASSERT_EQ(RunH2r("--per-cell 2 --first 2" + cell + " --out " + later), 0);
  const auto both = ReadLines(fs::path(all) / "sheets.jsonl");
  const auto second = ReadLines(fs::path(later) / "sheets.jsonl");
  ASSERT_EQ(both.size(), 2u);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0]["sheet"], "f-wp-002");
  EXPECT_EQ(second[0], both[1]);
  EXPECT_FALSE(fs::exists(fs::path(later) / "f-wp-001-1.png"));
  EXPECT_EQ(RunH2r("--per-cell 2 --first 3 --out " + TempDir("sheets-bad-first")), 2);
  fs::remove_all(all);
  fs::remove_all(later);
}

}  // namespace
}  // namespace h2r::front
