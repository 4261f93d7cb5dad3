// The committed default model, re-evaluated: `h2r eval` (no --model) on a held-out set made
// here with the closing note's unseen seed and the test split's paraphrase families. The floors
// sit below the figures measured on the full 1200-sample set (README, "The model") by the
// sampling error of 120 samples; a model that does not read the words, or a broken checkpoint,
// falls far below them.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"

namespace {

using h2r::testing::RunCommand;

TEST(DefaultModel, ReadsHeldOutRemindersOnUnseenScenes) {
  const std::filesystem::path dir = h2r::testing::TempPath("default-model", "test-set");
  const std::string bin = std::string(H2R_BIN_DIR) + "/h2r";
  ASSERT_EQ(RunCommand(bin + " dataset --samples 120 --seed 9001 --split test --out " +
                       dir.string() + " 2>/dev/null")
                .first,
            0);
  const auto [rc, out] = RunCommand(bin + " eval --data " + dir.string() + " --split test --json");
  std::filesystem::remove_all(dir);
  ASSERT_EQ(rc, 0) << out;
  const auto j = nlohmann::json::parse(out);
  std::cout << out;
  EXPECT_EQ(j["samples"], 120);
  EXPECT_GE(j["attention_accuracy"].get<double>(), 0.70) << out;
  EXPECT_GE(j["correction_accuracy"].get<double>(), 0.70) << out;
  EXPECT_GE(j["mistake_type_accuracy"].get<double>(), 0.85) << out;
  EXPECT_LE(j["rejected_fraction"].get<double>(), 0.05) << out;
  EXPECT_EQ(j["by_case"].size(), 8u) << "every scenario x mistake cell is scored: " << out;
}

}  // namespace
