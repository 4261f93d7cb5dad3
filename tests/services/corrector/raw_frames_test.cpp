// The corrector's undecoded frames: the frame an attention map names is there whenever the
// core, fed every frame, would have held it, and taken once.
#include <gtest/gtest.h>

#include <vector>

#include "corrector_core.h"
#include "raw_frames.h"

namespace h2r::corrector {
namespace {

constexpr int64_t kPeriodNs = 66'666'667;

std::vector<uint8_t> Bytes(int64_t t) { return {static_cast<uint8_t>(t % 251), 1, 2}; }

TEST(RawFrames, KeepsTheLastSecondsAndGivesTheNamedFrameOnce) {
  RawFrames raw;
  for (int k = 0; k <= 60; ++k) raw.Add("e1", k * kPeriodNs, 100 + k, Bytes(k * kPeriodNs));
  // 4 s of frames at 15 Hz: those within kHistoryNs (2 s) of the newest stay.
  const int64_t newest = 60 * kPeriodNs;
  size_t kept = 0;
  for (int k = 0; k <= 60; ++k) kept += k * kPeriodNs >= newest - CorrectorCore::kHistoryNs;
  EXPECT_EQ(raw.size("e1"), kept);
  EXPECT_FALSE(raw.Take("e1", 10 * kPeriodNs, 110)) << "4 s old: gone";
  EXPECT_FALSE(raw.Take("e1", 50 * kPeriodNs, 111)) << "the stamp and world_seq must both match";
  EXPECT_FALSE(raw.Take("e2", 50 * kPeriodNs, 150)) << "another episode";
  const auto frame = raw.Take("e1", 50 * kPeriodNs, 150);
  ASSERT_TRUE(frame);
  EXPECT_EQ(*frame, Bytes(50 * kPeriodNs));
  EXPECT_FALSE(raw.Take("e1", 50 * kPeriodNs, 150)) << "taken";
  EXPECT_EQ(raw.size("e1"), kept - 1);
}

TEST(RawFrames, AnOlderFrameStartsAfreshAndForgetClears) {
  RawFrames raw;
  raw.Add("e1", 5 * kPeriodNs, 5, Bytes(5));
  raw.Add("e1", 6 * kPeriodNs, 6, Bytes(6));
  raw.Add("e1", 1 * kPeriodNs, 1, Bytes(1));  // the episode restarted
  EXPECT_EQ(raw.size("e1"), 1u);
  EXPECT_FALSE(raw.Take("e1", 6 * kPeriodNs, 6));
  EXPECT_TRUE(raw.Take("e1", 1 * kPeriodNs, 1));
  raw.Add("e1", 2 * kPeriodNs, 2, Bytes(2));
  raw.Forget("e1");
  EXPECT_EQ(raw.size("e1"), 0u);
  EXPECT_FALSE(raw.Take("e1", 2 * kPeriodNs, 2));
}

}  // namespace
}  // namespace h2r::corrector
