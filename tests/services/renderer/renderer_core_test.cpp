// Which world states become frames: the frame clock per episode, and the shards several
// renderers split the episodes into (h2r study --simulators N).
#include "renderer_core.h"

#include <gtest/gtest.h>

#include <string>

namespace h2r::renderer {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(RendererCore, DrawsTheFirstStateAtOrPastEachFrameTime) {
  RendererCore core(Config{});  // 15 Hz: a frame every 66.667 ms
  int drawn = 0;
  for (int64_t t = 0; t <= 1000 * kMs; t += 10 * kMs) drawn += core.Due("e", t);
  EXPECT_EQ(drawn, 15);  // 0, 70, 140, ... 980 ms (the state at or past each frame time)
  EXPECT_EQ(core.skipped(), 0u);
  EXPECT_FALSE(core.Due("e", 990 * kMs));
  EXPECT_TRUE(core.Due("e", 1300 * kMs));  // a gap of several frame times: drawn, and counted
  EXPECT_EQ(core.skipped(), 4u);  // the frame times 1000, 1067, 1133 and 1200 ms
}

TEST(RendererCore, ShardsSplitTheEpisodesAndTogetherDrawEachOnce) {
  Config c;
  c.shards = 3;
  std::vector<RendererCore> shards;
  for (int k = 0; k < 3; ++k) {
    c.shard = k;
    shards.emplace_back(c);
  }
  int per_shard[3] = {0, 0, 0};
  for (int i = 0; i < 300; ++i) {
    const std::string id = "study-p" + std::to_string(i) + "-case" + std::to_string(i % 8);
    int owners = 0;
    for (int k = 0; k < 3; ++k) {
      if (shards[k].Mine(id)) {
        ++owners;
        ++per_shard[k];
        EXPECT_TRUE(shards[k].Due(id, 0));
      } else {
        EXPECT_FALSE(shards[k].Due(id, 0)) << "shard " << k << " drew another's episode";
      }
    }
    EXPECT_EQ(owners, 1) << id;
  }
  for (int k = 0; k < 3; ++k) EXPECT_GT(per_shard[k], 60) << "shard " << k;  // about 100 each
  // The split is a fixed hash of the id: the same on every machine and run.
  c.shard = 0;
  EXPECT_EQ(RendererCore(c).Mine("study-p0-case0"), shards[0].Mine("study-p0-case0"));
  EXPECT_TRUE(RendererCore(Config{}).Mine("anything"));  // one shard draws everything
}

TEST(RendererCore, ShardTextIsKOfN) {
  int k = -1, n = -1;
  std::string error;
  ASSERT_TRUE(ParseShard("1/2", &k, &n, &error)) << error;
  EXPECT_EQ(k, 1);
  EXPECT_EQ(n, 2);
  for (const char* bad : {"2/2", "-1/2", "0/0", "1", "1/2x", "a/b", "0/65", ""}) {
    EXPECT_FALSE(ParseShard(bad, &k, &n, &error)) << bad;
    EXPECT_NE(error.find("--shard"), std::string::npos) << bad;
  }
}

}  // namespace
}  // namespace h2r::renderer
