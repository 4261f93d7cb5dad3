#include "sim/render/offline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <numeric>

#include <nlohmann/json.hpp>

#include "sim/assets.h"
#include "sim/episode.h"

namespace h2r::render {
namespace {

// The camera called `name` for (scenario, seed); false when the name is unknown.
bool CameraByName(const std::string& name, Scenario scenario, uint64_t seed, int width,
                  int height, Camera* camera) {
  if (name == "robot") {
    *camera = RobotCamera(scenario, seed, width, height);
    return true;
  }
  if (name == "observer") {
    *camera = ObserverCamera(scenario, seed, width, height);
    return true;
  }
  return false;
}

std::string CheckSize(int width, int height) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    return "width x height " + std::to_string(width) + "x" + std::to_string(height) +
           " is out of range (1..8192)";
  }
  return "";
}

// Steps `episode` until its sim time reaches `time_s` or it ends.
void StepTo(sim::Episode* episode, double time_s) {
  while (!episode->done() && episode->sim_time_s() + 1e-9 < time_s) episode->Step();
}

// CPU time of this process (all threads), milliseconds.
double ProcessCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

// A renderer for the size, shadow map and assets of snapshot or bench `options`; null with
// *error prefixed by `what` ("snapshot", "bench").
template <typename Options>
std::unique_ptr<Renderer> MakeRenderer(const Options& options, const char* what,
                                       std::string* error) {
  RendererOptions renderer_options;
  renderer_options.width = options.width;
  renderer_options.height = options.height;
  renderer_options.shadow_map_size = options.shadow_map_size;
  renderer_options.asset_dir = options.asset_dir.empty() ? sim::AssetDir() : options.asset_dir;
  std::string why;
  auto renderer = Renderer::Create(renderer_options, &why);
  if (!renderer) *error = std::string(what) + ": " + why;
  return renderer;
}

}  // namespace

SnapshotResult Snapshot(const SnapshotOptions& options) {
  SnapshotResult result;
  // Check the options.
  if (const std::string bad = CheckSize(options.width, options.height); !bad.empty()) {
    result.error = "snapshot: " + bad;
    return result;
  }
  if (!(options.time_s >= 0) || !std::isfinite(options.time_s)) {
    result.error = "snapshot: time_s " + std::to_string(options.time_s) + " must be >= 0";
    return result;
  }
  if (options.out_png.empty()) {
    result.error = "snapshot: no output file (out_png)";
    return result;
  }
  if (!CameraByName(options.camera, options.scenario, options.seed, options.width,
                    options.height, &result.camera)) {
    result.error = "snapshot: unknown camera '" + options.camera + "' (robot or observer)";
    return result;
  }
  // Renderer first: a missing GL fails fast, before the physics runs.
  auto renderer = MakeRenderer(options, "snapshot", &result.error);
  if (!renderer) return result;
  // Run the episode to the requested time.
  sim::EpisodeConfig config;
  config.scenario = options.scenario;
  config.mistake = options.mistake;
  config.seed = options.seed;
  sim::Episode episode(config);
  StepTo(&episode, options.time_s);
  result.sim_time_s = episode.sim_time_s();
  result.phase = episode.phase();
  result.episode_done = episode.done() && episode.sim_time_s() + 1e-9 < options.time_s;
  // Render and write.
  WorldState world = episode.State();
  world.seq = 0;
  const Frame frame = renderer->Render(world, result.camera);
  result.problems = frame.problems;
  if (frame.empty()) {
    result.error = "snapshot: " + (frame.problems.empty() ? std::string("render failed")
                                                          : frame.problems.back());
    return result;
  }
  std::string error;
  if (!WriteImage(frame, options.out_png, &error)) {
    result.error = "snapshot: " + error;
    return result;
  }
  if (!options.labels_png.empty() && !WriteImage(ColorizeLabels(frame), options.labels_png, &error)) {
    result.error = "snapshot: " + error;
    return result;
  }
  result.ok = true;
  return result;
}

BenchResult Bench(const BenchOptions& options) {
  BenchResult result;
  result.width = options.width;
  result.height = options.height;
  if (const char* threads = std::getenv("LP_NUM_THREADS")) result.lp_num_threads = threads;
  if (const std::string bad = CheckSize(options.width, options.height); !bad.empty()) {
    result.error = "bench: " + bad;
    return result;
  }
  if (options.frames < 1 || options.warmup_frames < 0 || !(options.frame_period_s > 0)) {
    result.error = "bench: frames must be >= 1, warmup_frames >= 0, frame_period_s > 0";
    return result;
  }
  Camera camera;
  if (!CameraByName(options.camera, options.scenario, options.seed, options.width,
                    options.height, &camera)) {
    result.error = "bench: unknown camera '" + options.camera + "' (robot or observer)";
    return result;
  }
  auto renderer = MakeRenderer(options, "bench", &result.error);
  if (!renderer) return result;
  result.gl_renderer = renderer->gl_renderer();

  // The world states to draw: one per frame period, from when the arm starts moving.
  sim::EpisodeConfig config;
  config.scenario = options.scenario;
  config.mistake = options.mistake;
  config.seed = options.seed;
  sim::Episode episode(config);
  const int total = options.warmup_frames + options.frames;
  std::vector<WorldState> states;
  states.reserve(static_cast<size_t>(total));
  const double start_s = episode.sim_time_s();
  for (int i = 0; i < total && !episode.done(); ++i) {
    StepTo(&episode, start_s + (i + 1) * options.frame_period_s);
    states.push_back(episode.State());
    states.back().seq = static_cast<uint64_t>(i);
  }
  if (states.empty()) {
    result.error = "bench: the episode ended before its first frame";
    return result;
  }
  result.sim_span_s = episode.sim_time_s() - start_s;
  result.bodies = static_cast<int>(states.front().bodies.size());

  // Render them in turn (cycling if the episode ended early); time render + read-back.
  const SceneLighting lighting = LightingFor(options.scenario, options.seed);
  Frame frame;
  std::vector<double> ms;
  ms.reserve(static_cast<size_t>(options.frames));
  double cpu_start_ms = 0;
  for (int i = 0; i < total; ++i) {
    if (i == options.warmup_frames) cpu_start_ms = ProcessCpuMs();
    const WorldState& world = states[static_cast<size_t>(i) % states.size()];
    const auto t0 = std::chrono::steady_clock::now();
    renderer->RenderInto(world, camera, lighting, &frame);
    const auto t1 = std::chrono::steady_clock::now();
    if (frame.empty()) {
      result.error = "bench: " + (frame.problems.empty() ? std::string("render failed")
                                                         : frame.problems.back());
      return result;
    }
    if (i >= options.warmup_frames) {
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
  }
  result.cpu_ms_per_frame = (ProcessCpuMs() - cpu_start_ms) / options.frames;
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  result.frames = static_cast<int>(n);
  result.ms_per_frame = n % 2 == 1 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  result.fps = result.ms_per_frame > 0 ? 1000.0 / result.ms_per_frame : 0;
  result.mean_ms = std::accumulate(sorted.begin(), sorted.end(), 0.0) / static_cast<double>(n);
  result.p90_ms = sorted[std::min(n - 1, static_cast<size_t>(std::ceil(0.9 * n)) - 1)];
  result.min_ms = sorted.front();
  result.max_ms = sorted.back();
  result.ok = true;
  return result;
}

std::string ToJson(const BenchResult& r) {
  nlohmann::ordered_json j;
  j["ok"] = r.ok;
  if (!r.ok) j["error"] = r.error;
  j["width"] = r.width;
  j["height"] = r.height;
  j["frames"] = r.frames;
  j["bodies"] = r.bodies;
  j["fps"] = std::round(r.fps * 10) / 10;
  j["ms_per_frame"] = std::round(r.ms_per_frame * 1000) / 1000;
  j["mean_ms"] = std::round(r.mean_ms * 1000) / 1000;
  j["p90_ms"] = std::round(r.p90_ms * 1000) / 1000;
  j["min_ms"] = std::round(r.min_ms * 1000) / 1000;
  j["max_ms"] = std::round(r.max_ms * 1000) / 1000;
  j["cpu_ms_per_frame"] = std::round(r.cpu_ms_per_frame * 1000) / 1000;
  j["sim_span_s"] = std::round(r.sim_span_s * 1000) / 1000;
  j["gl_renderer"] = r.gl_renderer;
  j["lp_num_threads"] = r.lp_num_threads;
  return j.dump();
}

}  // namespace h2r::render
