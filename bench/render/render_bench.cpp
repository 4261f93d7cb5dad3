// Renderer benchmark: steps an episode, then renders its world states one after another and
// prints one JSON line with the median time of render + read-back per frame and the fps.
//
//   h2r-bench-render [--width 320] [--height 240] [--frames 300] [--scenario kitchen]
//                    [--camera robot] [--seed 1] [--shadow-map 512]
//
// llvmpipe's thread count comes from $LP_NUM_THREADS (default: the number of cores).
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "sim/render/offline.h"

int main(int argc, char** argv) {
  h2r::render::BenchOptions options;
  std::string scenario = "kitchen";
  std::string mistake = "none";
  CLI::App app{"Renderer benchmark: median render + read-back time per frame, as JSON"};
  app.add_option("--width", options.width, "frame width (pixels)")->check(CLI::Range(1, 8192));
  app.add_option("--height", options.height, "frame height (pixels)")->check(CLI::Range(1, 8192));
  app.add_option("--frames", options.frames, "timed frames")->check(CLI::Range(1, 1000000));
  app.add_option("--warmup", options.warmup_frames, "untimed frames first")
      ->check(CLI::Range(0, 100000));
  app.add_option("--scenario", scenario, "kitchen or factory");
  app.add_option("--mistake", mistake, "mistake injected in the episode (none, wrong_pose, ...)");
  app.add_option("--camera", options.camera, "robot or observer");
  app.add_option("--seed", options.seed, "episode seed");
  app.add_option("--shadow-map", options.shadow_map_size, "shadow map size (texels)")
      ->check(CLI::Range(16, 8192));
  app.add_option("--asset-dir", options.asset_dir, "asset folder (default: the simulator's)");
  CLI11_PARSE(app, argc, argv);
  const auto parsed_scenario = h2r::Parse<h2r::Scenario>(scenario);
  const auto parsed_mistake = h2r::Parse<h2r::Mistake>(mistake);
  if (!parsed_scenario || !parsed_mistake) {
    std::fprintf(stderr, "h2r-bench-render: unknown %s '%s'\n",
                 parsed_scenario ? "--mistake" : "--scenario",
                 parsed_scenario ? mistake.c_str() : scenario.c_str());
    return 2;
  }
  options.scenario = *parsed_scenario;
  options.mistake = *parsed_mistake;
  const h2r::render::BenchResult result = h2r::render::Bench(options);
  std::printf("%s\n", h2r::render::ToJson(result).c_str());
  return result.ok ? 0 : 1;
}
