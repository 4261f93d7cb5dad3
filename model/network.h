// The H2R-AT network: tokens -> embedding -> LSTM -> question vector v_Q; pixels -> small CNN
// -> grid of region features v_I (+ a learned position embedding per cell); two stacked
// attention layers; heads on the fused vector u_2: mistake type, correction kind, correction
// argument. The "where" of a correction is the peak cell of the second attention map, so a
// correction is fully determined by (kind, argument class, attention cell).
//
// Templated on the scalar T (float for use, double for gradient checks). One sample at a time;
// the trainer runs samples of a minibatch on several threads and reduces in a fixed order.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "interfaces/messages.h"
#include "model/layers.h"

namespace h2r::model {

// ---- Correction argument classes ------------------------------------------------------------
// One softmax covers every argument a correction can take:
//   0 none | 1-2 ActionKind (grasp, push) | 3-5 GraspPose (side, top, tilted) |
//   6-11 Relation (right_of, left_of, in_front_of, behind, inside, far_from).
// change_action takes an ActionKind, change_grasp a GraspPose, change_placement a Relation;
// none, retarget and hold take none (retarget's object is the attention peak).
inline constexpr int kNumArguments = 12;
// The argument class a correction carries (0 for kinds without one).
int ArgumentClass(const Correction& c);
// True when argument class `arg` is a valid argument for `kind`.
bool ArgumentFits(CorrectionKind kind, int arg);
// Writes argument class `arg` into the matching field of `c` (action, grasp or relation).
void ApplyArgument(int arg, Correction* c);
// "none", "action:push", "grasp:top", "relation:left_of", ...
std::string ArgumentName(int arg);

// ---- Architecture --------------------------------------------------------------------------
// Hyper-parameters; stored in every checkpoint. The CNN is fixed in shape:
//   conv1 3x3/s (3 -> conv1_channels) ReLU, maxpool 2x2 -> conv2 3x3/2 (-> conv2_channels) ReLU
//   -> conv3 3x3/2 (-> hidden_dim) ReLU, so the grid is (input_height/8s) x (input_width/8s)
//   for conv1 stride s (1 or 2: a stride of 2 reads a twice finer image at the same cost).
struct Architecture {
  int vocab_size = 0;
  int embed_dim = 32;
  int hidden_dim = 64;  // LSTM state size = region feature size D
  int attention_dim = 64;
  int input_height = 128;  // the frame is box-filtered to this size (320x240 -> 128x128)
  int input_width = 128;
  int conv1_channels = 16;
  int conv2_channels = 32;
  int conv1_stride = 2;
  // 1: a third attention layer, queried with u_2, finds where the correction acts (for a
  // wrong region the object meant, not the one attended); 2: the same with a bilinear match
  // of query and region features added to its scores; 0: none (checkpoints before v3).
  int target_layer = 1;

  int GridRows() const { return input_height / (8 * conv1_stride); }
  int GridCols() const { return input_width / (8 * conv1_stride); }
  int GridCells() const { return GridRows() * GridCols(); }
  // Empty when valid, else the first problem ("input_height must be a positive multiple of 8").
  std::string Validate() const;
  bool operator==(const Architecture&) const = default;
};

// All trainable tensors. Vectors are (1, N) matrices so every tensor is a Mat<T>.
template <typename T>
struct Params {
  Mat<T> embed;                            // (V, E)
  Mat<T> lstm_wx, lstm_wh, lstm_b;         // (E, 4H), (H, 4H), (1, 4H)
  Mat<T> conv1_w, conv1_b;                 // (27, C1), (1, C1)
  Mat<T> conv2_w, conv2_b;                 // (9*C1, C2), (1, C2)
  Mat<T> conv3_w, conv3_b;                 // (9*C2, H), (1, H)
  Mat<T> pos;                              // (G, H)
  Mat<T> a1_wi, a1_wq, a1_ba, a1_wp, a1_bp;  // (H, K), (H, K), (1, K), (K, 1), (1, G)
  Mat<T> a2_wi, a2_wq, a2_ba, a2_wp, a2_bp;
  Mat<T> mistake_w, mistake_b;             // (H, 5), (1, 5)
  Mat<T> kind_w, kind_b;                   // (H, 6), (1, 6)
  Mat<T> arg_w, arg_b;                     // (H, 12), (1, 12)
  Mat<T> a3_wi, a3_wq, a3_ba, a3_wp, a3_bp;  // target layer, as a1; 0x0 without one
  Mat<T> a3_wb;                            // (H, H) its bilinear match; 0x0 unless target_layer 2

  // Calls f(name, tensor) for every tensor, always in the same order.
  template <typename F>
  void ForEach(F&& f) {
    f("embed", embed); f("lstm_wx", lstm_wx); f("lstm_wh", lstm_wh); f("lstm_b", lstm_b);
    f("conv1_w", conv1_w); f("conv1_b", conv1_b); f("conv2_w", conv2_w); f("conv2_b", conv2_b);
    f("conv3_w", conv3_w); f("conv3_b", conv3_b); f("pos", pos);
    f("a1_wi", a1_wi); f("a1_wq", a1_wq); f("a1_ba", a1_ba); f("a1_wp", a1_wp); f("a1_bp", a1_bp);
    f("a2_wi", a2_wi); f("a2_wq", a2_wq); f("a2_ba", a2_ba); f("a2_wp", a2_wp); f("a2_bp", a2_bp);
    f("mistake_w", mistake_w); f("mistake_b", mistake_b); f("kind_w", kind_w);
    f("kind_b", kind_b); f("arg_w", arg_w); f("arg_b", arg_b);
    f("a3_wi", a3_wi); f("a3_wq", a3_wq); f("a3_ba", a3_ba); f("a3_wp", a3_wp); f("a3_bp", a3_bp);
    f("a3_wb", a3_wb);
  }
  template <typename F>
  void ForEach(F&& f) const {
    const_cast<Params*>(this)->ForEach([&](const char* n, Mat<T>& m) { f(n, std::as_const(m)); });
  }
  // Shapes every tensor for `arch` and fills it with zeros.
  void Zeros(const Architecture& arch);
  // Glorot/He-uniform weights, zero biases, LSTM forget bias 1; deterministic for a seed.
  void Init(const Architecture& arch, uint64_t seed);
  // Total number of scalars.
  int64_t Size() const;
  // this += other, tensor by tensor (shapes must match).
  void Add(const Params& other);
  // Sum of squares of all entries.
  double SquaredNorm() const;
  void Scale(T s);
};

// Converts every tensor to another scalar type (float <-> double for gradient checks).
template <typename To, typename From>
Params<To> CastParams(const Params<From>& p);

// ---- Inputs, labels, caches ----------------------------------------------------------------

// Resizes an RGB8 image (row-major, 3 bytes per pixel, tightly packed) with a box filter to
// (out_h, out_w) and maps bytes to [-1, 1]; image is (out_h*out_w, 3).
template <typename T>
void PrepareImage(const uint8_t* rgb, int width, int height, int out_h, int out_w,
                  Mat<T>* image);
// Resizes an RGB8 image with a box filter (area average when shrinking); out is out_w*out_h*3.
void ResizeRgb(const uint8_t* rgb, int width, int height, int out_w, int out_h,
               std::vector<uint8_t>* out);

struct SampleLabels {
  int mistake = 0;    // h2r::Mistake as int
  int kind = 0;       // h2r::CorrectionKind as int
  int argument = 0;   // argument class
  std::vector<float> focus;  // (G) normalised focus mask summing to 1, or empty: no supervision
  std::vector<float> target; // (G) where the correction acts, normalised, or empty: none
};

struct LossWeights {
  double mistake = 1.0, kind = 1.0, argument = 1.0;
  double attention2 = 3.0, attention1 = 0.3;  // attention2 1 -> 3: held-out attention 0.929 -> 0.945
  double target = 3.0;                        // the target layer's supervision
};

template <typename T>
struct TextCache {
  std::vector<int> ids;
  Mat<T> emb;  // (L, E)
  LstmCache<T> lstm;
  RowVec<T> question;  // (1, H): last hidden state (zero for an empty text)
};

template <typename T>
struct ImageCache {
  Mat<T> x0;                   // (P0, 3) prepared image
  Mat<T> col1, y1, p1;         // conv1 im2col, ReLU output (P0, C1), pooled (P0/4, C1)
  std::vector<int> am1;        // pooling argmax
  Mat<T> col2, y2;             // conv2 (P0/16, C2)
  Mat<T> col3, y3;             // conv3 (G, H) after ReLU
  Mat<T> regions;              // (G, H) = y3 + pos: v_I
};

template <typename T>
struct FuseCache {
  AttentionCache<T> a1, a2;
  AttentionCache<T> a3;        // target layer (p empty without one)
  RowVec<T> mask;              // (1, H) dropout mask (empty: none)
  RowVec<T> fused;             // (1, H) u_2 after dropout
  RowVec<T> mistake_p, kind_p, arg_p;  // head probabilities
};

// The question vector of a tokenised text. ids are vocabulary indices.
template <typename T>
void TextForward(const Architecture& arch, const Params<T>& p, const std::vector<int>& ids,
                 TextCache<T>* c);
// image is (input_height*input_width, 3) from PrepareImage; c->regions is (G, H).
template <typename T>
void ImageForward(const Architecture& arch, const Params<T>& p, const Mat<T>& image,
                  ImageCache<T>* c);
// question is (1, H); regions is (G, H). dropout_rate > 0 draws a mask from dropout_seed.
template <typename T>
void FuseForward(const Params<T>& p, const RowVec<T>& question, const Mat<T>& regions,
                 double dropout_rate, uint64_t dropout_seed, FuseCache<T>* c);

// Loss of one sample whose forward caches are filled; accumulates d loss / d params into grad
// (if not null). Returns the weighted loss.
template <typename T>
double Backward(const Architecture& arch, const Params<T>& p, const TextCache<T>& text,
                const ImageCache<T>& image, const FuseCache<T>& fuse, const SampleLabels& y,
                const LossWeights& w, Params<T>* grad);

// The weighted loss of one sample, forward only (used by gradient checks).
template <typename T>
double Loss(const FuseCache<T>& fuse, const SampleLabels& y, const LossWeights& w);

}  // namespace h2r::model
