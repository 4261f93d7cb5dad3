#include "encoder_core.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "model/checkpoint.h"
#include "participant/reminders.h"
#include "sim/episode.h"
#include "sim/scenario.h"

namespace h2r::encoder {
namespace {

constexpr Mistake kMistakes[] = {Mistake::kWrongAction, Mistake::kWrongRegion, Mistake::kWrongPose,
                                 Mistake::kWrongSpatialRelation};

uint64_t PairKey(int a, int b) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

// Reminders of the project's generator with the model's encodings of them (status OK only).
struct Sample {
  std::vector<int> ids;
  std::vector<float> question;
};

std::vector<Sample> Generate(const model::Model& model, const BowFitOptions& o,
                             participant::Split split, uint64_t seed, int layouts,
                             std::string* error) {
  std::vector<Sample> samples;
  std::mt19937_64 rng(seed);
  for (int i = 0; i < layouts; ++i) {
    for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
      const sim::Layout layout = sim::MakeLayout(scenario, rng() % 1000000007ull + 1);
      for (Mistake mistake : kMistakes) {
        const RobotPlan plan = sim::InitialPlan(layout, mistake);
        for (int w = 0; w < o.writers; ++w) {
          const auto style = participant::WritingStyle::FromSeed(rng());
          const participant::GeneratedReminder g =
              participant::GenerateReminder({layout, mistake, plan}, style, split, rng);
          if (!g.error.empty()) {
            if (error->empty()) *error = g.error;
            continue;
          }
          model::Encoding e = model.Encode(g.text);
          if (e.status != Status::kOk || e.question.empty()) continue;
          samples.push_back({std::move(e.ids), std::move(e.question)});
        }
      }
    }
  }
  return samples;
}

}  // namespace

std::vector<std::pair<int, float>> BowEncoder::Features(const std::vector<int>& ids) const {
  std::vector<std::pair<int, float>> f;
  if (!ids.empty()) {
    const float unit = 1.0f / static_cast<float>(ids.size());
    for (int id : ids) {
      if (id >= 0 && id < vocab_) f.emplace_back(id, unit);
    }
    const float pair_unit = ids.size() > 1 ? 1.0f / static_cast<float>(ids.size() - 1) : 0.0f;
    for (size_t i = 1; i < ids.size(); ++i) {
      auto it = bigrams_.find(PairKey(ids[i - 1], ids[i]));
      if (it != bigrams_.end()) f.emplace_back(it->second, pair_unit);
    }
  }
  f.emplace_back(features_ - 1, 1.0f);  // bias
  return f;
}

std::unique_ptr<BowEncoder> BowEncoder::Fit(const model::Model& model, const BowFitOptions& o,
                                            BowFitReport* report, std::string* error) {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<BowEncoder> bow(new BowEncoder(model));
  bow->vocab_ = model.vocabulary().Size();
  bow->hidden_ = model.arch().hidden_dim;
  if (bow->vocab_ < 3 || bow->hidden_ < 1) {
    *error = "the model has no vocabulary or text side";
    return nullptr;
  }
  std::string gen_error;
  const std::vector<Sample> fit =
      Generate(model, o, participant::Split::kTrain, o.seed, std::max(1, o.layouts), &gen_error);
  const std::vector<Sample> held =
      Generate(model, o, participant::Split::kTest, o.seed ^ 0x5bd1e995ull,
               std::max(1, o.layouts / 3), &gen_error);
  if (fit.size() < 10) {
    *error = "the reminder generator gave " + std::to_string(fit.size()) +
             " usable reminders to fit on" + (gen_error.empty() ? "" : " (" + gen_error + ")");
    return nullptr;
  }
  // Word pairs: the most frequent ones of the fit's reminders, ties by ids.
  std::unordered_map<uint64_t, int> counts;
  for (const Sample& s : fit) {
    for (size_t i = 1; i < s.ids.size(); ++i) ++counts[PairKey(s.ids[i - 1], s.ids[i])];
  }
  std::vector<std::pair<int, uint64_t>> ranked;
  for (const auto& [k, n] : counts) {
    if (n >= 3) ranked.emplace_back(-n, k);
  }
  std::sort(ranked.begin(), ranked.end());
  if (static_cast<int>(ranked.size()) > o.max_bigrams) ranked.resize(std::max(0, o.max_bigrams));
  int next = bow->vocab_;
  for (const auto& [n, k] : ranked) bow->bigrams_[k] = next++;
  bow->features_ = next + 1;

  // Ridge regression by the normal equations: (X'X + lambda N I) W = X'Y.
  const int F = bow->features_, H = bow->hidden_;
  Eigen::MatrixXd xtx = Eigen::MatrixXd::Zero(F, F);
  Eigen::MatrixXd xty = Eigen::MatrixXd::Zero(F, H);
  for (const Sample& s : fit) {
    const auto x = bow->Features(s.ids);
    for (const auto& [i, vi] : x) {
      for (const auto& [j, vj] : x) xtx(i, j) += double(vi) * vj;
      for (int h = 0; h < H; ++h) xty(i, h) += double(vi) * s.question[h];
    }
  }
  xtx.diagonal().array() += o.ridge * static_cast<double>(fit.size());
  const Eigen::MatrixXd w = xtx.ldlt().solve(xty);
  if (!w.allFinite()) {
    *error = "the ridge regression did not solve (non-finite weights)";
    return nullptr;
  }
  bow->weights_.resize(static_cast<size_t>(F) * H);
  for (int i = 0; i < F; ++i) {
    for (int h = 0; h < H; ++h) bow->weights_[static_cast<size_t>(i) * H + h] = float(w(i, h));
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx",
                static_cast<unsigned long long>(
                    model::Fnv1a64(bow->weights_.data(), bow->weights_.size() * sizeof(float))));
  bow->version_ = std::string("bow-") + hex + "-" + model.Version();

  // How close to the LSTM it comes.
  auto r2 = [&](const std::vector<Sample>& set, double* cosine) {
    if (set.empty()) return 0.0;
    std::vector<double> mean(H, 0.0);
    for (const Sample& s : set) {
      for (int h = 0; h < H; ++h) mean[h] += s.question[h] / double(set.size());
    }
    double res = 0, tot = 0, cos = 0;
    for (const Sample& s : set) {
      std::vector<float> q(H, 0.0f);
      for (const auto& [i, v] : bow->Features(s.ids)) {
        for (int h = 0; h < H; ++h) q[h] += v * bow->weights_[static_cast<size_t>(i) * H + h];
      }
      double dot = 0, na = 0, nb = 0;
      for (int h = 0; h < H; ++h) {
        res += (q[h] - s.question[h]) * (q[h] - s.question[h]);
        tot += (s.question[h] - mean[h]) * (s.question[h] - mean[h]);
        dot += q[h] * s.question[h];
        na += q[h] * q[h];
        nb += s.question[h] * s.question[h];
      }
      cos += na > 0 && nb > 0 ? dot / std::sqrt(na * nb) : 0.0;
    }
    if (cosine) *cosine = cos / double(set.size());
    return tot > 0 ? 1.0 - res / tot : 0.0;
  };
  if (report) {
    report->samples = static_cast<int>(fit.size());
    report->held_out = static_cast<int>(held.size());
    report->features = F;
    report->r2_fit = r2(fit, nullptr);
    report->r2_held_out = r2(held, &report->cosine_held_out);
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return bow;
}

model::Encoding BowEncoder::Encode(std::string_view text) const {
  model::Encoding e;
  const model::InputCheck check = model::CheckInput(text, model_.vocabulary(), model_.lexicon());
  e.status = check.status;
  e.detail = check.detail;
  if (check.status != Status::kOk) return e;
  model::MappedText mapped = model::MapToVocabulary(text, model_.vocabulary(), model_.lexicon(),
                                                      model_.neighbours());
  e.tokens = std::move(mapped.tokens);
  e.ids = std::move(mapped.ids);
  e.unknown_words = std::move(mapped.unknown);
  e.question.assign(static_cast<size_t>(hidden_), 0.0f);
  for (const auto& [i, v] : Features(e.ids)) {
    const float* row = &weights_[static_cast<size_t>(i) * hidden_];
    for (int h = 0; h < hidden_; ++h) e.question[h] += v * row[h];
  }
  return e;
}

ReminderEncoding EncoderCore::Encode(const Reminder& reminder) const {
  ReminderEncoding e;
  e.episode_id = reminder.episode_id;
  e.sim_time_ns = reminder.sim_time_ns;
  e.reminder_wall_ns = reminder.published_wall_ns;
  e.served_by = served_by_;
  if (!model_) {
    e.status = Status::kNoModel;
    e.status_detail = "no model loaded";
    e.model_version = "none";
    return e;
  }
  model::Encoding enc = bow_ ? bow_->Encode(reminder.text) : model_->Encode(reminder.text);
  e.status = enc.status;
  e.status_detail = enc.detail;
  e.tokens = std::move(enc.tokens);
  e.unknown_words = std::move(enc.unknown_words);
  e.question = std::move(enc.question);
  e.model_version = bow_ ? bow_->Version() : model_->Version();
  return e;
}

}  // namespace h2r::encoder
