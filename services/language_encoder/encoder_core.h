// h2r-language-encoder's core: a reminder's words to the question vector of the model.
//
// Reads:  Reminder.
// Writes: ReminderEncoding (tokens, unknown words and their mapping, the question vector,
//         a status that says why a bad reminder cannot be used).
//
// Two implementations of the same contract, so that one can be swapped for the other while
// the rest of the system runs (README, "Swapping one service"):
//   lstm  the H2R-AT model's embeddings and LSTM (the default);
//   bow   a bag of words: the same input checks, tokeniser and unknown-word mapping as the
//         model, then a linear map from word and word-pair frequencies to the question vector.
//         The map is a ridge regression onto the LSTM's own question vectors of reminders
//         written by the project's reminder generator (participant/reminders.h), so
//         the unchanged attention fusion, which holds the checkpoint's attention weights, can
//         use its output. It is fitted when the encoder starts, deterministically from a seed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "messages.h"
#include "model/model.h"

namespace h2r::encoder {

// How the bag-of-words map is fitted.
struct BowFitOptions {
  int layouts = 150;          // scenes per scenario drawn for the fit
  int writers = 3;            // reminders per (scene, mistake), each by another writer
  int max_bigrams = 400;      // most frequent word pairs kept as features
  double ridge = 1e-3;        // L2 penalty (times the number of samples)
  uint64_t seed = 1;
};

// What the fit achieved, on the fit's reminders and on held-out ones (the test split's
// paraphrase families, unseen by the fit).
struct BowFitReport {
  int samples = 0, held_out = 0, features = 0;
  double r2_fit = 0, r2_held_out = 0;  // 1 - residual / total sum of squares
  double cosine_held_out = 0;          // mean cosine of BoW and LSTM question vectors
  double seconds = 0;
};

class BowEncoder final {
 public:
  // Fits the map against `model` (which must outlive the encoder). Null with *error when the
  // generator cannot make reminders or the model has no text side.
  static std::unique_ptr<BowEncoder> Fit(const model::Model& model, const BowFitOptions& options,
                                         BowFitReport* report, std::string* error);

  // The same checks, tokens and unknown-word mapping as model::Model::Encode; the question
  // vector from the bag of words.
  model::Encoding Encode(std::string_view text) const;
  // "bow-<16 hex digits of the fitted weights>-<model version>".
  const std::string& Version() const { return version_; }

 private:
  BowEncoder(const model::Model& model) : model_(model) {}
  // Sparse features of a token id sequence: (index, value) pairs, the bias last.
  std::vector<std::pair<int, float>> Features(const std::vector<int>& ids) const;

  const model::Model& model_;
  int vocab_ = 0, hidden_ = 0, features_ = 0;
  std::unordered_map<uint64_t, int> bigrams_;  // (id_a << 32 | id_b) -> feature index
  std::vector<float> weights_;                 // (features_, hidden_) row-major
  std::string version_;
};

class EncoderCore final {
 public:
  // `model` may be null: then every encoding says STATUS_NO_MODEL. `served_by` names this
  // service and its version ("h2r-language-encoder@0.1.0+abc"). With `bow` the question
  // vectors come from it (model_version names it), else from the model's LSTM.
  EncoderCore(const model::Model* model, std::string served_by, const BowEncoder* bow = nullptr)
      : model_(model), bow_(bow), served_by_(std::move(served_by)) {}

  ReminderEncoding Encode(const Reminder& reminder) const;

 private:
  const model::Model* model_;
  const BowEncoder* bow_;
  std::string served_by_;
};

}  // namespace h2r::encoder
