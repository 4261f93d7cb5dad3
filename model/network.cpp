#include "model/network.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <random>

namespace h2r::model {

// ---- Argument classes -----------------------------------------------------------------------

int ArgumentClass(const Correction& c) {
  switch (c.kind) {
    case CorrectionKind::kChangeAction: return 1 + static_cast<int>(c.action);
    case CorrectionKind::kChangeGrasp: return 3 + static_cast<int>(c.grasp);
    case CorrectionKind::kChangePlacement: return 6 + static_cast<int>(c.relation);
    default: return 0;
  }
}

bool ArgumentFits(CorrectionKind kind, int arg) {
  switch (kind) {
    case CorrectionKind::kChangeAction: return arg >= 1 && arg <= 2;
    case CorrectionKind::kChangeGrasp: return arg >= 3 && arg <= 5;
    case CorrectionKind::kChangePlacement: return arg >= 6 && arg <= 11;
    default: return arg == 0;
  }
}

void ApplyArgument(int arg, Correction* c) {
  if (arg >= 1 && arg <= 2) c->action = static_cast<ActionKind>(arg - 1);
  if (arg >= 3 && arg <= 5) c->grasp = static_cast<GraspPose>(arg - 3);
  if (arg >= 6 && arg <= 11) c->relation = static_cast<Relation>(arg - 6);
}

std::string ArgumentName(int arg) {
  if (arg >= 1 && arg <= 2) return "action:" + std::string(Name(static_cast<ActionKind>(arg - 1)));
  if (arg >= 3 && arg <= 5) return "grasp:" + std::string(Name(static_cast<GraspPose>(arg - 3)));
  if (arg >= 6 && arg <= 11) {
    return "relation:" + std::string(Name(static_cast<Relation>(arg - 6)));
  }
  return "none";
}

// ---- Architecture -----------------------------------------------------------------------------

std::string Architecture::Validate() const {
  if (vocab_size < 2) return "vocab_size must be at least 2 (<pad>, <unk>)";
  if (embed_dim < 1 || embed_dim > 4096) return "embed_dim must be in [1, 4096]";
  if (hidden_dim < 1 || hidden_dim > 4096) return "hidden_dim must be in [1, 4096]";
  if (attention_dim < 1 || attention_dim > 4096) return "attention_dim must be in [1, 4096]";
  if (conv1_stride != 1 && conv1_stride != 2) return "conv1_stride must be 1 or 2";
  const int cell = 8 * conv1_stride;
  if (input_height < cell || input_height % cell != 0 || input_height > 1024) {
    return "input_height must be a positive multiple of " + std::to_string(cell) + " up to 1024";
  }
  if (input_width < cell || input_width % cell != 0 || input_width > 1024) {
    return "input_width must be a positive multiple of " + std::to_string(cell) + " up to 1024";
  }
  if (conv1_channels < 1 || conv1_channels > 1024) return "conv1_channels must be in [1, 1024]";
  if (conv2_channels < 1 || conv2_channels > 1024) return "conv2_channels must be in [1, 1024]";
  if (target_layer < 0 || target_layer > 2) return "target_layer must be 0, 1 or 2";
  return "";
}

static ConvShape Conv1Shape(const Architecture& a) {
  return {a.input_height, a.input_width, 3, 3, a.conv1_stride, a.conv1_channels};
}
// conv1's output size, the pooling input.
static int Conv1OutH(const Architecture& a) { return a.input_height / a.conv1_stride; }
static int Conv1OutW(const Architecture& a) { return a.input_width / a.conv1_stride; }
static ConvShape Conv2Shape(const Architecture& a) {
  return {Conv1OutH(a) / 2, Conv1OutW(a) / 2, a.conv1_channels, 3, 2, a.conv2_channels};
}
static ConvShape Conv3Shape(const Architecture& a) {
  return {Conv1OutH(a) / 4, Conv1OutW(a) / 4, a.conv2_channels, 3, 2, a.hidden_dim};
}

// ---- Params -------------------------------------------------------------------------------------

template <typename T>
void Params<T>::Zeros(const Architecture& a) {
  const int h = a.hidden_dim, e = a.embed_dim, k = a.attention_dim, g = a.GridCells();
  embed.setZero(a.vocab_size, e);
  lstm_wx.setZero(e, 4 * h);
  lstm_wh.setZero(h, 4 * h);
  lstm_b.setZero(1, 4 * h);
  conv1_w.setZero(27, a.conv1_channels);
  conv1_b.setZero(1, a.conv1_channels);
  conv2_w.setZero(9 * a.conv1_channels, a.conv2_channels);
  conv2_b.setZero(1, a.conv2_channels);
  conv3_w.setZero(9 * a.conv2_channels, h);
  conv3_b.setZero(1, h);
  pos.setZero(g, h);
  for (Mat<T>* m : {&a1_wi, &a1_wq, &a2_wi, &a2_wq}) m->setZero(h, k);
  for (Mat<T>* m : {&a1_ba, &a2_ba}) m->setZero(1, k);
  for (Mat<T>* m : {&a1_wp, &a2_wp}) m->setZero(k, 1);
  for (Mat<T>* m : {&a1_bp, &a2_bp}) m->setZero(1, g);
  mistake_w.setZero(h, kNumMistakes);
  mistake_b.setZero(1, kNumMistakes);
  kind_w.setZero(h, kNumCorrectionKinds);
  kind_b.setZero(1, kNumCorrectionKinds);
  arg_w.setZero(h, kNumArguments);
  arg_b.setZero(1, kNumArguments);
  const int t = a.target_layer ? 1 : 0;
  a3_wi.setZero(t * h, t * k);
  a3_wq.setZero(t * h, t * k);
  a3_ba.setZero(t, t * k);
  a3_wp.setZero(t * k, t);
  a3_bp.setZero(t, t * g);
  const int b = a.target_layer == 2 ? 1 : 0;
  a3_wb.setZero(b * h, b * h);  // starts at zero (no draws): the layer begins as target_layer 1
}

// Portable uniform in [-a, a) from raw 64-bit draws (no libstdc++ distribution involved).
static double UniformSym(std::mt19937_64& rng, double a) {
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return (2.0 * u - 1.0) * a;
}

template <typename T>
void Params<T>::Init(const Architecture& a, uint64_t seed) {
  Zeros(a);
  std::mt19937_64 rng(seed);
  auto fill = [&](Mat<T>& m, double bound) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = T(UniformSym(rng, bound));
  };
  auto glorot = [&](Mat<T>& m) { fill(m, std::sqrt(6.0 / double(m.rows() + m.cols()))); };
  auto he = [&](Mat<T>& m) { fill(m, std::sqrt(6.0 / double(m.rows()))); };
  fill(embed, 0.5);
  glorot(lstm_wx);
  glorot(lstm_wh);
  lstm_b.block(0, a.hidden_dim, 1, a.hidden_dim).setConstant(T(1));  // forget gate bias
  he(conv1_w);
  he(conv2_w);
  he(conv3_w);
  fill(pos, 0.1);
  for (Mat<T>* m : {&a1_wi, &a1_wq, &a1_wp, &a2_wi, &a2_wq, &a2_wp}) glorot(*m);
  glorot(mistake_w);
  glorot(kind_w);
  glorot(arg_w);
  for (Mat<T>* m : {&a3_wi, &a3_wq, &a3_wp}) glorot(*m);  // last: older tensors draw as before
}

template <typename T>
int64_t Params<T>::Size() const {
  int64_t n = 0;
  ForEach([&](const char*, const Mat<T>& m) { n += m.size(); });
  return n;
}

template <typename T>
void Params<T>::Add(const Params& other) {
  std::vector<const Mat<T>*> src;
  other.ForEach([&](const char*, const Mat<T>& m) { src.push_back(&m); });
  size_t i = 0;
  ForEach([&](const char*, Mat<T>& m) { m += *src[i++]; });
}

template <typename T>
double Params<T>::SquaredNorm() const {
  double s = 0;
  ForEach([&](const char*, const Mat<T>& m) { s += double(m.squaredNorm()); });
  return s;
}

template <typename T>
void Params<T>::Scale(T s) {
  ForEach([&](const char*, Mat<T>& m) { m *= s; });
}

template <typename To, typename From>
Params<To> CastParams(const Params<From>& p) {
  Params<To> out;
  std::vector<Mat<To>*> dst;
  out.ForEach([&](const char*, Mat<To>& m) { dst.push_back(&m); });
  size_t i = 0;
  p.ForEach([&](const char*, const Mat<From>& m) { *dst[i++] = m.template cast<To>(); });
  return out;
}

// ---- Images ---------------------------------------------------------------------------------------

void ResizeRgb(const uint8_t* rgb, int width, int height, int out_w, int out_h,
               std::vector<uint8_t>* out) {
  out->resize(static_cast<size_t>(out_w) * out_h * 3);
  if (width == out_w && height == out_h) {
    std::copy(rgb, rgb + out->size(), out->begin());
    return;
  }
  // Box filter: output pixel (ox, oy) averages source columns [x0, x1) and rows [y0, y1).
  for (int oy = 0; oy < out_h; ++oy) {
    const int y0 = static_cast<int>(int64_t(oy) * height / out_h);
    const int y1 = std::max(y0 + 1, static_cast<int>(int64_t(oy + 1) * height / out_h));
    for (int ox = 0; ox < out_w; ++ox) {
      const int x0 = static_cast<int>(int64_t(ox) * width / out_w);
      const int x1 = std::max(x0 + 1, static_cast<int>(int64_t(ox + 1) * width / out_w));
      uint32_t sum[3] = {0, 0, 0};
      for (int y = y0; y < y1; ++y) {
        const uint8_t* row = rgb + (static_cast<size_t>(y) * width + x0) * 3;
        for (int x = x0; x < x1; ++x, row += 3) {
          sum[0] += row[0];
          sum[1] += row[1];
          sum[2] += row[2];
        }
      }
      const uint32_t n = static_cast<uint32_t>((y1 - y0) * (x1 - x0));
      uint8_t* dst = out->data() + (static_cast<size_t>(oy) * out_w + ox) * 3;
      for (int ch = 0; ch < 3; ++ch) dst[ch] = static_cast<uint8_t>((sum[ch] + n / 2) / n);
    }
  }
}

template <typename T>
void PrepareImage(const uint8_t* rgb, int width, int height, int out_h, int out_w,
                  Mat<T>* image) {
  // image is (out_h*out_w, 3).
  std::vector<uint8_t> small;
  const uint8_t* src = rgb;
  if (width != out_w || height != out_h) {
    ResizeRgb(rgb, width, height, out_w, out_h, &small);
    src = small.data();
  }
  image->resize(out_h * out_w, 3);
  for (Eigen::Index i = 0; i < image->size(); ++i) {
    image->data()[i] = T(src[i]) * T(1.0 / 127.5) - T(1);
  }
}

// ---- Forward --------------------------------------------------------------------------------------

template <typename T>
void TextForward(const Architecture& arch, const Params<T>& p, const std::vector<int>& ids,
                 TextCache<T>* c) {
  // ids is (L); emb is (L, E); question is (1, H).
  c->ids = ids;
  if (ids.empty()) {
    c->emb.resize(0, arch.embed_dim);
    c->lstm = {};
    c->question = RowVec<T>::Zero(arch.hidden_dim);
    return;
  }
  EmbeddingForward(ids, p.embed, &c->emb);
  LstmForward(c->emb, p.lstm_wx, p.lstm_wh, p.lstm_b, &c->lstm);
  c->question = c->lstm.h.row(c->lstm.h.rows() - 1);
}

template <typename T>
void ImageForward(const Architecture& arch, const Params<T>& p, const Mat<T>& image,
                  ImageCache<T>* c) {
  // image is (in_h*in_w, 3); regions is (G, H).
  c->x0 = image;
  ConvForward(Conv1Shape(arch), c->x0, p.conv1_w, p.conv1_b, &c->col1, &c->y1);
  ReluForward(&c->y1);
  MaxPoolForward(Conv1OutH(arch), Conv1OutW(arch), c->y1, &c->p1, &c->am1);
  ConvForward(Conv2Shape(arch), c->p1, p.conv2_w, p.conv2_b, &c->col2, &c->y2);
  ReluForward(&c->y2);
  ConvForward(Conv3Shape(arch), c->y2, p.conv3_w, p.conv3_b, &c->col3, &c->y3);
  ReluForward(&c->y3);
  c->regions = c->y3 + p.pos;
}

template <typename T>
static AttentionParams<T> Att1(const Params<T>& p) {
  return {&p.a1_wi, &p.a1_wq, &p.a1_ba, &p.a1_wp, &p.a1_bp};
}
template <typename T>
static AttentionParams<T> Att2(const Params<T>& p) {
  return {&p.a2_wi, &p.a2_wq, &p.a2_ba, &p.a2_wp, &p.a2_bp};
}

template <typename T>
static AttentionParams<T> Att3(const Params<T>& p) {
  return {&p.a3_wi, &p.a3_wq, &p.a3_ba, &p.a3_wp, &p.a3_bp,
          p.a3_wb.size() > 0 ? &p.a3_wb : nullptr};
}

template <typename T>
void FuseForward(const Params<T>& p, const RowVec<T>& question, const Mat<T>& regions,
                 double dropout_rate, uint64_t dropout_seed, FuseCache<T>* c) {
  // question is (1, H); regions is (G, H); fused is (1, H).
  AttentionForward(Att1(p), regions, question, &c->a1);
  AttentionForward(Att2(p), regions, c->a1.out, &c->a2);
  // The target layer reads u_2 (the words and what they point at) and answers where to act.
  if (p.a3_wp.size() > 0) {
    AttentionForward(Att3(p), regions, c->a2.out, &c->a3);
  } else {
    c->a3.p.resize(0);
  }
  c->fused = c->a2.out;
  c->mask.resize(0);
  if (dropout_rate > 0) {
    // Inverted dropout with a per-sample seeded mask: the same seed gives the same mask.
    std::mt19937_64 rng(dropout_seed);
    c->mask.resize(c->fused.cols());
    const T keep_scale = T(1.0 / (1.0 - dropout_rate));
    for (Eigen::Index i = 0; i < c->mask.cols(); ++i) {
      const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
      c->mask(i) = u < dropout_rate ? T(0) : keep_scale;
    }
    c->fused = c->fused.cwiseProduct(c->mask);
  }
  RowVec<T> logits;
  LinearForward(c->fused, p.mistake_w, p.mistake_b, &logits);
  c->mistake_p = Softmax<T>(logits);
  LinearForward(c->fused, p.kind_w, p.kind_b, &logits);
  c->kind_p = Softmax<T>(logits);
  LinearForward(c->fused, p.arg_w, p.arg_b, &logits);
  c->arg_p = Softmax<T>(logits);
}

// ---- Loss and backward ------------------------------------------------------------------------------

// A label mask (focus or target cells) as a row of T.
template <typename T>
static RowVec<T> MaskRow(const std::vector<float>& mask) {
  return Eigen::Map<const RowVec<float>>(mask.data(), static_cast<Eigen::Index>(mask.size()))
      .template cast<T>();
}

template <typename T>
double Loss(const FuseCache<T>& c, const SampleLabels& y, const LossWeights& w) {
  RowVec<T> d;
  double loss = w.mistake * double(SoftmaxCrossEntropy(c.mistake_p, y.mistake, T(1), &d));
  loss += w.kind * double(SoftmaxCrossEntropy(c.kind_p, y.kind, T(1), &d));
  loss += w.argument * double(SoftmaxCrossEntropy(c.arg_p, y.argument, T(1), &d));
  if (!y.focus.empty()) {
    const RowVec<T> f = MaskRow<T>(y.focus);
    loss += w.attention2 * double(DistributionCrossEntropy(c.a2.p, f, T(1), &d));
    loss += w.attention1 * double(DistributionCrossEntropy(c.a1.p, f, T(1), &d));
  }
  if (!y.target.empty() && c.a3.p.size() > 0) {
    const RowVec<T> t = MaskRow<T>(y.target);
    loss += w.target * double(DistributionCrossEntropy(c.a3.p, t, T(1), &d));
  }
  return loss;
}

template <typename T>
double Backward(const Architecture& arch, const Params<T>& p, const TextCache<T>& text,
                const ImageCache<T>& image, const FuseCache<T>& c, const SampleLabels& y,
                const LossWeights& w, Params<T>* g) {
  const Eigen::Index h = arch.hidden_dim;
  // Heads: softmax cross-entropies on the fused vector.
  RowVec<T> dlog, dfused = RowVec<T>::Zero(h);
  double loss = w.mistake * double(SoftmaxCrossEntropy(c.mistake_p, y.mistake, T(w.mistake),
                                                       &dlog));
  LinearBackward(c.fused, p.mistake_w, dlog, &g->mistake_w, &g->mistake_b, &dfused);
  loss += w.kind * double(SoftmaxCrossEntropy(c.kind_p, y.kind, T(w.kind), &dlog));
  LinearBackward(c.fused, p.kind_w, dlog, &g->kind_w, &g->kind_b, &dfused);
  loss += w.argument * double(SoftmaxCrossEntropy(c.arg_p, y.argument, T(w.argument), &dlog));
  LinearBackward(c.fused, p.arg_w, dlog, &g->arg_w, &g->arg_b, &dfused);
  if (c.mask.size() > 0) dfused = dfused.cwiseProduct(c.mask);
  // Attention supervision: gradients straight onto the attention logits.
  RowVec<T> ds1, ds2;
  if (!y.focus.empty()) {
    const RowVec<T> f = MaskRow<T>(y.focus);
    loss += w.attention2 * double(DistributionCrossEntropy(c.a2.p, f, T(w.attention2), &ds2));
    loss += w.attention1 * double(DistributionCrossEntropy(c.a1.p, f, T(w.attention1), &ds1));
  }
  Mat<T> dregions = Mat<T>::Zero(image.regions.rows(), h);
  RowVec<T> du1 = RowVec<T>::Zero(h), dq = RowVec<T>::Zero(h);
  // The target layer (its output feeds no head: only its supervision flows back), adding to
  // the gradient on u_2 before dropout.
  if (!y.target.empty() && c.a3.p.size() > 0) {
    RowVec<T> ds3;
    loss += w.target * double(DistributionCrossEntropy(c.a3.p, MaskRow<T>(y.target), T(w.target), &ds3));
    const RowVec<T> no_out = RowVec<T>::Zero(h);
    AttentionBackward(Att3(p), image.regions, c.a3, no_out, ds3,
                      {&g->a3_wi, &g->a3_wq, &g->a3_ba, &g->a3_wp, &g->a3_bp,
                       p.a3_wb.size() > 0 ? &g->a3_wb : nullptr},
                      &dregions,
                      &dfused);
  }
  // Second, then first attention layer.
  AttentionBackward(Att2(p), image.regions, c.a2, dfused, ds2,
                    {&g->a2_wi, &g->a2_wq, &g->a2_ba, &g->a2_wp, &g->a2_bp}, &dregions, &du1);
  AttentionBackward(Att1(p), image.regions, c.a1, du1, ds1,
                    {&g->a1_wi, &g->a1_wq, &g->a1_ba, &g->a1_wp, &g->a1_bp}, &dregions, &dq);
  // Question: only the last hidden state feeds the attention.
  if (!text.ids.empty()) {
    Mat<T> dh = Mat<T>::Zero(text.lstm.h.rows(), h);
    dh.row(dh.rows() - 1) = dq;
    Mat<T> demb;
    LstmBackward(text.lstm, p.lstm_wx, p.lstm_wh, dh, &demb, &g->lstm_wx, &g->lstm_wh,
                 &g->lstm_b);
    EmbeddingBackward(text.ids, demb, &g->embed);
  }
  // Regions = ReLU(conv3) + pos, then back through the CNN.
  g->pos += dregions;
  Mat<T> dy3 = dregions;
  ReluBackward(image.y3, &dy3);
  Mat<T> dy2, dp1, dy1;
  ConvBackward(Conv3Shape(arch), image.col3, p.conv3_w, dy3, &g->conv3_w, &g->conv3_b, &dy2);
  ReluBackward(image.y2, &dy2);
  ConvBackward(Conv2Shape(arch), image.col2, p.conv2_w, dy2, &g->conv2_w, &g->conv2_b, &dp1);
  MaxPoolBackward(Conv1OutH(arch), Conv1OutW(arch), image.am1, dp1, &dy1);
  ReluBackward(image.y1, &dy1);
  ConvBackward<T>(Conv1Shape(arch), image.col1, p.conv1_w, dy1, &g->conv1_w, &g->conv1_b,
                  nullptr);
  return loss;
}

#define H2R_INSTANTIATE(T)                                                                    \
  template struct Params<T>;                                                                  \
  template void PrepareImage<T>(const uint8_t*, int, int, int, int, Mat<T>*);                 \
  template void TextForward<T>(const Architecture&, const Params<T>&, const std::vector<int>&, \
                               TextCache<T>*);                                                \
  template void ImageForward<T>(const Architecture&, const Params<T>&, const Mat<T>&,         \
                                ImageCache<T>*);                                              \
  template void FuseForward<T>(const Params<T>&, const RowVec<T>&, const Mat<T>&, double,     \
                               uint64_t, FuseCache<T>*);                                      \
  template double Loss<T>(const FuseCache<T>&, const SampleLabels&, const LossWeights&);      \
  template double Backward<T>(const Architecture&, const Params<T>&, const TextCache<T>&,     \
                              const ImageCache<T>&, const FuseCache<T>&, const SampleLabels&, \
                              const LossWeights&, Params<T>*);
H2R_INSTANTIATE(float)
H2R_INSTANTIATE(double)
#undef H2R_INSTANTIATE
template Params<double> CastParams<double, float>(const Params<float>&);
template Params<float> CastParams<float, double>(const Params<double>&);

}  // namespace h2r::model
