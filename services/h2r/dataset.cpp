#include "dataset.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include "bus/cli.h"
#include "model/dataset.h"
#include "participant/simulated_panel.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "sim/render/renderer.h"

namespace h2r::front {
namespace {

constexpr Mistake kMistakes[] = {Mistake::kWrongAction, Mistake::kWrongRegion, Mistake::kWrongPose,
                                 Mistake::kWrongSpatialRelation};

// One simulated episode's alert moments: the world at each, ready to render.
struct EpisodeAlerts {
  int index = 0;
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  uint64_t seed = 0;
  sim::Layout layout;
  std::vector<WorldState> worlds;  // one per sample
  std::vector<uint64_t> styles;    // the writer of each sample
  std::string error;
};

uint64_t Mix(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  return x ^ (x >> 29);
}

// Runs episode `index` until the mistake shows, then takes the world at `k` alert moments
// (the reaction times of k different people). Depends only on (seed, index, scenarios,
// mistakes, any_wrong_object).
EpisodeAlerts Simulate(uint64_t seed, int index, int k, const std::vector<Scenario>& scenarios,
                       const std::vector<Mistake>& mistakes, bool any_wrong_object) {
  EpisodeAlerts a;
  a.index = index;
  std::mt19937_64 rng(Mix(seed, static_cast<uint64_t>(index)));
  a.scenario = scenarios[rng() % scenarios.size()];
  a.mistake = mistakes[rng() % mistakes.size()];
  a.seed = rng() % 1000000007ull + 1;
  sim::EpisodeConfig cfg;
  cfg.scenario = a.scenario;
  cfg.mistake = a.mistake;
  cfg.seed = a.seed;
  // Never 0 (0 is "the nearest"); odd and even alike, so that with two others either is taken.
  if (any_wrong_object) cfg.confusion = 1 + rng() % (1ull << 62);
  sim::Episode ep(cfg);
  a.layout = ep.layout();
  std::vector<double> reaction(static_cast<size_t>(k));
  std::normal_distribution<double> rt(0.55, 0.2);
  for (double& r : reaction) r = std::clamp(rt(rng), 0.2, 1.2);
  std::sort(reaction.begin(), reaction.end());
  double noticed = -1;
  size_t next = 0;
  int steps = 0;
  while (!ep.done() && next < reaction.size()) {
    ep.Step();
    if (++steps % 10) continue;  // look 100 times a second, like a person watching
    const WorldState w = ep.State();
    const double t = ep.sim_time_s();
    if (noticed < 0 && sim::MistakeVisible(a.layout, w)) noticed = t;
    while (noticed >= 0 && next < reaction.size() && t >= noticed + reaction[next]) {
      WorldState copy = w;
      copy.sim_time_ns = ep.sim_time_ns();
      copy.episode_id = "d" + std::to_string(index);
      a.worlds.push_back(std::move(copy));
      a.styles.push_back(rng());
      ++next;
    }
  }
  if (a.worlds.empty()) a.error = "the mistake never showed";
  return a;
}

}  // namespace

int RunDataset(const DatasetOptions& o) {
  if (o.split != "train" && o.split != "test") {
    std::cerr << "h2r dataset: --split must be train or test\n";
    return bus::kExitUsage;
  }
  std::string error;
  auto writer = model::DatasetWriter::Open(o.out_dir, {o.frame_size, o.frame_size}, &error);
  if (!writer) {
    std::cerr << "h2r dataset: " << error << "\n";
    return bus::kExitUsage;
  }
  auto renderer = render::Renderer::Create(o.width, o.height, sim::AssetDir(), &error);
  if (!renderer) {
    std::cerr << "h2r dataset: " << error << "\n";
    return bus::kExitFailure;
  }
  const participant::Split split =
      o.split == "test" ? participant::Split::kTest : participant::Split::kTrain;
  const int per = std::max(1, o.samples_per_episode);
  const int texts = std::max(1, o.reminders_per_frame);
  const std::vector<Scenario> scenarios =
      o.scenarios.empty() ? std::vector<Scenario>{Scenario::kKitchen, Scenario::kFactory}
                          : o.scenarios;
  const std::vector<Mistake> mistakes =
      o.mistakes.empty() ? std::vector<Mistake>(std::begin(kMistakes), std::end(kMistakes))
                         : o.mistakes;
  // A margin of episodes for the rare one whose mistake never shows.
  const int episodes = (o.samples + per * texts - 1) / (per * texts) * 11 / 10 + 8;

  // Simulation on worker threads; rendering and writing here, in index order, so the
  // dataset does not depend on the thread count.
  std::mutex mu;
  std::condition_variable cv;
  std::map<int, EpisodeAlerts> ready;
  std::atomic<int> next_index{0};
  bool quit = false;
  std::vector<std::thread> workers;
  for (int t = 0; t < std::max(1, o.threads); ++t) {
    workers.emplace_back([&] {
      for (;;) {
        const int i = next_index++;
        if (i >= episodes) return;
        EpisodeAlerts a = Simulate(o.seed, i, per, scenarios, mistakes, o.any_wrong_object);
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return quit || ready.size() < 64 || ready.begin()->first > i; });
        if (quit) return;
        ready.emplace(i, std::move(a));
        cv.notify_all();
      }
    });
  }
  const auto t0 = std::chrono::steady_clock::now();
  int written = 0, skipped = 0;
  for (int i = 0; i < episodes && written < o.samples; ++i) {
    EpisodeAlerts a;
    {
      std::unique_lock lock(mu);
      cv.wait(lock, [&] { return ready.contains(i); });
      a = std::move(ready.at(i));
      ready.erase(i);
      cv.notify_all();
    }
    if (!a.error.empty()) {
      ++skipped;
      continue;
    }
    const render::Camera cam = render::RobotCamera(a.scenario, a.seed, o.width, o.height);
    for (size_t j = 0; j < a.worlds.size() && written < o.samples; ++j) {
      const WorldState& w = a.worlds[j];
      std::optional<render::Frame> frame;  // drawn once, for the first sample that needs it
      for (int k = 0; k < texts && written < o.samples; ++k) {
        // The first writer of a frame is the one a dataset of one reminder per frame has.
        std::mt19937_64 rng(a.styles[j] + static_cast<uint64_t>(k) * 0x9E3779B97F4A7C15ULL);
        const participant::WritingStyle style = participant::WritingStyle::FromSeed(rng());
        const participant::GeneratedReminder text =
            participant::GenerateReminder({a.layout, a.mistake, w.plan}, style, split, rng);
        if (text.text.empty()) {
          ++skipped;
          continue;
        }
        model::Sample s;
        s.id = o.split + "-" + std::to_string(o.seed) + "-" + std::to_string(i) + "-" +
               std::to_string(j) + (k > 0 ? "-" + std::to_string(k) : "");
        s.text = text.text;
        s.scenario = a.scenario;
        s.mistake = a.mistake;
        s.family = text.family;
        s.split = o.split;
        s.correction = sim::RightCorrection(a.layout, a.mistake);
        // Where the person looks, and where the correction acts: cells of an object or place.
        auto cells_of = [&](const std::string& id) {
          for (const ObjectInfo& obj : w.objects) {
            if (obj.id == id) {
              return participant::FocusCells(a.scenario, a.seed, obj.pose, obj.extents, 8, 8);
            }
          }
          for (const PlaceInfo& p : w.places) {
            if (p.id == id)
              return participant::FocusCells(a.scenario, a.seed, p.pose, p.extents, 8, 8);
          }
          return std::vector<uint32_t>{};
        };
        s.focus_cells = cells_of(sim::FocusOf(a.layout, a.mistake, w.plan));
        s.target_cells = cells_of(sim::TargetOf(a.layout, a.mistake, w.plan));
        if (!frame) frame = renderer->Render(w, cam);
        s.width = frame->width;
        s.height = frame->height;
        s.rgb = frame->rgb;
        if (!writer->Add(s, &error)) {
          std::cerr << "\nh2r dataset: " << error << "\n";
          return bus::kExitFailure;
        }
        ++written;
      }
    }
    if (o.progress && (i % 10 == 0 || written == o.samples)) {
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double frac = static_cast<double>(written) / o.samples;
      const int bar = static_cast<int>(frac * 30);
      std::fprintf(stderr, "\r[%-30s] %6d/%d samples, %4.0f s, ~%4.0f s left ",
                   std::string(bar, '#').c_str(), written, o.samples, el,
                   frac > 0 ? el / frac - el : 0.0);
    }
  }
  {
    std::lock_guard lock(mu);
    next_index = episodes;
    quit = true;
  }
  cv.notify_all();
  for (std::thread& t : workers) t.join();
  if (!writer->Close(&error)) {
    std::cerr << "\nh2r dataset: " << error << "\n";
    return bus::kExitFailure;
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "\nh2r dataset: %d samples (%d skipped) in %.1f s -> %s\n", written, skipped,
               el, o.out_dir.c_str());
  return written > 0 ? bus::kExitOk : bus::kExitFailure;
}

}  // namespace h2r::front
