// Every layer's backward pass against central finite differences (double precision).
#include "model/layers.h"

#include <gtest/gtest.h>

#include "tests/model/gradcheck.h"

namespace h2r::model {
namespace {

using testing::ExpectGradientMatches;
using testing::MatD;
using testing::RandomMat;
using testing::RowD;

// A scalar loss from any output: sum(r .* y) with a fixed random r, so dy = r.
double Project(const MatD& y, const MatD& r) { return (y.array() * r.array()).sum(); }

TEST(LayersGradient, Embedding) {
  std::mt19937_64 rng(1);
  MatD table = RandomMat(6, 4, rng);
  const std::vector<int> ids = {2, 5, 2, 0};
  const MatD r = RandomMat(4, 4, rng);
  auto loss = [&] { MatD x; EmbeddingForward(ids, table, &x); return Project(x, r); };
  MatD dtable = MatD::Zero(6, 4);
  EmbeddingBackward(ids, r, &dtable);
  ExpectGradientMatches("embedding.table", &table, dtable, loss);
}

TEST(LayersGradient, Lstm) {
  std::mt19937_64 rng(2);
  const int len = 5, e = 3, h = 4;
  MatD x = RandomMat(len, e, rng), wx = RandomMat(e, 4 * h, rng, 0.7);
  MatD wh = RandomMat(h, 4 * h, rng, 0.7), b = RandomMat(1, 4 * h, rng, 0.5);
  const MatD r = RandomMat(len, h, rng);
  auto loss = [&] { LstmCache<double> c; LstmForward(x, wx, wh, b, &c); return Project(c.h, r); };
  LstmCache<double> c;
  LstmForward(x, wx, wh, b, &c);
  MatD dx, dwx = MatD::Zero(e, 4 * h), dwh = MatD::Zero(h, 4 * h), db = MatD::Zero(1, 4 * h);
  LstmBackward(c, wx, wh, r, &dx, &dwx, &dwh, &db);
  ExpectGradientMatches("lstm.x", &x, dx, loss);
  ExpectGradientMatches("lstm.wx", &wx, dwx, loss);
  ExpectGradientMatches("lstm.wh", &wh, dwh, loss);
  ExpectGradientMatches("lstm.b", &b, db, loss);
}

void CheckConv(int stride) {
  std::mt19937_64 rng(3 + stride);
  const ConvShape s{6, 8, 2, 3, stride, 3};
  MatD x = RandomMat(6 * 8, 2, rng), w = RandomMat(18, 3, rng), b = RandomMat(1, 3, rng);
  const MatD r = RandomMat(s.OutH() * s.OutW(), 3, rng);
  auto loss = [&] { MatD col, y; ConvForward(s, x, w, b, &col, &y); return Project(y, r); };
  MatD col, y;
  ConvForward(s, x, w, b, &col, &y);
  ASSERT_EQ(y.rows(), s.OutH() * s.OutW());
  MatD dw = MatD::Zero(18, 3), db = MatD::Zero(1, 3), dx;
  ConvBackward(s, col, w, r, &dw, &db, &dx);
  ExpectGradientMatches("conv.x", &x, dx, loss);
  ExpectGradientMatches("conv.w", &w, dw, loss);
  ExpectGradientMatches("conv.b", &b, db, loss);
}
TEST(LayersGradient, ConvStride1) { CheckConv(1); }
TEST(LayersGradient, ConvStride2) { CheckConv(2); }

TEST(Layers, ConvMatchesDirectSum) {
  // One output value computed by the definition of a padded cross-correlation.
  std::mt19937_64 rng(9);
  const ConvShape s{5, 4, 2, 3, 1, 2};
  const MatD x = RandomMat(20, 2, rng), w = RandomMat(18, 2, rng), b = RandomMat(1, 2, rng);
  MatD col, y;
  ConvForward(s, x, w, b, &col, &y);
  const int oy = 0, ox = 2, oc = 1;
  double expect = b(0, oc);
  for (int ky = 0; ky < 3; ++ky) {
    for (int kx = 0; kx < 3; ++kx) {
      const int iy = oy + ky - 1, ix = ox + kx - 1;
      if (iy < 0 || iy >= 5 || ix < 0 || ix >= 4) continue;
      for (int c = 0; c < 2; ++c) expect += x(iy * 4 + ix, c) * w((ky * 3 + kx) * 2 + c, oc);
    }
  }
  EXPECT_NEAR(y(oy * 4 + ox, oc), expect, 1e-12);
}

TEST(LayersGradient, ReluAndMaxPool) {
  std::mt19937_64 rng(4);
  MatD x = RandomMat(4 * 6, 3, rng);
  const MatD r = RandomMat(2 * 3, 3, rng);
  auto loss = [&] {
    MatD y = x, p;
    std::vector<int> am;
    ReluForward(&y);
    MaxPoolForward(4, 6, y, &p, &am);
    return Project(p, r);
  };
  MatD y = x, p, dy;
  std::vector<int> am;
  ReluForward(&y);
  MaxPoolForward(4, 6, y, &p, &am);
  MaxPoolBackward(4, 6, am, r, &dy);
  ReluBackward(y, &dy);
  ExpectGradientMatches("relu+maxpool.x", &x, dy, loss);
}

TEST(LayersGradient, Attention) {
  std::mt19937_64 rng(5);
  const int g = 6, d = 4, k = 5;
  MatD v = RandomMat(g, d, rng), wi = RandomMat(d, k, rng), wq = RandomMat(d, k, rng);
  MatD ba = RandomMat(1, k, rng), wp = RandomMat(k, 1, rng), bp = RandomMat(1, g, rng);
  MatD u = RandomMat(1, d, rng);
  const MatD r = RandomMat(1, d, rng);
  // Attention supervision on the logits too: L = r.out + CE(p, target).
  RowD target(g);
  target << 0.5, 0.5, 0, 0, 0, 0;
  const AttentionParams<double> ap{&wi, &wq, &ba, &wp, &bp};
  auto loss = [&] {
    AttentionCache<double> c;
    AttentionForward<double>(ap, v, u.row(0), &c);
    RowD ds;
    return Project(c.out, r) + DistributionCrossEntropy<double>(c.p, target, 1.0, &ds);
  };
  AttentionCache<double> c;
  AttentionForward<double>(ap, v, u.row(0), &c);
  EXPECT_NEAR(c.p.sum(), 1.0, 1e-12);
  RowD ds;
  DistributionCrossEntropy<double>(c.p, target, 1.0, &ds);
  MatD dwi = MatD::Zero(d, k), dwq = MatD::Zero(d, k), dba = MatD::Zero(1, k);
  MatD dwp = MatD::Zero(k, 1), dbp = MatD::Zero(1, g), dv = MatD::Zero(g, d);
  RowD du = RowD::Zero(d);
  AttentionBackward<double>(ap, v, c, r.row(0), ds, {&dwi, &dwq, &dba, &dwp, &dbp}, &dv, &du);
  ExpectGradientMatches("attention.v", &v, dv, loss);
  ExpectGradientMatches("attention.u", &u, MatD(du), loss);
  ExpectGradientMatches("attention.w_i", &wi, dwi, loss);
  ExpectGradientMatches("attention.w_q", &wq, dwq, loss);
  ExpectGradientMatches("attention.b_a", &ba, dba, loss);
  ExpectGradientMatches("attention.w_p", &wp, dwp, loss);
  ExpectGradientMatches("attention.b_p", &bp, dbp, loss);
}

TEST(LayersGradient, LinearSoftmaxCrossEntropy) {
  std::mt19937_64 rng(6);
  MatD x = RandomMat(1, 4, rng), w = RandomMat(4, 5, rng), b = RandomMat(1, 5, rng);
  auto loss = [&] {
    RowD y, d;
    LinearForward<double>(x.row(0), w, b, &y);
    return SoftmaxCrossEntropy<double>(Softmax<double>(y), 3, 1.0, &d);
  };
  RowD y, dlog, dx = RowD::Zero(4);
  LinearForward<double>(x.row(0), w, b, &y);
  const RowD p = Softmax<double>(y);
  EXPECT_NEAR(p.sum(), 1.0, 1e-12);
  EXPECT_NEAR(SoftmaxCrossEntropy<double>(p, 3, 1.0, &dlog), -std::log(p(3)), 1e-12);
  MatD dw = MatD::Zero(4, 5), db = MatD::Zero(1, 5);
  LinearBackward<double>(x.row(0), w, dlog, &dw, &db, &dx);
  ExpectGradientMatches("linear.x", &x, MatD(dx), loss);
  ExpectGradientMatches("linear.w", &w, dw, loss);
  ExpectGradientMatches("linear.b", &b, db, loss);
}

TEST(Layers, SoftmaxIsStableForLargeLogits) {
  RowD logits(3);
  logits << 1000.0, 1001.0, -1000.0;
  const RowD p = Softmax<double>(logits);
  EXPECT_TRUE(p.allFinite());
  EXPECT_NEAR(p(1), 1.0 / (1.0 + std::exp(-1.0)), 1e-12);
}

}  // namespace
}  // namespace h2r::model
