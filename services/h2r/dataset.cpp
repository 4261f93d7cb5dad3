#include "dataset.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "bus/cli.h"
#include "instructor.h"
#include "model/dataset.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "sim/render/renderer.h"

namespace h2r::front {
namespace {

constexpr Mistake kMistakes[] = {Mistake::kWrongAction, Mistake::kWrongRegion,
                                 Mistake::kWrongPose, Mistake::kWrongSpatialRelation};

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

// Another true scene from the same alert moment: the objects of the target's category that
// rest where the layout put them and that the robot is not handling trade places (x and y; each
// keeps its own height and turn), so that one simulated episode gives samples whose pixels,
// reminders ("the blue cup on your left") and focus cells all differ. A shuffle that would make
// two objects overlap, or put one under the hand, is not made (up to 8 tries). Returns whether
// the scene changed.
bool ShuffleRestingObjects(sim::Layout* layout, WorldState* world, std::mt19937_64& rng) {
  std::string category;
  for (const ObjectInfo& o : layout->objects) {
    if (o.id == layout->truth.target_object) category = o.category;
  }
  auto at_rest = [&](const ObjectInfo& o) {
    for (const ObjectInfo& l : layout->objects) {
      if (l.id != o.id) continue;
      return std::hypot(l.pose.position.x - o.pose.position.x,
                        l.pose.position.y - o.pose.position.y) < 0.002 &&
             std::abs(l.pose.position.z - o.pose.position.z) < 0.002;
    }
    return false;
  };
  std::vector<size_t> movable;  // indices into world->objects
  for (size_t i = 0; i < world->objects.size(); ++i) {
    const ObjectInfo& o = world->objects[i];
    if (o.category == category && o.id != world->plan.target_object &&
        o.id != world->gripper.held_object && at_rest(o)) {
      movable.push_back(i);
    }
  }
  if (movable.size() < 2) return false;
  auto radius = [](const ObjectInfo& o) { return 0.5 * std::max(o.extents.x, o.extents.y); };
  const Vec3 hand = world->end_effector.position;
  for (int attempt = 0; attempt < 8; ++attempt) {
    std::vector<size_t> to = movable;
    std::shuffle(to.begin(), to.end(), rng);
    std::vector<Vec3> xy(world->objects.size());
    for (size_t i = 0; i < world->objects.size(); ++i) xy[i] = world->objects[i].pose.position;
    for (size_t k = 0; k < movable.size(); ++k) {
      xy[movable[k]].x = world->objects[to[k]].pose.position.x;
      xy[movable[k]].y = world->objects[to[k]].pose.position.y;
    }
    bool ok = to != movable;
    for (size_t i = 0; ok && i < xy.size(); ++i) {
      for (size_t j = i + 1; ok && j < xy.size(); ++j) {
        ok = std::hypot(xy[i].x - xy[j].x, xy[i].y - xy[j].y) >=
             radius(world->objects[i]) + radius(world->objects[j]) + 0.01;
      }
    }
    for (size_t k = 0; ok && k < movable.size(); ++k) {
      ok = std::hypot(xy[movable[k]].x - hand.x, xy[movable[k]].y - hand.y) >= 0.08;
    }
    if (!ok) continue;
    for (size_t i : movable) {
      ObjectInfo& o = world->objects[i];
      const double dx = xy[i].x - o.pose.position.x, dy = xy[i].y - o.pose.position.y;
      o.pose.position.x = xy[i].x;
      o.pose.position.y = xy[i].y;
      for (BodyState& b : world->bodies) {
        if (b.name != o.id) continue;
        b.pose.position.x += dx;
        b.pose.position.y += dy;
      }
      for (ObjectInfo& l : layout->objects) {
        if (l.id == o.id) l.pose.position = o.pose.position;
      }
    }
    return true;
  }
  return false;
}

// Runs episode `index` until the mistake shows, then takes the world at `k` alert moments
// (the reaction times of k different people). Depends only on (seed, index).
EpisodeAlerts Simulate(uint64_t seed, int index, int k) {
  EpisodeAlerts a;
  a.index = index;
  std::mt19937_64 rng(Mix(seed, static_cast<uint64_t>(index)));
  a.scenario = rng() % 2 ? Scenario::kFactory : Scenario::kKitchen;
  a.mistake = kMistakes[rng() % 4];
  a.seed = rng() % 1000000007ull + 1;
  sim::EpisodeConfig cfg;
  cfg.scenario = a.scenario;
  cfg.mistake = a.mistake;
  cfg.seed = a.seed;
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
  const instructor::Split split =
      o.split == "test" ? instructor::Split::kTest : instructor::Split::kTrain;
  const int per = std::max(1, o.samples_per_episode);
  // A margin of episodes for the rare one whose mistake never shows.
  const int episodes = (o.samples + per - 1) / per * 11 / 10 + 8;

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
        EpisodeAlerts a = Simulate(o.seed, i, per);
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
      // The first alert as simulated; the others with the resting objects shuffled.
      WorldState w = a.worlds[j];
      sim::Layout layout = a.layout;
      if (j > 0) {
        std::mt19937_64 shuffle_rng(Mix(a.styles[j], 0x5A11));
        ShuffleRestingObjects(&layout, &w, shuffle_rng);
      }
      std::mt19937_64 rng(a.styles[j]);
      const instructor::WritingStyle style = instructor::WritingStyle::FromSeed(rng());
      const instructor::GeneratedReminder text =
          instructor::GenerateReminder({layout, a.mistake, w.plan}, style, split, rng);
      if (text.text.empty()) {
        ++skipped;
        continue;
      }
      model::Sample s;
      s.id = o.split + "-" + std::to_string(o.seed) + "-" + std::to_string(i) + "-" +
             std::to_string(j);
      s.text = text.text;
      s.scenario = a.scenario;
      s.mistake = a.mistake;
      s.family = text.family;
      s.split = o.split;
      s.correction = sim::RightCorrection(layout, a.mistake);
      const std::string focus = sim::FocusOf(layout, a.mistake, w.plan);
      for (const ObjectInfo& obj : w.objects) {
        if (obj.id == focus) {
          s.focus_cells = instructor::FocusCells(a.scenario, a.seed, obj.pose, obj.extents, 8, 8);
        }
      }
      for (const PlaceInfo& p : w.places) {
        if (p.id == focus) {
          s.focus_cells = instructor::FocusCells(a.scenario, a.seed, p.pose, p.extents, 8, 8);
        }
      }
      const render::Frame frame = renderer->Render(w, cam);
      s.width = frame.width;
      s.height = frame.height;
      s.rgb = frame.rgb;
      if (!writer->Add(s, &error)) {
        std::cerr << "\nh2r dataset: " << error << "\n";
        return bus::kExitFailure;
      }
      ++written;
    }
    if (o.progress && (i % 10 == 0 || written == o.samples)) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
  std::fprintf(stderr, "\nh2r dataset: %d samples (%d skipped) in %.1f s -> %s\n", written,
               skipped, el, o.out_dir.c_str());
  return written > 0 ? bus::kExitOk : bus::kExitFailure;
}

}  // namespace h2r::front
