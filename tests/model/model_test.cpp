// Dataset format, checkpoint format, inference API and training (determinism, learning).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "model/checkpoint.h"
#include "model/dataset.h"
#include "model/model.h"
#include "model/synthetic.h"
#include "model/train.h"
#include "tests/support/process.h"

namespace h2r::model {
namespace {

std::string TempDir(const std::string& name) { return testing::TempPath("model", name).string(); }

TEST(Dataset, WriteReadRoundTrip) {
  const std::string dir = TempDir("dataset");
  SyntheticOptions so;
  so.count = 20;
  so.width = 80;  // resized to the 64x64 dataset frames on Add
  const auto samples = GenerateSynthetic(so);
  std::string error;
  auto w = DatasetWriter::Open(dir, {}, &error);
  ASSERT_NE(w, nullptr) << error;
  for (const auto& s : samples) ASSERT_TRUE(w->Add(s, &error)) << error;
  ASSERT_TRUE(w->Close(&error)) << error;
  auto r = DatasetReader::Open(dir, &error);
  ASSERT_NE(r, nullptr) << error;
  ASSERT_EQ(r->Samples().size(), samples.size());
  EXPECT_EQ(r->FrameWidth(), 64);
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& a = samples[i];
    const Sample& b = r->Samples()[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.text, b.text);
    EXPECT_EQ(a.mistake, b.mistake);
    EXPECT_EQ(a.focus_cells, b.focus_cells);
    EXPECT_EQ(a.correction, b.correction);
    EXPECT_EQ(a.family, b.family);
    EXPECT_EQ(a.split, b.split);
    EXPECT_EQ(b.frame, static_cast<int64_t>(i));
    std::vector<uint8_t> frame, expect;
    ASSERT_TRUE(r->Frame(b.frame, &frame, &error)) << error;
    ResizeRgb(a.rgb.data(), a.width, a.height, 64, 64, &expect);
    EXPECT_EQ(frame, expect);
  }
  std::filesystem::remove_all(dir);
}

TEST(Dataset, ReportsTheBadLineAndField) {
  const std::string dir = TempDir("badline");
  SyntheticOptions so;
  so.count = 3;
  std::string error;
  {
    auto w = DatasetWriter::Open(dir, {}, &error);
    for (const auto& s : GenerateSynthetic(so)) ASSERT_TRUE(w->Add(s, &error));
  }
  // Corrupt the mistake of line 2.
  std::ifstream in(dir + "/samples.jsonl");
  std::string l1, l2, l3;
  std::getline(in, l1);
  std::getline(in, l2);
  std::getline(in, l3);
  in.close();
  const size_t at = l2.find("\"mistake\":\"");
  ASSERT_NE(at, std::string::npos);
  l2.insert(at + 11, "very_");
  std::ofstream(dir + "/samples.jsonl") << l1 << "\n" << l2 << "\n" << l3 << "\n";
  EXPECT_EQ(DatasetReader::Open(dir, &error), nullptr);
  EXPECT_NE(error.find("samples.jsonl line 2: field \"mistake\": unknown value \"very_"),
            std::string::npos)
      << error;
  std::filesystem::remove_all(dir);
}

TEST(Dataset, RemapCellsBetweenGrids) {
  EXPECT_EQ(RemapCells({5}, 4, 4, 4, 4), (std::vector<uint32_t>{5}));
  // Cell (1, 1) of a 4x4 grid covers cells (2..3, 2..3) of an 8x8 grid.
  EXPECT_EQ(RemapCells({5}, 4, 4, 8, 8), (std::vector<uint32_t>{18, 19, 26, 27}));
  EXPECT_EQ(RemapCells({18, 19, 26, 27}, 8, 8, 4, 4), (std::vector<uint32_t>{5}));
}

Checkpoint TinyCheckpoint() {
  Checkpoint c;
  c.vocab = Vocabulary::Build({"no the blue cup", "grasp it from the top"});
  c.arch.vocab_size = c.vocab.Size();
  c.arch.hidden_dim = 8;
  c.arch.embed_dim = 4;
  c.arch.attention_dim = 6;
  c.arch.input_height = 16;
  c.arch.input_width = 24;
  c.arch.conv1_stride = 1;
  c.arch.conv1_channels = 3;
  c.arch.conv2_channels = 4;
  c.params.Init(c.arch, 3);
  c.notes = "tiny";
  return c;
}

TEST(Checkpoint, SaveLoadRoundTrip) {
  const std::string dir = TempDir("ckpt");
  std::filesystem::create_directories(dir);
  const Checkpoint c = TinyCheckpoint();
  std::string error;
  ASSERT_TRUE(SaveCheckpoint(dir + "/m.h2r", c, &error)) << error;
  Checkpoint back;
  uint64_t sum = 0;
  ASSERT_TRUE(LoadCheckpoint(dir + "/m.h2r", &back, &sum, &error)) << error;
  EXPECT_EQ(back.arch, c.arch);
  EXPECT_EQ(back.vocab.Words(), c.vocab.Words());
  EXPECT_EQ(back.notes, "tiny");
  EXPECT_EQ(back.format_version, kCheckpointVersion);
  std::vector<const Mat<float>*> a;
  c.params.ForEach([&](const char*, const Mat<float>& m) { a.push_back(&m); });
  size_t i = 0;
  back.params.ForEach([&](const char* name, const Mat<float>& m) {
    EXPECT_EQ(m, *a[i++]) << name;
  });
  uint64_t sum2 = 0;
  SerializeCheckpoint(back, &sum2);
  EXPECT_EQ(sum, sum2);
  std::filesystem::remove_all(dir);
}

// A target layer with its bilinear match (format 4): the match tensor comes back.
TEST(Checkpoint, BilinearTargetLayerRoundTrips) {
  Checkpoint c = TinyCheckpoint();
  c.arch.target_layer = 2;
  c.params.Init(c.arch, 3);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(-1, 1);
  for (Eigen::Index i = 0; i < c.params.a3_wb.size(); ++i) c.params.a3_wb.data()[i] = u(rng);
  ASSERT_EQ(c.params.a3_wb.rows(), c.arch.hidden_dim);
  Checkpoint back;
  std::string error;
  ASSERT_TRUE(ParseCheckpoint(SerializeCheckpoint(c), "m.h2r", &back, nullptr, &error)) << error;
  EXPECT_EQ(back.arch.target_layer, 2);
  EXPECT_EQ(back.params.a3_wb, c.params.a3_wb);
}

TEST(Checkpoint, RefusesCorruptionWithTheField) {
  const std::string bytes = SerializeCheckpoint(TinyCheckpoint());
  Checkpoint out;
  std::string error;
  // A flipped payload byte.
  std::string bad = bytes;
  bad[bytes.size() / 2] ^= 0x40;
  EXPECT_FALSE(ParseCheckpoint(bad, "m.h2r", &out, nullptr, &error));
  EXPECT_NE(error.find("m.h2r: field \"checksum\": expected"), std::string::npos) << error;
  // Another format version.
  bad = bytes;
  bad[8] = 7;
  EXPECT_FALSE(ParseCheckpoint(bad, "m.h2r", &out, nullptr, &error));
  EXPECT_NE(error.find("field \"format_version\": expected 1 to 4, found 7"), std::string::npos)
      << error;
  // Not a model at all, and a truncated one.
  EXPECT_FALSE(ParseCheckpoint("hello world, this is text", "x", &out, nullptr, &error));
  EXPECT_NE(error.find("field \"magic\""), std::string::npos) << error;
  EXPECT_FALSE(ParseCheckpoint(bytes.substr(0, bytes.size() - 100), "m.h2r", &out, nullptr,
                               &error));
  EXPECT_NE(error.find("field \"payload_size\""), std::string::npos) << error;
}

TEST(Checkpoint, RefusesTensorShapeMismatch) {
  Checkpoint c = TinyCheckpoint();
  c.params.conv2_w.setZero(5, 4);  // inconsistent with conv1_channels = 3
  Checkpoint out;
  std::string error;
  EXPECT_FALSE(ParseCheckpoint(SerializeCheckpoint(c), "m.h2r", &out, nullptr, &error));
  EXPECT_NE(error.find("tensor \"conv2_w\": expected shape 27x4, found 5x4"), std::string::npos)
      << error;
}

TEST(ModelApi, EncodeFeaturesFuseShapesAndStatuses) {
  auto model = Model::FromCheckpoint(TinyCheckpoint(), nullptr);
  const Encoding e = model->Encode("No, the bleu cup!");
  ASSERT_EQ(e.status, Status::kOk) << e.detail;
  EXPECT_EQ(e.tokens, (std::vector<std::string>{"no", "the", "bleu", "cup"}));
  ASSERT_EQ(e.unknown_words.size(), 1u);
  EXPECT_EQ(e.unknown_words[0].mapped_to, "blue");
  EXPECT_EQ(e.question.size(), 8u);
  std::vector<uint8_t> frame(40 * 30 * 3, 128);
  const RegionFeatures f = model->Features(frame.data(), 40, 30);
  ASSERT_EQ(f.status, Status::kOk);
  EXPECT_EQ(f.grid_cols, 3);
  EXPECT_EQ(f.grid_rows, 2);
  EXPECT_EQ(f.values.size(), 6u * 8u);
  const Fusion fu = model->Fuse(e, f);
  ASSERT_EQ(fu.status, Status::kOk) << fu.detail;
  EXPECT_EQ(fu.attention2.size(), 6u);
  double sum = 0;
  for (float p : fu.attention2) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_EQ(fu.mistake_probs.size(), 5u);
  EXPECT_EQ(fu.correction_probs.size(), 6u);
  EXPECT_EQ(fu.argument_probs.size(), static_cast<size_t>(kNumArguments));
  EXPECT_LT(fu.peak_cell, 6u);
  const auto ranked = RankCorrections(fu, 100);
  ASSERT_EQ(ranked.size(), 14u);  // none, retarget, hold: 1 each; 2 actions; 3 grasps; 6 relations
  double total = 0;
  for (const auto& r : ranked) total += r.probability;
  EXPECT_NEAR(total, 1.0, 1e-5);
  EXPECT_GE(ranked[0].probability, ranked[1].probability);
  // Bad inputs come back as statuses.
  EXPECT_EQ(model->Encode("").status, Status::kEmpty);
  EXPECT_EQ(model->Fuse(model->Encode("   "), f).status, Status::kEmpty);
  EXPECT_EQ(model->Features(nullptr, 10, 10).status, Status::kNoImage);
  EXPECT_EQ(model->Fuse(e, model->Features(nullptr, 0, 0)).status, Status::kNoImage);
  RegionFeatures wrong = f;
  wrong.dim = 3;
  EXPECT_EQ(model->Fuse(e, wrong).status, Status::kUpstreamError);
  EXPECT_EQ(model->Version().rfind("h2r-at-v" + std::to_string(kCheckpointVersion) + "-", 0), 0u);
}

std::vector<LabelledFrame> Frames(const std::vector<Sample>& samples, const std::string& split) {
  std::vector<LabelledFrame> out;
  for (const auto& s : samples) {
    if (split == "all" || s.split == split) out.push_back({&s, s.rgb.data(), s.width, s.height});
  }
  return out;
}

// A model small enough to train in well under a second, single-threaded and quiet.
TrainOptions TinyTraining(int epochs) {
  TrainOptions o;
  o.arch.hidden_dim = 16;
  o.arch.attention_dim = 16;
  o.arch.conv1_channels = 4;
  o.arch.conv2_channels = 8;
  o.epochs = epochs;
  o.batch_size = 8;
  o.progress = false;
  o.threads = 1;
  return o;
}

TEST(Train, DeterministicWhateverTheThreadCount) {
  SyntheticOptions so;
  so.count = 40;
  const auto samples = GenerateSynthetic(so);
  const auto frames = Frames(samples, "all");
  TrainOptions o = TinyTraining(2);
  const Checkpoint a = Train(frames, {}, o, nullptr);
  o.threads = 3;
  const Checkpoint b = Train(frames, {}, o, nullptr);
  o.seed = 2;
  const Checkpoint c = Train(frames, {}, o, nullptr);
  EXPECT_EQ(SerializeCheckpoint(a), SerializeCheckpoint(b));
  EXPECT_NE(SerializeCheckpoint(a), SerializeCheckpoint(c));
}

// `h2r train --data A --data B` trains on both, as one dataset holding A's samples then B's.
TEST(Train, SeveralDatasetsTrainAsTheirConcatenation) {
  SyntheticOptions so;
  so.count = 40;
  const auto samples = GenerateSynthetic(so);
  const std::string a = TempDir("part_a"), b = TempDir("part_b"), both = TempDir("both");
  std::string error;
  auto write = [&](const std::string& dir, size_t from, size_t to) {
    auto w = DatasetWriter::Open(dir, {}, &error);
    ASSERT_NE(w, nullptr) << error;
    for (size_t i = from; i < to; ++i) ASSERT_TRUE(w->Add(samples[i], &error)) << error;
    ASSERT_TRUE(w->Close(&error)) << error;
  };
  write(a, 0, 25);
  write(b, 25, samples.size());
  write(both, 0, samples.size());
  size_t train_samples = 0;
  for (const Sample& s : samples) train_samples += s.split == "train";
  const TrainOptions o = TinyTraining(1);
  std::ostringstream out_two, err_two, out_one, err_one;
  ASSERT_EQ(TrainMain({a, b}, a + "/two.ckpt", o, out_two, err_two), 0) << err_two.str();
  EXPECT_NE(err_two.str().find(std::to_string(train_samples) + " train"), std::string::npos)
      << err_two.str();
  EXPECT_NE(err_two.str().find(a + ", " + b), std::string::npos) << err_two.str();
  ASSERT_EQ(TrainMain({both}, a + "/one.ckpt", o, out_one, err_one), 0) << err_one.str();
  // The same samples in the same order train the same weights: the same scores. (The model
  // version hashes the whole file, whose notes also hold the training time.)
  const auto scores = [](const std::string& json) { return json.substr(json.find("\"val\"")); };
  EXPECT_EQ(scores(out_two.str()), scores(out_one.str()));
  std::ostringstream out_bad, err_bad;
  EXPECT_EQ(TrainMain({a, a + "/missing"}, a + "/bad.ckpt", o, out_bad, err_bad), 2);
  EXPECT_NE(err_bad.str().find("missing"), std::string::npos) << err_bad.str();
  for (const std::string& d : {a, b, both}) std::filesystem::remove_all(d);
}

// `h2r eval --misses FILE`: one JSON line for each sample that failed a check, naming the
// checks; as many attention failures as the attention accuracy leaves.
TEST(Train, EvalWritesEverySampleThatFailedACheck) {
  SyntheticOptions so;
  so.count = 60;
  const auto samples = GenerateSynthetic(so);
  const std::string dir = TempDir("misses");
  std::string error;
  {
    auto w = DatasetWriter::Open(dir, {}, &error);
    ASSERT_NE(w, nullptr) << error;
    for (const Sample& s : samples) ASSERT_TRUE(w->Add(s, &error)) << error;
    ASSERT_TRUE(w->Close(&error)) << error;
  }
  const Checkpoint ck = Train(Frames(samples, "train"), {}, TinyTraining(1), nullptr);
  ASSERT_TRUE(SaveCheckpoint(dir + "/m.ckpt", ck, &error)) << error;
  std::ostringstream out, err;
  ASSERT_EQ(EvalMain(dir + "/m.ckpt", dir, "all", out, err, dir + "/misses.jsonl"), 0)
      << err.str();
  const auto metrics = nlohmann::json::parse(out.str());
  std::ifstream in(dir + "/misses.jsonl");
  std::string line;
  int lines = 0, attention = 0;
  std::set<std::string> ids;
  for (const Sample& s : samples) ids.insert(s.id);
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    ++lines;
    EXPECT_TRUE(ids.contains(j.at("id").get<std::string>())) << line;
    ASSERT_FALSE(j.at("failed").empty()) << line;
    for (const auto& f : j.at("failed")) attention += f == "attention";
  }
  // A tiny model after one epoch misses some, and the file says which.
  EXPECT_GT(lines, 0);
  int with_focus = 0;
  for (const Sample& s : samples) with_focus += !s.focus_cells.empty();
  EXPECT_NEAR(1.0 - double(attention) / with_focus, metrics.at("attention_accuracy").get<double>(),
              1e-3);
  // A path that cannot be written is an error, not silence.
  std::ostringstream out2, err2;
  EXPECT_EQ(EvalMain(dir + "/m.ckpt", dir, "all", out2, err2, dir + "/no/such/dir/m.jsonl"), 1);
  EXPECT_NE(err2.str().find("cannot write"), std::string::npos) << err2.str();
  std::filesystem::remove_all(dir);
}

// On synthetic scenes the attention must learn to follow colour and position words: after a
// short training the peak of attention 2 lands on the named object far more often than chance.
TEST(Train, AttentionLearnsFromWordsOnSyntheticScenes) {
  SyntheticOptions so;
  so.count = 1200;
  so.seed = 5;
  const auto samples = GenerateSynthetic(so);
  TrainOptions o;
  o.epochs = 4;
  o.progress = false;
  const Checkpoint ck = Train(Frames(samples, "train"), {}, o, nullptr);
  const auto model = Model::FromCheckpoint(ck, nullptr);
  const auto val = Frames(samples, "val");
  ASSERT_GT(val.size(), 50u);
  const Metrics m = Evaluate(*model, val);
  // Chance: the mean fraction of the 64 cells that are focus cells.
  double chance = 0;
  for (const auto& f : val) chance += double(f.sample->focus_cells.size()) / 64.0;
  chance /= double(val.size());
  EXPECT_LT(chance, 0.06);
  EXPECT_GT(m.attention_accuracy, 5 * chance) << m.ToJson();
  EXPECT_GT(m.mistake_type_accuracy, 0.9) << m.ToJson();
}

}  // namespace
}  // namespace h2r::model
