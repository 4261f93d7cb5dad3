// The outcome grid on a subset of seeds (the full 20-seed grid: h2r-bench-sim --grid):
// every mistake fails with its own reason when uncorrected, the oracle's correction repairs
// it, and the mistake-free task succeeds.
#include <map>

#include <gtest/gtest.h>

#include "sim/offline.h"

namespace h2r::sim {
namespace {

constexpr int kSeeds = 5;

std::string ExpectedReason(Scenario sc, Mistake m) {
  switch (m) {
    case Mistake::kWrongAction: return "pushed";
    case Mistake::kWrongRegion: return "wrong_object";
    case Mistake::kWrongPose: return sc == Scenario::kKitchen ? "tipped" : "dropped";
    case Mistake::kWrongSpatialRelation: return "wrong_place";
    case Mistake::kNone: return "success";
  }
  return "";
}

class Grid : public ::testing::TestWithParam<std::tuple<Scenario, Mistake>> {};

TEST_P(Grid, RatesOverSeeds) {
  const auto [sc, m] = GetParam();
  int uncorrected_right = 0, repaired = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    EpisodeConfig c;
    c.scenario = sc;
    c.mistake = m;
    c.seed = seed;
    const OfflineResult plain = RunOffline(c, false);
    if (m == Mistake::kNone) {
      EXPECT_TRUE(plain.success) << "seed " << seed << ": " << plain.reason << " " << plain.detail;
      uncorrected_right += plain.success ? 1 : 0;
      continue;
    }
    EXPECT_EQ(plain.reason, ExpectedReason(sc, m)) << "seed " << seed << ": " << plain.detail;
    uncorrected_right += !plain.success && plain.reason == ExpectedReason(sc, m) ? 1 : 0;
    const OfflineResult fixed = RunOffline(c, true);
    EXPECT_TRUE(fixed.success) << "seed " << seed << ": " << fixed.reason << " " << fixed.detail;
    EXPECT_TRUE(fixed.correction_applied) << fixed.correction_error;
    repaired += fixed.success ? 1 : 0;
  }
  const double need = m == Mistake::kNone ? 0.98 : 0.95;
  EXPECT_GE(uncorrected_right, need * kSeeds);
  if (m != Mistake::kNone) {
    EXPECT_GE(repaired, 0.95 * kSeeds);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Sim, Grid,
    ::testing::Combine(::testing::Values(Scenario::kKitchen, Scenario::kFactory),
                       ::testing::Values(Mistake::kNone, Mistake::kWrongAction,
                                         Mistake::kWrongRegion, Mistake::kWrongPose,
                                         Mistake::kWrongSpatialRelation)),
    [](const auto& info) {
      return std::string(Name(std::get<0>(info.param))) + "_" +
             std::string(Name(std::get<1>(info.param)));
    });

}  // namespace
}  // namespace h2r::sim
