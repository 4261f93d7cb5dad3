// Which camera frame the fusion lays a reminder over: the frame the person saw, the newest at
// or before frames_behind (2) periods before the alert, the same whether or not newer frames
// have arrived (so one host and three give the same decisions); waited for when missing,
// never a frame after the alert, and never waiting forever.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

#include "encoder_core.h"
#include "fusion_core.h"
#include "../default_model.h"
#include "model/model.h"

namespace h2r {
namespace {

constexpr int64_t kPeriodNs = 66'666'667;  // 15 Hz, fusion::Config's default frame period
constexpr int64_t kAlertNs = 10'000'000'000;

class FrameChoice : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = test_support::LoadDefaultModel().release();
    ASSERT_NE(model_, nullptr);
    encoder::EncoderCore enc(model_, "h2r-language-encoder@test");
    Reminder r;
    r.episode_id = "e1";
    r.sim_time_ns = kAlertNs;
    r.text = "no, the other cup";
    r.published_wall_ns = 1;
    encoding_ = new ReminderEncoding(enc.Encode(r));
    ASSERT_EQ(encoding_->status, Status::kOk) << encoding_->status_detail;
  }
  static void TearDownTestSuite() {
    delete model_;
    delete encoding_;
  }

  static CameraImage Frame(int64_t sim_time_ns) {
    CameraImage img;
    img.episode_id = "e1";
    img.camera = "robot";
    img.sim_time_ns = sim_time_ns;
    img.world_seq = static_cast<uint64_t>(sim_time_ns / 1'000'000);
    img.width = 64;
    img.height = 48;
    img.encoding = "rgb8";
    img.data.assign(64 * 48 * 3, 90);
    return img;
  }

  static inline model::Model* model_ = nullptr;
  static inline ReminderEncoding* encoding_ = nullptr;
  fusion::FusionCore fusion_{model_, "h2r-attention-fusion@test"};
};

TEST_F(FrameChoice, TheFrameThePersonSawAnswersAtOnce) {
  for (int k = 4; k >= 1; --k) fusion_.OnImage(Frame(kAlertNs - k * kPeriodNs));
  const auto m = fusion_.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(m.has_value()) << "the frame two periods before the alert is there";
  EXPECT_EQ(m->status, Status::kOk) << m->status_detail;
  EXPECT_EQ(m->image_sim_time_ns, kAlertNs - 2 * kPeriodNs)
      << "the same frame whether or not the newer ones have arrived yet";
}

TEST_F(FrameChoice, NeverANewerFrameThanThePersonSaw) {
  fusion_.OnImage(Frame(kAlertNs - 5 * kPeriodNs / 2));
  fusion_.OnImage(Frame(kAlertNs - 3 * kPeriodNs / 2));
  const auto m = fusion_.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(m.has_value()) << "a later frame came, so the earlier one is final";
  EXPECT_EQ(m->image_sim_time_ns, kAlertNs - 5 * kPeriodNs / 2);
}

TEST_F(FrameChoice, AMissingFrameIsWaitedFor) {
  fusion_.OnImage(Frame(kAlertNs - 4 * kPeriodNs));
  EXPECT_FALSE(fusion_.OnEncoding(*encoding_, 0).has_value())
      << "the newest frame is 4 periods old: the frame of 2 periods before is still due";
  EXPECT_TRUE(fusion_.Poll(1'000'000).empty());
  fusion_.OnImage(Frame(kAlertNs - 2 * kPeriodNs));
  const auto ready = fusion_.Poll(2'000'000);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].image_sim_time_ns, kAlertNs - 2 * kPeriodNs);
  EXPECT_TRUE(fusion_.Poll(3'000'000).empty()) << "answered once";
}

TEST_F(FrameChoice, WaitEndsWithTheNewestFrame) {
  fusion_.OnImage(Frame(kAlertNs - 4 * kPeriodNs));
  ASSERT_FALSE(fusion_.OnEncoding(*encoding_, 0).has_value());
  const auto wait_ns = static_cast<int64_t>(fusion::Config{}.frame_wait_s * 1e9);
  EXPECT_TRUE(fusion_.Poll(wait_ns - 1).empty());
  const auto ready = fusion_.Poll(wait_ns);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].status, Status::kOk);
  EXPECT_EQ(ready[0].image_sim_time_ns, kAlertNs - 4 * kPeriodNs);
}

TEST_F(FrameChoice, AnEarlyAlertTakesItsFirstFrame) {
  fusion_.OnImage(Frame(kAlertNs - kPeriodNs));
  fusion_.OnImage(Frame(kAlertNs));
  const auto m = fusion_.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->image_sim_time_ns, kAlertNs - kPeriodNs);
}

TEST_F(FrameChoice, NoFrameAtAllSaysSo) {
  fusion_.OnImage(Frame(kAlertNs + kPeriodNs));
  const auto m = fusion_.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(m.has_value()) << "a frame after the alert came: no earlier one will";
  EXPECT_EQ(m->status, Status::kNoImage);
  EXPECT_FALSE(m->status_detail.empty());
}

// Lockstep keeps the frames' pixels and computes the features of the frame an alert picks
// alone: the same frame and the same map, bit for bit, as features computed on arrival.
TEST_F(FrameChoice, FeaturesOnDemandGiveTheSameMap) {
  fusion::Config lazy_config;
  lazy_config.features_on_demand = true;
  fusion::FusionCore lazy(model_, "h2r-attention-fusion@test", lazy_config);
  std::mt19937 rng(21);
  std::uniform_int_distribution<int> byte(0, 255);
  auto noisy = [&](int64_t t) {
    CameraImage img = Frame(t);
    for (uint8_t& b : img.data) b = static_cast<uint8_t>(byte(rng));
    return img;
  };
  auto expect_same = [](const AttentionMap& a, const AttentionMap& b) {
    EXPECT_EQ(a.status, b.status) << b.status_detail;
    EXPECT_EQ(a.status_detail, b.status_detail);
    EXPECT_EQ(a.image_sim_time_ns, b.image_sim_time_ns);
    EXPECT_EQ(a.image_world_seq, b.image_world_seq);
    EXPECT_EQ(a.grid_cols, b.grid_cols);
    EXPECT_EQ(a.grid_rows, b.grid_rows);
    EXPECT_EQ(a.peak_cell, b.peak_cell);
    EXPECT_EQ(a.attention1, b.attention1);
    EXPECT_EQ(a.attention2, b.attention2);
    EXPECT_EQ(a.target_attention, b.target_attention);
    EXPECT_EQ(a.mistake_probs, b.mistake_probs);
    EXPECT_EQ(a.correction_probs, b.correction_probs);
    EXPECT_EQ(a.argument_probs, b.argument_probs);
    EXPECT_EQ(a.fused, b.fused);
  };
  // Answered at once: the frame of two periods before among different ones.
  for (int k = 5; k >= 0; --k) {
    const CameraImage img = noisy(kAlertNs - k * kPeriodNs);
    fusion_.OnImage(img);
    lazy.OnImage(img);
  }
  const auto eager_map = fusion_.OnEncoding(*encoding_, 0);
  const auto lazy_map = lazy.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(eager_map && lazy_map);
  ASSERT_EQ(eager_map->status, Status::kOk) << eager_map->status_detail;
  EXPECT_EQ(lazy_map->image_sim_time_ns, kAlertNs - 2 * kPeriodNs);
  expect_same(*eager_map, *lazy_map);
  ASSERT_FALSE(lazy_map->attention2.empty());
  // Another frame's features give another map: the comparison above can tell frames apart.
  fusion::FusionCore other(model_, "h2r-attention-fusion@test", lazy_config);
  other.OnImage(noisy(kAlertNs - 2 * kPeriodNs));
  const auto other_map = other.OnEncoding(*encoding_, 0);
  ASSERT_TRUE(other_map);
  EXPECT_NE(other_map->attention1, lazy_map->attention1);

  // Waited for, then answered from Poll; and a frame that is not rgb8 says so in both.
  ReminderEncoding later = *encoding_;
  later.episode_id = "e2";
  for (int k = 4; k >= 3; --k) {
    CameraImage img = noisy(kAlertNs - k * kPeriodNs);
    img.episode_id = "e2";
    fusion_.OnImage(img);
    lazy.OnImage(img);
  }
  ASSERT_FALSE(fusion_.OnEncoding(later, 0).has_value());
  ASSERT_FALSE(lazy.OnEncoding(later, 0).has_value());
  CameraImage img = noisy(kAlertNs - 2 * kPeriodNs);
  img.episode_id = "e2";
  fusion_.OnImage(img);
  lazy.OnImage(std::move(img));
  const auto eager_ready = fusion_.Poll(1);
  const auto lazy_ready = lazy.Poll(1);
  ASSERT_EQ(eager_ready.size(), 1u);
  ASSERT_EQ(lazy_ready.size(), 1u);
  EXPECT_EQ(lazy_ready[0].image_sim_time_ns, kAlertNs - 2 * kPeriodNs);
  expect_same(eager_ready[0], lazy_ready[0]);

  later.episode_id = "e3";
  CameraImage jpeg = Frame(kAlertNs - 2 * kPeriodNs);
  jpeg.episode_id = "e3";
  jpeg.encoding = "jpeg";
  fusion_.OnImage(jpeg);
  lazy.OnImage(jpeg);
  const auto eager_bad = fusion_.OnEncoding(later, 0);
  const auto lazy_bad = lazy.OnEncoding(later, 0);
  ASSERT_TRUE(eager_bad && lazy_bad);
  EXPECT_EQ(lazy_bad->status, Status::kNoImage);
  expect_same(*eager_bad, *lazy_bad);
}

}  // namespace
}  // namespace h2r
