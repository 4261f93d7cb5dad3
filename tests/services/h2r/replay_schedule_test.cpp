// h2r replay's pacing: original gaps scaled by the rate, and a late message shifts the rest.
#include <gtest/gtest.h>

#include "recordings.h"

namespace h2r::front {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(ReplaySchedule, DueAtTheOriginalOffsetsScaledByTheRate) {
  ReplaySchedule normal(1.0);
  EXPECT_EQ(normal.Due(0, 5 * kMs), 5 * kMs);  // anchors at the first message
  EXPECT_EQ(normal.Due(3 * kMs, 99 * kMs), 8 * kMs);
  ReplaySchedule twice(2.0);
  EXPECT_EQ(twice.Due(0, 0), 0);
  EXPECT_EQ(twice.Due(4 * kMs, 0), 2 * kMs);
}

TEST(ReplaySchedule, ALateMessageMovesTheRestSoTheGapsStay) {
  ReplaySchedule s(1.0);
  const int64_t first = s.Due(0, 0);
  s.Sent(first, first);
  const int64_t second = s.Due(2 * kMs, 0);
  EXPECT_EQ(second, 2 * kMs);
  s.Sent(second, second + 3 * kMs);  // a 3 ms stall
  // The third keeps its 1 ms gap to the second as it went out, instead of going at once.
  const int64_t third = s.Due(3 * kMs, 0);
  EXPECT_EQ(third, 6 * kMs);
  s.Sent(third, third);
  EXPECT_EQ(s.Due(10 * kMs, 0), 13 * kMs);
}

TEST(ReplaySchedule, JitterBelowTheThresholdDoesNotDrift) {
  ReplaySchedule s(1.0);
  for (int k = 0; k < 1000; ++k) {
    const int64_t due = s.Due(k * kMs, 0);
    EXPECT_EQ(due, k * kMs);
    s.Sent(due, due + ReplaySchedule::kKeepGapsAfterNs);  // at the threshold: not late enough
  }
}

}  // namespace
}  // namespace h2r::front
