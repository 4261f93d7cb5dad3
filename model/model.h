// The inference API the services call. A Model is immutable after Load: Encode, Features and
// Fuse are const and safe to call from several threads at once.
//
//   h2r-language-encoder:  Encode(text)                -> ReminderEncoding
//   h2r-attention-fusion:  Features(frame) per CameraImage, ahead of time;
//                          Fuse(encoding, features) at the alert -> AttentionMap
//   h2r-corrector:         RankCorrections(fusion)     -> (kind, argument, cell) candidates
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "interfaces/messages.h"
#include "model/checkpoint.h"
#include "model/tokenizer.h"
#include "model/word_vectors.h"

namespace h2r::model {

// A reminder as the network sees it.
struct Encoding {
  Status status = Status::kOk;  // kOk, or the CheckInput verdict (question empty then)
  std::string detail;
  std::vector<std::string> tokens;
  std::vector<TokenMapping> unknown_words;  // each out-of-vocabulary word and its replacement
  std::vector<int> ids;
  std::vector<float> question;              // v_Q, (hidden_dim)
};

// The CNN's region features of one frame: v_I, (grid_rows*grid_cols, dim) row-major,
// cell index = row * grid_cols + col, row 0 at the top of the image.
struct RegionFeatures {
  Status status = Status::kOk;  // kNoImage for a missing or malformed frame
  std::string detail;
  int grid_cols = 0, grid_rows = 0, dim = 0;
  std::vector<float> values;
};

// The attention maps and the heads.
struct Fusion {
  Status status = Status::kOk;  // kOk, the encoding's status, kNoImage, or kUpstreamError
  std::string detail;
  int grid_cols = 0, grid_rows = 0;
  std::vector<float> attention1, attention2;  // (G) each, summing to 1
  // (G), summing to 1: where the correction acts (for a wrong region the object meant rather
  // than the one attended); empty for a model without a target layer.
  std::vector<float> target_attention;
  uint32_t peak_cell = 0;                     // arg max of attention2
  std::vector<float> mistake_probs;           // (5), indexed by h2r::Mistake
  std::vector<float> correction_probs;        // (6), indexed by h2r::CorrectionKind
  std::vector<float> argument_probs;          // (kNumArguments), see ArgumentClass()
  std::vector<float> fused;                   // u_2, (hidden_dim)
};

// One decoded correction: kind, its argument (action/grasp/relation fields of `correction`),
// and the attention cell naming the object (retarget, change_action, change_grasp) or the
// reference place (change_placement). target_object/target_place are left for the corrector,
// which maps `cell` onto the world. probability = P(kind) * P(argument | kind).
struct RankedChoice {
  Correction correction;
  int argument = 0;
  uint32_t cell = 0;
  double probability = 0;
};
// All (kind, argument) pairs, most probable first (at most top_k), all at the peak cell.
std::vector<RankedChoice> RankCorrections(const Fusion& fusion, int top_k = 5);

// Keeps glibc from returning the network's large temporaries (>128 KiB) to the kernel after
// each use (mmap/munmap and page faults took ~20% of training time). Process-wide; Train()
// calls it, a service running Features() on every frame should call it once at start-up.
void TuneAllocator();

class Model final {
 public:
  // Loads a checkpoint and the system dictionaries (and word vectors, Lexicon::Paths); null with
  // *error naming file/field.
  static std::unique_ptr<Model> Load(const std::string& path, std::string* error,
                                     const Lexicon::Paths& lexicon = {});
  // From an in-memory checkpoint (training, tests). `lexicon` may be null: no dictionaries.
  // The lexicon's word vectors, if any, are indexed over the checkpoint's vocabulary here.
  static std::unique_ptr<Model> FromCheckpoint(Checkpoint checkpoint,
                                               std::unique_ptr<Lexicon> lexicon);

  // Checks, tokenises, maps unknown words and runs the LSTM. Never throws.
  Encoding Encode(std::string_view text) const;
  // rgb is a tightly packed RGB8 frame (height rows of width*3 bytes), any size (resized).
  RegionFeatures Features(const uint8_t* rgb, int width, int height) const;
  // The two stacked attention layers and the heads.
  Fusion Fuse(const Encoding& encoding, const RegionFeatures& features) const;

  // "h2r-at-v<format version of the file>-<16 hex digits of the checkpoint checksum>".
  std::string Version() const;
  const Architecture& arch() const { return checkpoint_.arch; }
  const Vocabulary& vocabulary() const { return checkpoint_.vocab; }
  const Checkpoint& checkpoint() const { return checkpoint_; }
  const Lexicon* lexicon() const { return lexicon_.get(); }
  // The vocabulary's word vectors, or null without vectors (pass to MapToVocabulary).
  const VocabularyNeighbours* neighbours() const { return neighbours_.get(); }

 private:
  Model() = default;
  Checkpoint checkpoint_;
  std::unique_ptr<Lexicon> lexicon_;
  std::unique_ptr<VocabularyNeighbours> neighbours_;  // over lexicon_'s vectors
  uint64_t checksum_ = 0;
};

}  // namespace h2r::model
