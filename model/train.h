// Training and evaluation of the H2R-AT network.
//
// Training: Adam on minibatches, inverted dropout on the fused vector, global-norm gradient
// clipping, warm-up then cosine learning-rate decay. Deterministic by seed: each minibatch is
// cut into kShards fixed shards whose gradients are summed sample by sample in order and then
// reduced shard by shard in order, so the result does not depend on the thread count.
#pragma once

#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "model/checkpoint.h"
#include "model/dataset.h"
#include "model/model.h"

namespace h2r::model {

inline constexpr int kShards = 4;

struct TrainOptions {
  Architecture arch;          // vocab_size is set from the training text
  int epochs = 20;
  int batch_size = 32;
  double learning_rate = 3e-3;
  double final_lr_fraction = 0.05;  // cosine decay down to learning_rate * this
  int warmup_steps = 100;
  double beta1 = 0.9, beta2 = 0.999, adam_epsilon = 1e-8;
  double clip_norm = 5.0;     // global L2 norm of the minibatch gradient
  double dropout = 0.1;       // on the fused vector u_2
  double word_dropout = 0.1;  // each training token becomes <unk> with this probability: the
                              // held-out paraphrase families use words training never saw
                              // (12000 samples, 20 epochs: test attention 0.928 -> 0.963)
  uint64_t seed = 1;
  int threads = 2;            // worker threads over the shards of a minibatch
  int min_word_count = 1;     // vocabulary threshold
  LossWeights loss;
  int val_limit = 800;        // held-out samples scored after each epoch (0: none)
  bool progress = true;       // progress bar on the given stream
};

// One labelled frame: a sample and its pixels (not owned).
struct LabelledFrame {
  const Sample* sample = nullptr;
  const uint8_t* rgb = nullptr;
  int width = 0, height = 0;
};

// Attention and correction accuracy over the samples of one scenario and mistake type.
struct CaseMetrics {
  int samples = 0;
  double attention_accuracy = 0;
  double correction_accuracy = 0;
  double target_accuracy = 0;
};

// Held-out scores. Definitions (over samples with the relevant label):
//   attention_accuracy   the peak of attention map 2 lies in the sample's focus cells
//                        (remapped to the model grid); samples without focus cells skipped;
//   mistake_type_accuracy arg max of the mistake head equals the labelled mistake;
//   correction_accuracy  the top-1 RankCorrections choice has the labelled kind AND the
//                        labelled argument (ActionKind / GraspPose / Relation where the kind
//                        takes one) AND its cell (the attention peak) lies in the focus cells,
//                        i.e. the right correction applied to the right object or place;
//   mean_top_probability mean probability of that top-1 choice (P(kind) P(argument | kind));
//   expected_calibration_error  10 equal-width bins of that probability vs correctness.
struct Metrics {
  int samples = 0;
  double attention_accuracy = 0;
  double mistake_type_accuracy = 0;
  double correction_accuracy = 0;
  double mean_top_probability = 0;
  double expected_calibration_error = 0;
  double rejected_fraction = 0;  // inputs the encoder refused (their predictions count wrong)
  // The target layer's peak in the target cells, over samples labelled with them (0 if none).
  double target_accuracy = 0;
  std::map<std::string, CaseMetrics> by_case;  // "kitchen/wrong_region" -> its figures
  // One JSON object on one line; `extra` fields are merged in (e.g. {"split":"test"}).
  std::string ToJson(const std::string& extra_fields = "") const;
};

// What the model made of one sample: which checks it passed, and where it looked.
struct SampleOutcome {
  bool rejected = false;           // the encoder refused the words
  bool attention_ok = true;        // true where there was nothing to check
  bool mistake_ok = true;
  bool correction_ok = true;
  bool target_ok = true;
  int peak_cell = -1;              // attention map 2's peak (model grid), -1 if rejected
  int target_peak_cell = -1;       // the target layer's peak, -1 without one
  double top_probability = 0;      // the top-1 correction's probability
  bool AllOk() const {
    return !rejected && attention_ok && mistake_ok && correction_ok && target_ok;
  }
};

// Evaluates through the public inference path (Encode, Features, Fuse, RankCorrections).
// With `outcomes`, also what became of each sample, in the order of `frames`.
Metrics Evaluate(const Model& model, const std::vector<LabelledFrame>& frames, int threads = 2,
                 std::vector<SampleOutcome>* outcomes = nullptr);

// Trains from scratch; `val` is scored after every epoch when progress is on.
Checkpoint Train(const std::vector<LabelledFrame>& train, const std::vector<LabelledFrame>& val,
                 const TrainOptions& options, std::ostream* progress);

// `h2r train --data DIR [--data DIR2 ...] --out MODEL [--seed S]`: trains on split "train" of
// every dataset given (concatenated in that order), reports "val" on
// the progress bar, saves the model, prints one JSON line with the scores on "val" and "test"
// to `out`. With `val_dir`, every sample of that dataset is the "val" set instead (a
// validation set of its own seed, to tune on without touching the test set). Returns the exit
// code (0 ok, 2 bad input, 1 other failure).
int TrainMain(const std::vector<std::string>& data_dirs, const std::string& out_path,
              const TrainOptions& options, std::ostream& out, std::ostream& err,
              const std::string& val_dir = "");
// `h2r eval --model M --data DIR --json [--misses FILE]`: scores split `split` ("all" for
// every sample) and prints Metrics::ToJson to `out`. With `misses_path`, writes there one JSON
// line per sample that failed a check (its id, case, family, words, the checks it failed and
// where the model looked). Returns the exit code.
int EvalMain(const std::string& model_path, const std::string& data_dir,
             const std::string& split, std::ostream& out, std::ostream& err,
             const std::string& misses_path = "");

}  // namespace h2r::model
