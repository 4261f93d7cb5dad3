// h2r-bench-model: latency of the inference path, printed as one JSON line.
//   h2r-bench-model [--model FILE] [--iterations N] [--width W --height H] [--text T ...]
// Without --model, a model with the default architecture and random weights is used (latency
// does not depend on the weights). Frames are camera-sized (default 640x480) and include the
// resize to the network input.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include "model/model.h"

namespace {
using Clock = std::chrono::steady_clock;
double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
// CPU time of the calling thread: unaffected by other processes on a shared machine.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
struct Stats {
  double median = 0, p95 = 0, max = 0;
};
Stats Summarise(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 95 / 100)], v.back()};
}
}  // namespace

int main(int argc, char** argv) {
  using namespace h2r::model;
  CLI::App app{"H2R-AT model latency benchmark"};
  std::string model_path;
  int iterations = 200, width = 640, height = 480;
  app.add_option("--model", model_path, "checkpoint (default: random default-size model)");
  app.add_option("--iterations", iterations, "timed calls per measurement");
  app.add_option("--width", width, "frame width");
  app.add_option("--height", height, "frame height");
  std::vector<std::string> custom_texts;
  app.add_option("--text", custom_texts, "reminder to encode (repeat; default: three fixed ones)");
  CLI11_PARSE(app, argc, argv);
  TuneAllocator();
  std::unique_ptr<Model> model;
  std::string error;
  if (!model_path.empty()) {
    model = Model::Load(model_path, &error);
    if (model == nullptr) {
      std::cerr << "h2r-bench-model: " << error << "\n";
      return 2;
    }
  } else {
    Checkpoint c;
    c.vocab = Vocabulary::Build({"no the blue cup on the left", "grasp the red box from the top",
                                 "put it behind the plate", "don't push it"});
    c.arch.vocab_size = c.vocab.Size();
    c.params.Init(c.arch, 1);
    model = Model::FromCheckpoint(std::move(c), std::make_unique<Lexicon>(Lexicon::Paths{}));
  }
  std::vector<uint8_t> frame(static_cast<size_t>(width) * height * 3);
  std::mt19937_64 rng(1);
  for (auto& b : frame) b = static_cast<uint8_t>(rng());
  std::vector<std::string> texts = {"no, the blue cup on the left",
                                    "you're holding it wrong, grab it from the top",
                                    "put it behind the plaet"};
  if (!custom_texts.empty()) texts = custom_texts;
  std::vector<double> enc, feat, fuse, alert, alert_cpu, feat_cpu;
  const RegionFeatures f = model->Features(frame.data(), width, height);
  for (int i = 0; i < iterations; ++i) {
    const std::string& t = texts[static_cast<size_t>(i) % texts.size()];
    const double c0 = ThreadCpuMs();
    auto t0 = Clock::now();
    const Encoding e = model->Encode(t);
    auto t1 = Clock::now();
    const Fusion fu = model->Fuse(e, f);
    auto t2 = Clock::now();
    const auto ranked = RankCorrections(fu, 3);
    auto t3 = Clock::now();
    alert_cpu.push_back(ThreadCpuMs() - c0);
    if (ranked.empty()) {
      std::cerr << "h2r-bench-model: \"" << t << "\" gave no correction: " << fu.detail << "\n";
      return 1;
    }
    enc.push_back(Ms(t1 - t0));
    fuse.push_back(Ms(t2 - t1));
    alert.push_back(Ms(t3 - t0));
  }
  for (int i = 0; i < std::max(20, iterations / 4); ++i) {
    const double c0 = ThreadCpuMs();
    auto t0 = Clock::now();
    const RegionFeatures g = model->Features(frame.data(), width, height);
    feat.push_back(Ms(Clock::now() - t0));
    feat_cpu.push_back(ThreadCpuMs() - c0);
    if (g.values.empty()) return 1;
  }
  const Stats se = Summarise(enc), sf = Summarise(fuse), sa = Summarise(alert),
              sx = Summarise(feat), sac = Summarise(alert_cpu), sxc = Summarise(feat_cpu);
  std::printf(
      "{\"model\":\"%s\",\"frame\":[%d,%d],\"grid\":[%d,%d],\"iterations\":%d,"
      "\"encode_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f},"
      "\"fuse_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f},"
      "\"alert_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f},"
      "\"features_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f},"
      "\"alert_cpu_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f},"
      "\"features_cpu_ms\":{\"median\":%.4f,\"p95\":%.4f,\"max\":%.4f}}\n",
      model->Version().c_str(), width, height, model->arch().GridCols(), model->arch().GridRows(),
      iterations, se.median, se.p95, se.max, sf.median, sf.p95, sf.max, sa.median, sa.p95, sa.max,
      sx.median, sx.p95, sx.max, sac.median, sac.p95, sac.max, sxc.median, sxc.p95, sxc.max);
  return 0;
}
