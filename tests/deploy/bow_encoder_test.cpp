// The bag-of-words encoder: fitted to the default model's LSTM on generated reminders, it
// gives question vectors close to the LSTM's, runs the model's input checks and mapping, and
// is the same for the same seed.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "encoder_core.h"

namespace {

using namespace h2r;

const std::string kModel = std::string(H2R_SOURCE_DIR) + "/model/default/h2r-at.ckpt";

class BowEncoderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string error;
    model_ = model::Model::Load(kModel, &error).release();
    ASSERT_NE(model_, nullptr) << error;
    encoder::BowFitOptions o;
    o.layouts = 40;
    bow_ = encoder::BowEncoder::Fit(*model_, o, &report_, &error).release();
    ASSERT_NE(bow_, nullptr) << error;
  }
  static void TearDownTestSuite() {
    delete bow_;
    delete model_;
  }
  static model::Model* model_;
  static encoder::BowEncoder* bow_;
  static encoder::BowFitReport report_;
};
model::Model* BowEncoderTest::model_ = nullptr;
encoder::BowEncoder* BowEncoderTest::bow_ = nullptr;
encoder::BowFitReport BowEncoderTest::report_;

TEST_F(BowEncoderTest, FitComesCloseToTheLstm) {
  EXPECT_GT(report_.samples, 500);
  EXPECT_GT(report_.held_out, 100);
  EXPECT_GT(report_.features, model_->vocabulary().Size());
  // A linear bag of words cannot follow the LSTM exactly (word order), but must explain most
  // of its variance, also on paraphrase families the fit never saw.
  EXPECT_GT(report_.r2_fit, 0.6);
  EXPECT_GT(report_.r2_held_out, 0.4);
  EXPECT_GT(report_.cosine_held_out, 0.7);
  EXPECT_LE(report_.r2_fit, 1.0);
}

TEST_F(BowEncoderTest, SameChecksTokensAndShapeAsTheModel) {
  for (const char* text : {"no no, the other cup - the blue one on your left",
                           "careful, you're holding the gear by its teeth", "", "   ",
                           "asdfghjkl qwrtzp", "\xff\xfe broken"}) {
    const model::Encoding lstm = model_->Encode(text);
    const model::Encoding bow = bow_->Encode(text);
    EXPECT_EQ(bow.status, lstm.status) << text;
    EXPECT_EQ(bow.tokens, lstm.tokens) << text;
    EXPECT_EQ(bow.ids, lstm.ids) << text;
    EXPECT_EQ(bow.question.size(), lstm.question.size()) << text;
    for (float v : bow.question) EXPECT_TRUE(std::isfinite(v));
  }
  const model::Encoding a = bow_->Encode("put it to the left of the plate");
  const model::Encoding b = bow_->Encode("put it to the right of the plate");
  EXPECT_NE(a.question, b.question) << "different words, different question vectors";
}

TEST_F(BowEncoderTest, VersionNamesTheFitAndTheModel) {
  EXPECT_EQ(bow_->Version().rfind("bow-", 0), 0u) << bow_->Version();
  EXPECT_NE(bow_->Version().find(model_->Version()), std::string::npos) << bow_->Version();
  std::string error;
  encoder::BowFitOptions o;
  o.layouts = 40;
  auto again = encoder::BowEncoder::Fit(*model_, o, nullptr, &error);
  ASSERT_NE(again, nullptr) << error;
  EXPECT_EQ(again->Version(), bow_->Version()) << "same seed, same fit";
  o.seed = 2;
  auto other = encoder::BowEncoder::Fit(*model_, o, nullptr, &error);
  ASSERT_NE(other, nullptr) << error;
  EXPECT_NE(other->Version(), bow_->Version());
}

TEST_F(BowEncoderTest, CoreServesEitherEncoder) {
  Reminder r;
  r.episode_id = "e1";
  r.text = "stop, grab the red mug instead";
  const encoder::EncoderCore lstm(model_, "h2r-language-encoder@1");
  const encoder::EncoderCore bow(model_, "h2r-language-encoder@1+bow", bow_);
  const ReminderEncoding el = lstm.Encode(r), eb = bow.Encode(r);
  EXPECT_EQ(el.model_version, model_->Version());
  EXPECT_EQ(eb.model_version, bow_->Version());
  EXPECT_EQ(eb.served_by, "h2r-language-encoder@1+bow");
  EXPECT_EQ(eb.status, Status::kOk);
  EXPECT_EQ(eb.tokens, el.tokens);
  EXPECT_NE(eb.question, el.question);
}

}  // namespace
