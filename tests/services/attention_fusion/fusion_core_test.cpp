// Which camera frame the fusion lays a reminder over: the frame the person saw, the newest at
// or before frames_behind (2) periods before the alert, the same whether or not newer frames
// have arrived (so one host and three give the same decisions); waited for when missing,
// never a frame after the alert, and never waiting forever.
#include <gtest/gtest.h>

#include <memory>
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

}  // namespace
}  // namespace h2r
