#include "model/layers.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace h2r::model {

template <typename T>
static T Sigmoid(T x) {
  return T(1) / (T(1) + std::exp(-x));
}

// ---- Embedding ----------------------------------------------------------------------------

template <typename T>
void EmbeddingForward(const std::vector<int>& ids, const Mat<T>& table, Mat<T>* x) {
  // ids is (L); table is (V, E); x is (L, E).
  x->resize(static_cast<Eigen::Index>(ids.size()), table.cols());
  for (size_t t = 0; t < ids.size(); ++t) {
    assert(ids[t] >= 0 && ids[t] < table.rows());
    x->row(static_cast<Eigen::Index>(t)) = table.row(ids[t]);
  }
}

template <typename T>
void EmbeddingBackward(const std::vector<int>& ids, const Mat<T>& dx, Mat<T>* dtable) {
  // dx is (L, E); dtable is (V, E).
  for (size_t t = 0; t < ids.size(); ++t) {
    dtable->row(ids[t]) += dx.row(static_cast<Eigen::Index>(t));
  }
}

// ---- LSTM ---------------------------------------------------------------------------------

template <typename T>
void LstmForward(const Mat<T>& x, const Mat<T>& wx, const Mat<T>& wh, const Mat<T>& b,
                 LstmCache<T>* cache) {
  // x is (L, E); wx is (E, 4H); wh is (H, 4H); b is (1, 4H).
  const Eigen::Index len = x.rows();
  const Eigen::Index hd = wh.rows();
  assert(wx.rows() == x.cols() && wx.cols() == 4 * hd && wh.cols() == 4 * hd);
  cache->x = x;
  // All input projections at once: (L, 4H).
  cache->gates = x * wx;
  cache->gates.rowwise() += b.row(0);
  cache->c.resize(len, hd);
  cache->h.resize(len, hd);
  RowVec<T> h_prev = RowVec<T>::Zero(hd);
  RowVec<T> c_prev = RowVec<T>::Zero(hd);
  for (Eigen::Index t = 0; t < len; ++t) {
    // Pre-activations of step t, then the gate nonlinearities.
    auto g = cache->gates.row(t);
    g.noalias() += h_prev * wh;
    for (Eigen::Index j = 0; j < hd; ++j) {
      g(j) = Sigmoid(g(j));
      g(hd + j) = Sigmoid(g(hd + j));
      g(2 * hd + j) = std::tanh(g(2 * hd + j));
      g(3 * hd + j) = Sigmoid(g(3 * hd + j));
    }
    // c_t = f * c_{t-1} + i * g; h_t = o * tanh(c_t).
    for (Eigen::Index j = 0; j < hd; ++j) {
      const T c = g(hd + j) * c_prev(j) + g(j) * g(2 * hd + j);
      cache->c(t, j) = c;
      cache->h(t, j) = g(3 * hd + j) * std::tanh(c);
    }
    h_prev = cache->h.row(t);
    c_prev = cache->c.row(t);
  }
}

template <typename T>
void LstmBackward(const LstmCache<T>& cache, const Mat<T>& wx, const Mat<T>& wh,
                  const Mat<T>& dh, Mat<T>* dx, Mat<T>* dwx, Mat<T>* dwh, Mat<T>* db) {
  // dh is (L, H); dx is (L, E).
  const Eigen::Index len = cache.x.rows();
  const Eigen::Index hd = wh.rows();
  Mat<T> dpre(len, 4 * hd);  // gradients w.r.t. gate pre-activations
  RowVec<T> dh_next = RowVec<T>::Zero(hd);
  RowVec<T> dc_next = RowVec<T>::Zero(hd);
  for (Eigen::Index t = len - 1; t >= 0; --t) {
    const auto g = cache.gates.row(t);
    for (Eigen::Index j = 0; j < hd; ++j) {
      const T i = g(j), f = g(hd + j), gg = g(2 * hd + j), o = g(3 * hd + j);
      const T c = cache.c(t, j);
      const T tc = std::tanh(c);
      const T c_prev = t > 0 ? cache.c(t - 1, j) : T(0);
      const T dht = dh(t, j) + dh_next(j);
      const T dc = dc_next(j) + dht * o * (T(1) - tc * tc);
      dpre(t, j) = dc * gg * i * (T(1) - i);
      dpre(t, hd + j) = dc * c_prev * f * (T(1) - f);
      dpre(t, 2 * hd + j) = dc * i * (T(1) - gg * gg);
      dpre(t, 3 * hd + j) = dht * tc * o * (T(1) - o);
      dc_next(j) = dc * f;
    }
    dh_next.noalias() = dpre.row(t) * wh.transpose();
    if (t > 0) dwh->noalias() += cache.h.row(t - 1).transpose() * dpre.row(t);
  }
  dwx->noalias() += cache.x.transpose() * dpre;
  db->row(0) += dpre.colwise().sum();
  *dx = dpre * wx.transpose();
}

// ---- Convolution ----------------------------------------------------------------------------

template <typename T>
void Im2Col(const ConvShape& s, const Mat<T>& x, Mat<T>* col) {
  // x is (in_h*in_w, in_c); col is (out_h*out_w, k*k*in_c).
  const int oh = s.OutH(), ow = s.OutW(), pad = s.k / 2, c = s.in_c;
  assert(x.rows() == s.in_h * s.in_w && x.cols() == c);
  col->resize(oh * ow, s.k * s.k * c);
  for (int oy = 0; oy < oh; ++oy) {
    for (int ox = 0; ox < ow; ++ox) {
      T* dst = col->data() + static_cast<Eigen::Index>(oy * ow + ox) * col->cols();
      for (int ky = 0; ky < s.k; ++ky) {
        const int iy = oy * s.stride + ky - pad;
        for (int kx = 0; kx < s.k; ++kx, dst += c) {
          const int ix = ox * s.stride + kx - pad;
          if (iy < 0 || iy >= s.in_h || ix < 0 || ix >= s.in_w) {
            std::fill(dst, dst + c, T(0));
          } else {
            const T* src = x.data() + static_cast<Eigen::Index>(iy * s.in_w + ix) * c;
            std::copy(src, src + c, dst);
          }
        }
      }
    }
  }
}

template <typename T>
void Col2Im(const ConvShape& s, const Mat<T>& dcol, Mat<T>* dx) {
  // dcol is (out_h*out_w, k*k*in_c); dx is (in_h*in_w, in_c), accumulated.
  const int oh = s.OutH(), ow = s.OutW(), pad = s.k / 2, c = s.in_c;
  for (int oy = 0; oy < oh; ++oy) {
    for (int ox = 0; ox < ow; ++ox) {
      const T* src = dcol.data() + static_cast<Eigen::Index>(oy * ow + ox) * dcol.cols();
      for (int ky = 0; ky < s.k; ++ky) {
        const int iy = oy * s.stride + ky - pad;
        for (int kx = 0; kx < s.k; ++kx, src += c) {
          const int ix = ox * s.stride + kx - pad;
          if (iy < 0 || iy >= s.in_h || ix < 0 || ix >= s.in_w) continue;
          T* dst = dx->data() + static_cast<Eigen::Index>(iy * s.in_w + ix) * c;
          for (int ch = 0; ch < c; ++ch) dst[ch] += src[ch];
        }
      }
    }
  }
}

template <typename T>
void ConvForward(const ConvShape& s, const Mat<T>& x, const Mat<T>& w, const Mat<T>& b,
                 Mat<T>* col, Mat<T>* y) {
  // x is (in_h*in_w, in_c); w is (k*k*in_c, out_c); y is (out_h*out_w, out_c).
  assert(w.rows() == s.k * s.k * s.in_c && w.cols() == s.out_c);
  Im2Col(s, x, col);
  y->noalias() = *col * w;
  y->rowwise() += b.row(0);
}

template <typename T>
void ConvBackward(const ConvShape& s, const Mat<T>& col, const Mat<T>& w, const Mat<T>& dy,
                  Mat<T>* dw, Mat<T>* db, Mat<T>* dx) {
  // dy is (out_h*out_w, out_c); dw is (k*k*in_c, out_c); dx is (in_h*in_w, in_c).
  dw->noalias() += col.transpose() * dy;
  db->row(0) += dy.colwise().sum();
  if (dx == nullptr) return;
  const Mat<T> dcol = dy * w.transpose();
  dx->setZero(s.in_h * s.in_w, s.in_c);
  Col2Im(s, dcol, dx);
}

// ---- ReLU ------------------------------------------------------------------------------------

template <typename T>
void ReluForward(Mat<T>* y) {
  *y = y->cwiseMax(T(0));
}

template <typename T>
void ReluBackward(const Mat<T>& y, Mat<T>* dy) {
  *dy = (y.array() > T(0)).select(dy->array(), T(0));
}

// ---- Max pooling -------------------------------------------------------------------------------

template <typename T>
void MaxPoolForward(int in_h, int in_w, const Mat<T>& x, Mat<T>* y, std::vector<int>* argmax) {
  // x is (in_h*in_w, C); y is (in_h/2*in_w/2, C).
  const int oh = in_h / 2, ow = in_w / 2;
  const Eigen::Index c = x.cols();
  y->resize(oh * ow, c);
  argmax->assign(static_cast<size_t>(oh * ow * c), 0);
  for (int oy = 0; oy < oh; ++oy) {
    for (int ox = 0; ox < ow; ++ox) {
      const int o = oy * ow + ox;
      const int r[4] = {(2 * oy) * in_w + 2 * ox, (2 * oy) * in_w + 2 * ox + 1,
                        (2 * oy + 1) * in_w + 2 * ox, (2 * oy + 1) * in_w + 2 * ox + 1};
      for (Eigen::Index ch = 0; ch < c; ++ch) {
        int best = r[0];
        for (int q = 1; q < 4; ++q) {
          if (x(r[q], ch) > x(best, ch)) best = r[q];
        }
        (*y)(o, ch) = x(best, ch);
        (*argmax)[static_cast<size_t>(o * c + ch)] = best;
      }
    }
  }
}

template <typename T>
void MaxPoolBackward(int in_h, int in_w, const std::vector<int>& argmax, const Mat<T>& dy,
                     Mat<T>* dx) {
  // dy is (in_h/2*in_w/2, C); dx is (in_h*in_w, C).
  const Eigen::Index c = dy.cols();
  dx->setZero(in_h * in_w, c);
  for (Eigen::Index o = 0; o < dy.rows(); ++o) {
    for (Eigen::Index ch = 0; ch < c; ++ch) {
      (*dx)(argmax[static_cast<size_t>(o * c + ch)], ch) += dy(o, ch);
    }
  }
}

// ---- Attention -------------------------------------------------------------------------------------

template <typename T>
void AttentionForward(const AttentionParams<T>& p, const Mat<T>& v, const RowVec<T>& u,
                      AttentionCache<T>* cache) {
  // v is (G, D); u is (1, D); h is (G, K); p is (1, G); out is (1, D).
  assert(v.cols() == p.w_i->rows() && u.cols() == p.w_q->rows());
  cache->u = u;
  RowVec<T> q = u * *p.w_q;
  q += p.b_a->row(0);
  cache->h.noalias() = v * *p.w_i;
  cache->h.rowwise() += q;
  cache->h = cache->h.array().tanh();
  RowVec<T> s = (cache->h * *p.w_p).transpose();
  s += p.b_p->row(0);
  if (p.w_b != nullptr) s.noalias() += (u * *p.w_b) * v.transpose();  // (1, D) (D, G)
  cache->p = Softmax<T>(s);
  cache->out.noalias() = cache->p * v;
  cache->out += u;
}

template <typename T>
void AttentionBackward(const AttentionParams<T>& p, const Mat<T>& v, const AttentionCache<T>& c,
                       const RowVec<T>& dout, const RowVec<T>& ds_extra,
                       const AttentionGrads<T>& g, Mat<T>* dv, RowVec<T>* du) {
  // dout is (1, D); ds_extra is (1, G) or empty; dv is (G, D); du is (1, D).
  // out = p v + u: the residual path and the attended-sum path.
  *du += dout;
  const RowVec<T> dp = (v * dout.transpose()).transpose();  // (1, G)
  dv->noalias() += c.p.transpose() * dout;
  // Softmax backward: ds = p * (dp - <p, dp>).
  RowVec<T> ds = c.p.cwiseProduct((dp.array() - c.p.dot(dp)).matrix());
  if (ds_extra.size() > 0) ds += ds_extra;
  g.b_p->row(0) += ds;
  if (p.w_b != nullptr) {
    // s += m v^T with m = u W_B: dm = ds v, dW_B = u^T dm, du += dm W_B^T, dv += ds^T m.
    const RowVec<T> dm = ds * v;
    g.w_b->noalias() += c.u.transpose() * dm;
    du->noalias() += dm * p.w_b->transpose();
    dv->noalias() += ds.transpose() * (c.u * *p.w_b);
  }
  g.w_p->noalias() += c.h.transpose() * ds.transpose();
  // Through tanh: dz = (ds^T w_P^T) * (1 - h^2), (G, K).
  const Mat<T> dz =
      ((ds.transpose() * p.w_p->transpose()).array() * (T(1) - c.h.array().square())).matrix();
  const RowVec<T> dq = dz.colwise().sum();
  g.b_a->row(0) += dq;
  g.w_q->noalias() += c.u.transpose() * dq;
  du->noalias() += dq * p.w_q->transpose();
  g.w_i->noalias() += v.transpose() * dz;
  dv->noalias() += dz * p.w_i->transpose();
}

// ---- Dense and losses ---------------------------------------------------------------------------

template <typename T>
void LinearForward(const RowVec<T>& x, const Mat<T>& w, const Mat<T>& b, RowVec<T>* y) {
  // x is (1, D); w is (D, N); y is (1, N).
  y->noalias() = x * w;
  *y += b.row(0);
}

template <typename T>
void LinearBackward(const RowVec<T>& x, const Mat<T>& w, const RowVec<T>& dy, Mat<T>* dw,
                    Mat<T>* db, RowVec<T>* dx) {
  // dy is (1, N); dx is (1, D).
  dw->noalias() += x.transpose() * dy;
  db->row(0) += dy;
  if (dx != nullptr) dx->noalias() += dy * w.transpose();
}

template <typename T>
RowVec<T> Softmax(const RowVec<T>& logits) {
  // logits is (1, N).
  const T m = logits.maxCoeff();
  RowVec<T> e = (logits.array() - m).exp().matrix();
  return e / e.sum();
}

template <typename T>
T SoftmaxCrossEntropy(const RowVec<T>& probs, int target, T weight, RowVec<T>* dlogits) {
  // probs is (1, N); dlogits is (1, N).
  assert(target >= 0 && target < probs.cols());
  *dlogits = probs * weight;
  (*dlogits)(target) -= weight;
  return -std::log(std::max(probs(target), std::numeric_limits<T>::min()));
}

template <typename T>
T DistributionCrossEntropy(const RowVec<T>& probs, const RowVec<T>& target, T weight,
                           RowVec<T>* dlogits) {
  // probs and target are (1, N).
  *dlogits = (probs - target) * weight;
  T loss = 0;
  for (Eigen::Index i = 0; i < probs.cols(); ++i) {
    if (target(i) > T(0)) {
      loss -= target(i) * std::log(std::max(probs(i), std::numeric_limits<T>::min()));
    }
  }
  return loss;
}

// Explicit instantiations: float (training, inference) and double (gradient checks).
#define H2R_INSTANTIATE(T)                                                                      \
  template void EmbeddingForward<T>(const std::vector<int>&, const Mat<T>&, Mat<T>*);          \
  template void EmbeddingBackward<T>(const std::vector<int>&, const Mat<T>&, Mat<T>*);         \
  template void LstmForward<T>(const Mat<T>&, const Mat<T>&, const Mat<T>&, const Mat<T>&,     \
                               LstmCache<T>*);                                                 \
  template void LstmBackward<T>(const LstmCache<T>&, const Mat<T>&, const Mat<T>&,             \
                                const Mat<T>&, Mat<T>*, Mat<T>*, Mat<T>*, Mat<T>*);            \
  template void Im2Col<T>(const ConvShape&, const Mat<T>&, Mat<T>*);                           \
  template void Col2Im<T>(const ConvShape&, const Mat<T>&, Mat<T>*);                           \
  template void ConvForward<T>(const ConvShape&, const Mat<T>&, const Mat<T>&, const Mat<T>&,  \
                               Mat<T>*, Mat<T>*);                                              \
  template void ConvBackward<T>(const ConvShape&, const Mat<T>&, const Mat<T>&, const Mat<T>&, \
                                Mat<T>*, Mat<T>*, Mat<T>*);                                    \
  template void ReluForward<T>(Mat<T>*);                                                       \
  template void ReluBackward<T>(const Mat<T>&, Mat<T>*);                                       \
  template void MaxPoolForward<T>(int, int, const Mat<T>&, Mat<T>*, std::vector<int>*);        \
  template void MaxPoolBackward<T>(int, int, const std::vector<int>&, const Mat<T>&, Mat<T>*); \
  template void AttentionForward<T>(const AttentionParams<T>&, const Mat<T>&,                  \
                                    const RowVec<T>&, AttentionCache<T>*);                     \
  template void AttentionBackward<T>(const AttentionParams<T>&, const Mat<T>&,                 \
                                     const AttentionCache<T>&, const RowVec<T>&,               \
                                     const RowVec<T>&, const AttentionGrads<T>&, Mat<T>*,      \
                                     RowVec<T>*);                                              \
  template void LinearForward<T>(const RowVec<T>&, const Mat<T>&, const Mat<T>&, RowVec<T>*);  \
  template void LinearBackward<T>(const RowVec<T>&, const Mat<T>&, const RowVec<T>&, Mat<T>*,  \
                                  Mat<T>*, RowVec<T>*);                                        \
  template RowVec<T> Softmax<T>(const RowVec<T>&);                                             \
  template T SoftmaxCrossEntropy<T>(const RowVec<T>&, int, T, RowVec<T>*);                     \
  template T DistributionCrossEntropy<T>(const RowVec<T>&, const RowVec<T>&, T, RowVec<T>*);

H2R_INSTANTIATE(float)
H2R_INSTANTIATE(double)
#undef H2R_INSTANTIATE

}  // namespace h2r::model
