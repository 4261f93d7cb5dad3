// The whole network end to end: gradient check on a tiny configuration (double precision),
// golden activations of a tiny fixed-seed model, argument-class mapping.
#include "model/network.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "tests/model/gradcheck.h"

namespace h2r::model {
namespace {

Architecture Tiny() {
  Architecture a;
  a.vocab_size = 7;
  a.embed_dim = 3;
  a.hidden_dim = 4;
  a.attention_dim = 5;
  a.input_height = 16;
  a.input_width = 16;
  a.conv1_stride = 1;
  a.conv1_channels = 2;
  a.conv2_channels = 3;
  return a;
}

// A deterministic image pattern: (x, y, channel) -> byte.
std::vector<uint8_t> Pattern(int w, int h) {
  std::vector<uint8_t> rgb(static_cast<size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        rgb[(static_cast<size_t>(y) * w + x) * 3 + c] =
            static_cast<uint8_t>((x * 37 + y * 91 + c * 53 + x * y * 7) % 256);
      }
    }
  }
  return rgb;
}

template <typename T>
double FullLoss(const Architecture& a, const Params<T>& p, const std::vector<int>& ids,
                const Mat<T>& image, const SampleLabels& y, const LossWeights& w) {
  TextCache<T> tc;
  ImageCache<T> ic;
  FuseCache<T> fc;
  TextForward(a, p, ids, &tc);
  ImageForward(a, p, image, &ic);
  FuseForward(p, tc.question, ic.regions, 0.0, 0, &fc);
  return Loss(fc, y, w);
}

// Every tensor's analytic gradient against central differences, end to end.
void ExpectEndToEndGradients(const Architecture& a) {
  ASSERT_EQ(a.Validate(), "");
  Params<double> p;
  p.Init(a, 11);
  // Larger random biases than Init so that no ReLU sits exactly at a kink and every gradient
  // path is exercised.
  std::mt19937_64 rng(12);
  for (Mat<double>* b : {&p.conv1_b, &p.conv2_b, &p.conv3_b, &p.a1_bp, &p.a2_bp, &p.a3_bp}) {
    *b = testing::RandomMat(b->rows(), b->cols(), rng, 0.3);
  }
  // The bilinear match starts at zero; away from zero its paths into u_2 and the regions count.
  p.a3_wb = testing::RandomMat(p.a3_wb.rows(), p.a3_wb.cols(), rng, 0.3);
  const std::vector<int> ids = {2, 5, 3, 6};
  const auto rgb = Pattern(20, 18);  // resized to 16x16 by PrepareImage
  Mat<double> image;
  PrepareImage(rgb.data(), 20, 18, a.input_height, a.input_width, &image);
  SampleLabels y;
  y.mistake = 3;
  y.kind = 4;
  y.argument = 7;
  ASSERT_EQ(a.GridCells(), 4);
  y.focus = {0.5f, 0.0f, 0.5f, 0.0f};  // 2x2 grid
  if (a.target_layer) y.target = {0.0f, 1.0f, 0.0f, 0.0f};
  const LossWeights w;
  // Analytic gradients.
  TextCache<double> tc;
  ImageCache<double> ic;
  FuseCache<double> fc;
  TextForward(a, p, ids, &tc);
  ImageForward(a, p, image, &ic);
  FuseForward(p, tc.question, ic.regions, 0.0, 0, &fc);
  Params<double> g;
  g.Zeros(a);
  const double loss = Backward(a, p, tc, ic, fc, y, w, &g);
  EXPECT_NEAR(loss, FullLoss(a, p, ids, image, y, w), 1e-12);
  // Every tensor against central differences.
  std::vector<std::pair<std::string, Mat<double>*>> grads;
  g.ForEach([&](const char* n, Mat<double>& m) { grads.emplace_back(n, &m); });
  size_t i = 0;
  p.ForEach([&](const char* name, Mat<double>& m) {
    testing::ExpectGradientMatches(std::string("network.") + name, &m, *grads[i++].second,
                                   [&] { return FullLoss(a, p, ids, image, y, w); });
  });
}

TEST(NetworkGradient, EndToEndTinyModel) { ExpectEndToEndGradients(Tiny()); }

// Without the target layer (a checkpoint before version 3): its tensors are empty.
TEST(NetworkGradient, EndToEndTinyModelWithoutTargetLayer) {
  Architecture a = Tiny();
  a.target_layer = 0;
  ExpectEndToEndGradients(a);
}

// The target layer with its bilinear match of query and regions (target_layer 2).
TEST(NetworkGradient, EndToEndTinyModelWithBilinearTargetLayer) {
  Architecture a = Tiny();
  a.target_layer = 2;
  ExpectEndToEndGradients(a);
}

// conv1 with stride 2 on a twice larger image: the same 2x2 grid.
TEST(NetworkGradient, EndToEndTinyModelConv1Stride2) {
  Architecture a = Tiny();
  a.conv1_stride = 2;
  a.input_height = 32;
  a.input_width = 32;
  ExpectEndToEndGradients(a);
}

TEST(NetworkGradient, DropoutMaskIsPartOfTheGradient) {
  const Architecture a = Tiny();
  Params<double> p;
  p.Init(a, 5);
  const std::vector<int> ids = {4, 2};
  const auto rgb = Pattern(16, 16);
  Mat<double> image;
  PrepareImage(rgb.data(), 16, 16, 16, 16, &image);
  SampleLabels y;
  y.mistake = 1;
  y.kind = 1;
  y.argument = 2;
  const LossWeights w;
  auto loss = [&] {
    TextCache<double> tc;
    ImageCache<double> ic;
    FuseCache<double> fc;
    TextForward(a, p, ids, &tc);
    ImageForward(a, p, image, &ic);
    FuseForward(p, tc.question, ic.regions, 0.5, 99, &fc);
    return Loss(fc, y, w);
  };
  TextCache<double> tc;
  ImageCache<double> ic;
  FuseCache<double> fc;
  TextForward(a, p, ids, &tc);
  ImageForward(a, p, image, &ic);
  FuseForward(p, tc.question, ic.regions, 0.5, 99, &fc);
  ASSERT_EQ(fc.mask.size(), a.hidden_dim);
  Params<double> g;
  g.Zeros(a);
  Backward(a, p, tc, ic, fc, y, w, &g);
  testing::ExpectGradientMatches("dropout.kind_w", &p.kind_w, g.kind_w, loss);
  testing::ExpectGradientMatches("dropout.a2_wq", &p.a2_wq, g.a2_wq, loss);
}

// Golden activations of a tiny fixed-seed float model, layer by layer. Recorded from this
// implementation; a change in initialisation, layout or any forward pass shows up here.
// Tolerance 2e-5 absolute (float arithmetic, summation order may differ across CPUs).
TEST(NetworkGolden, TinyModelActivations) {
  const Architecture a = Tiny();
  Params<float> p;
  p.Init(a, 2024);
  const std::vector<int> ids = {3, 1, 6, 2};
  const auto rgb = Pattern(16, 16);
  Mat<float> image;
  PrepareImage(rgb.data(), 16, 16, 16, 16, &image);
  TextCache<float> tc;
  ImageCache<float> ic;
  FuseCache<float> fc;
  TextForward(a, p, ids, &tc);
  ImageForward(a, p, image, &ic);
  FuseForward(p, tc.question, ic.regions, 0.0, 0, &fc);
  // H2R_PRINT_GOLDEN=1 prints the values to record after an intended change.
  const bool show = std::getenv("H2R_PRINT_GOLDEN") != nullptr;
  auto print = [&](const char* name, const float* v, int n) {
    if (!show) return;
    std::printf("%s:", name);
    for (int i = 0; i < n; ++i) std::printf(" %.6ff,", v[i]);
    std::printf("\n");
  };
  print("question", tc.question.data(), 4);
  print("conv1", ic.y1.data(), 6);
  print("regions", ic.regions.data(), 8);
  print("attention1", fc.a1.p.data(), 4);
  print("attention2", fc.a2.p.data(), 4);
  print("mistake", fc.mistake_p.data(), 5);
  print("kind", fc.kind_p.data(), 6);
  print("argument", fc.arg_p.data(), 4);
  const std::vector<std::pair<const float*, std::vector<float>>> golden = {
      {tc.question.data(), {-0.059569f, -0.031078f, -0.007621f, -0.037665f}},
      {ic.y1.data(), {0.000000f, 0.828098f, 0.230713f, 1.124114f, 0.867456f, 0.000000f}},
      {ic.regions.data(), {0.063988f, 0.720044f, -0.018678f, 1.143335f, 0.988840f, -0.077292f, 0.360859f, 0.131624f}},
      {fc.a1.p.data(), {0.318676f, 0.193471f, 0.311778f, 0.176076f}},
      {fc.a2.p.data(), {0.181575f, 0.324414f, 0.223976f, 0.270035f}},
      {fc.mistake_p.data(), {0.092803f, 0.133816f, 0.298120f, 0.317519f, 0.157742f}},
      {fc.kind_p.data(), {0.149491f, 0.079963f, 0.208703f, 0.046466f, 0.418956f, 0.096421f}},
      {fc.arg_p.data(), {0.082627f, 0.059801f, 0.039694f, 0.124361f}},
  };
  const char* names[] = {"question", "conv1", "regions", "attention1",
                         "attention2", "mistake", "kind", "argument"};
  for (size_t layer = 0; layer < golden.size(); ++layer) {
    for (size_t i = 0; i < golden[layer].second.size(); ++i) {
      EXPECT_NEAR(golden[layer].first[i], golden[layer].second[i], 2e-5)
          << names[layer] << "[" << i << "]";
    }
  }
}

TEST(Network, ArgumentClassesRoundTrip) {
  for (int arg = 0; arg < kNumArguments; ++arg) {
    for (int k = 0; k < kNumCorrectionKinds; ++k) {
      const auto kind = static_cast<CorrectionKind>(k);
      if (!ArgumentFits(kind, arg)) continue;
      Correction c;
      c.kind = kind;
      ApplyArgument(arg, &c);
      EXPECT_EQ(ArgumentClass(c), arg) << ArgumentName(arg);
    }
  }
  EXPECT_EQ(ArgumentName(4), "grasp:top");
  EXPECT_EQ(ArgumentName(7), "relation:left_of");
  EXPECT_FALSE(ArgumentFits(CorrectionKind::kRetarget, 3));
}

TEST(Network, ValidateRejectsBadArchitecture) {
  Architecture a = Tiny();
  a.input_height = 20;
  EXPECT_NE(a.Validate().find("input_height"), std::string::npos);
  a = Tiny();
  a.conv1_stride = 3;
  EXPECT_NE(a.Validate().find("conv1_stride"), std::string::npos);
  a = Tiny();
  a.conv1_stride = 2;  // cells of 16 pixels
  a.input_height = 24;
  EXPECT_NE(a.Validate().find("multiple of 16"), std::string::npos);
}

}  // namespace
}  // namespace h2r::model
