// The committed default model, re-evaluated: `h2r eval` (no --model) on a held-out set made
// here with the closing note's unseen seed and the test split's paraphrase families. The floors
// sit below the figures measured on the full 1200-sample set (README, "The model") by the
// sampling error of 120 samples; a model that does not read the words, or a broken checkpoint,
// falls far below them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <iostream>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace {

std::string Shell(const std::string& cmd, int* rc) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) {
    *rc = -1;
    return out;
  }
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  *rc = pclose(p);
  return out;
}

TEST(DefaultModel, ReadsHeldOutRemindersOnUnseenScenes) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("h2r-default-model-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::string bin = std::string(H2R_BIN_DIR) + "/h2r";
  int rc = 0;
  Shell(bin + " dataset --samples 120 --seed 9001 --split test --out " + dir.string() +
          " 2>/dev/null",
      &rc);
  ASSERT_EQ(rc, 0);
  const std::string out = Shell(bin + " eval --data " + dir.string() + " --split test --json", &rc);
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
