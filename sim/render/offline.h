// Offline uses of the renderer that run the simulator in-process (no bus, no clock): a snapshot
// of an episode at a given sim time, and the rendering benchmark. Target h2r_render_offline
// (links h2r_sim); the h2r-renderer command line and bench/render call these.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "interfaces/messages.h"
#include "sim/render/renderer.h"

namespace h2r::render {

struct SnapshotOptions {
  Scenario scenario = Scenario::kKitchen;
  uint64_t seed = 1;
  Mistake mistake = Mistake::kNone;
  double time_s = 2.0;            // sim time of the picture, >= 0
  std::string camera = "robot";   // "robot" or "observer"
  int width = 320;
  int height = 240;
  std::string out_png;            // where the colour image goes (.png or .jpg)
  std::string labels_png;         // optional: the label image, colourised, for looking at
  std::string asset_dir;          // empty: h2r::sim::AssetDir()
  int shadow_map_size = RendererOptions{}.shadow_map_size;
};

struct SnapshotResult {
  bool ok = false;
  std::string error;               // why not, when !ok: which option, file or step failed
  double sim_time_s = 0;           // the episode's time when the picture was taken
  Phase phase = Phase::kSetup;     // the robot's phase then
  bool episode_done = false;       // the episode ended before time_s
  Camera camera;                   // the camera used
  std::vector<std::string> problems;  // bodies that could not be drawn (Frame::problems)
};

// Runs an episode (scenario, mistake, seed) to `time_s` (or to its end, if sooner), renders it
// from the robot's or the observer's camera for that seed and writes the image(s).
SnapshotResult Snapshot(const SnapshotOptions& options);

struct BenchOptions {
  int width = 320;
  int height = 240;
  int frames = 300;               // timed frames (>= 1)
  int warmup_frames = 10;         // rendered first, not timed
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  uint64_t seed = 1;
  std::string camera = "robot";   // "robot" or "observer"
  double frame_period_s = 1.0 / 30.0;  // sim time between consecutive frames
  int shadow_map_size = RendererOptions{}.shadow_map_size;
  std::string asset_dir;          // empty: h2r::sim::AssetDir()
};

struct BenchResult {
  bool ok = false;
  std::string error;
  int width = 0, height = 0, frames = 0;
  int bodies = 0;                  // bodies per frame
  double ms_per_frame = 0;         // median of render + read-back, per frame
  double fps = 0;                  // 1000 / ms_per_frame
  double mean_ms = 0, p90_ms = 0, min_ms = 0, max_ms = 0;
  // Process CPU time (all threads) per timed frame, mean: what a frame costs the machine,
  // and a figure that other load on the machine disturbs less than the wall time.
  double cpu_ms_per_frame = 0;
  double sim_span_s = 0;           // sim time the frames cover (the arm moves through it)
  std::string gl_renderer;         // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string lp_num_threads;      // $LP_NUM_THREADS as set ("" when unset)
};

// Steps an episode and keeps its world state every frame_period_s, then renders those states
// one after another and times each render + read-back (the physics is not timed). The states
// are taken first, so the figure is the renderer's alone and the same for every run.
BenchResult Bench(const BenchOptions& options);

// One line of JSON: {"width":320,"height":240,"frames":300,"fps":...,"ms_per_frame":...,...}.
std::string ToJson(const BenchResult& result);

}  // namespace h2r::render
