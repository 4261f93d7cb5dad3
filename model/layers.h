// Layers of the H2R-AT network with hand-written forward and backward passes.
//
// Every function is templated on the scalar type T: float for training and inference, double
// for the finite-difference gradient checks in tests/model. Matrices are row-major. Image
// activations are stored pixel-major: a (C, H, W) feature map is a (H*W, C) matrix, so that a
// convolution is one im2col + GEMM. Backward functions ACCUMULATE (+=) into parameter gradients
// and, where stated, into input gradients.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace h2r::model {

template <typename T>
using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using Vec = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using RowVec = Eigen::Matrix<T, 1, Eigen::Dynamic>;

// ---- Embedding ----------------------------------------------------------------------------
// ids is (L); table is (V, E); x is (L, E).
template <typename T>
void EmbeddingForward(const std::vector<int>& ids, const Mat<T>& table, Mat<T>* x);
// dx is (L, E); dtable is (V, E), accumulated.
template <typename T>
void EmbeddingBackward(const std::vector<int>& ids, const Mat<T>& dx, Mat<T>* dtable);

// ---- LSTM ---------------------------------------------------------------------------------
// Gate order in the 4H columns: input, forget, cell candidate, output.
template <typename T>
struct LstmCache {
  Mat<T> x;      // (L, E) inputs
  Mat<T> gates;  // (L, 4H) activated gates i, f, g, o
  Mat<T> c;      // (L, H) cell states
  Mat<T> h;      // (L, H) hidden states
};
// x is (L, E); wx is (E, 4H); wh is (H, 4H); b is (1, 4H); h0 = c0 = 0; cache->h is (L, H).
template <typename T>
void LstmForward(const Mat<T>& x, const Mat<T>& wx, const Mat<T>& wh, const Mat<T>& b,
                 LstmCache<T>* cache);
// dh is (L, H) (gradient of the loss w.r.t. every hidden state); dx is (L, E), overwritten;
// dwx (E, 4H), dwh (H, 4H), db (1, 4H) accumulated.
template <typename T>
void LstmBackward(const LstmCache<T>& cache, const Mat<T>& wx, const Mat<T>& wh,
                  const Mat<T>& dh, Mat<T>* dx, Mat<T>* dwx, Mat<T>* dwh, Mat<T>* db);

// ---- Convolution (im2col + GEMM), zero padding k/2 --------------------------------------
struct ConvShape {
  int in_h = 0, in_w = 0, in_c = 0;
  int k = 3, stride = 1;
  int out_c = 0;
  int OutH() const { return (in_h + 2 * (k / 2) - k) / stride + 1; }
  int OutW() const { return (in_w + 2 * (k / 2) - k) / stride + 1; }
};
// x is (in_h*in_w, in_c); col is (out_h*out_w, k*k*in_c), overwritten.
template <typename T>
void Im2Col(const ConvShape& s, const Mat<T>& x, Mat<T>* col);
// dcol is (out_h*out_w, k*k*in_c); dx is (in_h*in_w, in_c), accumulated.
template <typename T>
void Col2Im(const ConvShape& s, const Mat<T>& dcol, Mat<T>* dx);
// x is (in_h*in_w, in_c); w is (k*k*in_c, out_c); b is (1, out_c); col is the im2col buffer;
// y is (out_h*out_w, out_c).
template <typename T>
void ConvForward(const ConvShape& s, const Mat<T>& x, const Mat<T>& w, const Mat<T>& b,
                 Mat<T>* col, Mat<T>* y);
// dy is (out_h*out_w, out_c); dw, db accumulated; dx (in_h*in_w, in_c) overwritten unless null.
template <typename T>
void ConvBackward(const ConvShape& s, const Mat<T>& col, const Mat<T>& w, const Mat<T>& dy,
                  Mat<T>* dw, Mat<T>* db, Mat<T>* dx);

// ---- ReLU, in place --------------------------------------------------------------------------
// y is (N, C): y = max(y, 0).
template <typename T>
void ReluForward(Mat<T>* y);
// y is the ReLU output (N, C); dy (N, C) is masked in place where y <= 0.
template <typename T>
void ReluBackward(const Mat<T>& y, Mat<T>* dy);

// ---- 2x2 max pooling, stride 2 (in_h, in_w even) ---------------------------------------------
// x is (in_h*in_w, C); y is (in_h/2*in_w/2, C); argmax (in_h/2*in_w/2*C) holds input rows.
template <typename T>
void MaxPoolForward(int in_h, int in_w, const Mat<T>& x, Mat<T>* y, std::vector<int>* argmax);
// dy is (in_h/2*in_w/2, C); dx is (in_h*in_w, C), overwritten.
template <typename T>
void MaxPoolBackward(int in_h, int in_w, const std::vector<int>& argmax, const Mat<T>& dy,
                     Mat<T>* dx);

// ---- Stacked-attention layer (Yang et al. 2016) ---------------------------------------------
//   h_A = tanh(v W_I (+) (u W_Q + b_A)),  p = softmax(h_A w_P + b_P),  u' = p^T v + u
// With W_B, a bilinear match is added to every region's score: s_i += (u W_B) . v_i, so that
// a query can pick the region whose features agree with it ("the green one") directly.
template <typename T>
struct AttentionParams {
  const Mat<T>* w_i;  // (D, K)
  const Mat<T>* w_q;  // (D, K)
  const Mat<T>* b_a;  // (1, K)
  const Mat<T>* w_p;  // (K, 1)
  const Mat<T>* b_p;  // (1, G) a learned prior per region
  const Mat<T>* w_b = nullptr;  // (D, D) the bilinear match, or null: none
};
template <typename T>
struct AttentionGrads {
  Mat<T>* w_i;
  Mat<T>* w_q;
  Mat<T>* b_a;
  Mat<T>* w_p;
  Mat<T>* b_p;
  Mat<T>* w_b = nullptr;  // with AttentionParams::w_b
};
template <typename T>
struct AttentionCache {
  Mat<T> h;      // (G, K) tanh activations
  RowVec<T> p;   // (1, G) attention distribution
  RowVec<T> u;   // (1, D) query in
  RowVec<T> out; // (1, D) u' = p v + u
};
// v is (G, D); u is (1, D); cache->p is (1, G), cache->out is (1, D).
template <typename T>
void AttentionForward(const AttentionParams<T>& p, const Mat<T>& v, const RowVec<T>& u,
                      AttentionCache<T>* cache);
// dout is (1, D); ds_extra is (1, G) an extra gradient on the attention logits (e.g. from the
// attention supervision loss), or empty; dv (G, D) and du (1, D) accumulated; grads accumulated.
template <typename T>
void AttentionBackward(const AttentionParams<T>& p, const Mat<T>& v, const AttentionCache<T>& c,
                       const RowVec<T>& dout, const RowVec<T>& ds_extra,
                       const AttentionGrads<T>& g, Mat<T>* dv, RowVec<T>* du);

// ---- Dense layer and losses --------------------------------------------------------------------
// x is (1, D); w is (D, N); b is (1, N); y is (1, N).
template <typename T>
void LinearForward(const RowVec<T>& x, const Mat<T>& w, const Mat<T>& b, RowVec<T>* y);
// dy is (1, N); dw, db accumulated; dx (1, D) accumulated.
template <typename T>
void LinearBackward(const RowVec<T>& x, const Mat<T>& w, const RowVec<T>& dy, Mat<T>* dw,
                    Mat<T>* db, RowVec<T>* dx);
// logits is (1, N); returns probabilities (1, N), numerically stable.
template <typename T>
RowVec<T> Softmax(const RowVec<T>& logits);
// probs is (1, N) = Softmax(logits); target is the label; returns -log probs[target] and sets
// dlogits (1, N) = weight * (probs - onehot).
template <typename T>
T SoftmaxCrossEntropy(const RowVec<T>& probs, int target, T weight, RowVec<T>* dlogits);
// probs is (1, N) = Softmax(logits); target is a distribution (1, N) summing to 1; returns
// -sum target log probs and sets dlogits (1, N) = weight * (probs - target).
template <typename T>
T DistributionCrossEntropy(const RowVec<T>& probs, const RowVec<T>& target, T weight,
                           RowVec<T>* dlogits);

}  // namespace h2r::model
