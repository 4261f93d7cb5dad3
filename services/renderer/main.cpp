// h2r-renderer: the robot's eyes on the bus, plus offline --snapshot and --bench.
#include <cstdlib>
#include <iostream>
#include <mutex>

#include "bus/cdr_peek.h"

#include "bus/cli.h"
#include "bus/service_host.h"
#include "renderer_core.h"
#include "sim/assets.h"
#include "sim/render/offline.h"

namespace {

using namespace h2r;

int Snapshot(const std::string& scenario, uint64_t seed, const std::string& mistake,
             double time_s, const std::string& camera, int width, int height,
             const std::string& out_path) {
  const auto sc = Parse<Scenario>(scenario);
  const auto mi = Parse<Mistake>(mistake);
  if (!sc || !mi || (camera != "robot" && camera != "observer") || out_path.empty()) {
    std::cerr << "h2r-renderer: --snapshot needs --scenario kitchen|factory, --mistake M, "
                 "--camera robot|observer and --out FILE.png\n";
    return bus::kExitUsage;
  }
  render::SnapshotOptions o;
  o.scenario = *sc;
  o.seed = seed;
  o.mistake = *mi;
  o.time_s = time_s;
  o.camera = camera;
  o.width = width;
  o.height = height;
  o.out_png = out_path;
  const render::SnapshotResult r = render::Snapshot(o);
  if (!r.ok) {
    std::cerr << "h2r-renderer: " << r.error << "\n";
    return bus::kExitFailure;
  }
  std::cout << "wrote " << out_path << " (sim time " << r.sim_time_s << " s, phase "
            << Name(r.phase) << (r.episode_done ? ", episode already over" : "") << ")\n";
  for (const std::string& p : r.problems) std::cerr << "h2r-renderer: warning: " << p << "\n";
  return bus::kExitOk;
}

int Bench(int width, int height, int frames) {
  render::BenchOptions o;
  o.width = width;
  o.height = height;
  o.frames = frames;
  const render::BenchResult r = render::Bench(o);
  if (!r.ok) {
    std::cerr << "h2r-renderer: " << r.error << "\n";
    return bus::kExitFailure;
  }
  std::cout << render::ToJson(r) << "\n";
  return bus::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-renderer: renders the robot's camera through EGL.\n"
               "Reads WorldState; writes CameraImage (and SegmentationImage with "
               "--segmentation)."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  bool snapshot = false, bench = false;
  std::string scenario = "kitchen", mistake = "none", camera = "robot", out;
  uint64_t seed = 1;
  double time_s = 3.0;
  int width = 320, height = 240, frames = 300;
  std::string shard;
  double camera_rate_hz = 0;
  app.add_flag("--snapshot", snapshot, "render one frame of an offline episode to --out");
  app.add_flag("--bench", bench, "render the kitchen scene with the arm moving; print fps");
  app.add_option("--scenario", scenario, "snapshot: kitchen|factory");
  app.add_option("--seed", seed, "snapshot: layout seed");
  app.add_option("--mistake", mistake, "snapshot: the mistake to inject");
  app.add_option("--time", time_s, "snapshot: sim time of the frame, seconds");
  app.add_option("--camera", camera, "snapshot: robot|observer");
  app.add_option("--out", out, "snapshot: PNG file to write");
  app.add_option("--width", width, "image width")->check(CLI::Range(16, 4096));
  app.add_option("--height", height, "image height")->check(CLI::Range(16, 4096));
  app.add_option("--frames", frames, "bench: frames to render")->check(CLI::Range(1, 100000));
  app.add_option("--camera-rate", camera_rate_hz,
                 "frames per second of sim time, over the config's rate_hz (h2r study "
                 "--camera-rate)")
      ->check(CLI::Range(1.0, 120.0));
  bool lockstep = false;
  app.add_flag("--lockstep", lockstep,
               "the study runs in lockstep (h2r study, h2r launch --lockstep): no deadline waits "
               "on a frame and the other cores step other episodes, so llvmpipe rasterises on "
               "this thread (LP_NUM_THREADS=0 unless set), 5 % less CPU a frame");
  bool segmentation = false;
  app.add_flag("--segmentation", segmentation,
               "also publish the robot camera's per-pixel labels (SegmentationImage) with every "
               "frame, as the config's segmentation: true (training and scoring labels; no "
               "service reads them)");
  app.add_option("--shard", shard,
                 "K/N: one of N renderers sharing the episodes, drawing those whose id hashes "
                 "to K (h2r study --simulators N)");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  // Mesa reads it when the context is made; an explicit setting is the user's to keep.
  if (lockstep) setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  if (snapshot) return Snapshot(scenario, seed, mistake, time_s, camera, width, height, out);
  if (bench) return Bench(width, height, frames);

  renderer::Config config;
  config.width = width;
  config.height = height;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("rate_hz", &config.rate_hz, &error) ||
      !file->Get("width", &config.width, &error) ||
      !file->Get("height", &config.height, &error) ||
      !file->Get("encoding", &config.encoding, &error) ||
      !file->Get("jpeg_quality", &config.jpeg_quality, &error) ||
      !file->Get("segmentation", &config.segmentation, &error) ||
      !file->Get("observer", &config.observer, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-renderer: " << error << "\n";
    return bus::kExitUsage;
  }
  if (camera_rate_hz > 0) config.rate_hz = camera_rate_hz;
  if (segmentation) config.segmentation = true;
  if (!shard.empty() && !renderer::ParseShard(shard, &config.shard, &config.shards, &error)) {
    std::cerr << "h2r-renderer: " << error << "\n";
    return bus::kExitUsage;
  }
  if (config.encoding != "rgb8" && config.encoding != "jpeg") {
    std::cerr << "h2r-renderer: encoding must be rgb8 or jpeg\n";
    return bus::kExitUsage;
  }
  auto renderer = render::Renderer::Create(config.width, config.height, sim::AssetDir(), &error);
  if (!renderer) {
    std::cerr << "h2r-renderer: " << error << "\n";
    return bus::kExitFailure;
  }
  // The frame clocks are read where world states arrive (the bus's receive thread) and by the
  // spinning thread, hence the lock; both are declared before the bus, to outlive its threads.
  renderer::RendererCore core(config);
  std::mutex clocks_mu;
  uint64_t undecodable = 0;
  auto host = bus::ServiceHost::Create("h2r-renderer", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-renderer: " << error << "\n";
    return bus::kExitFailure;
  }
  bus::Bus& bus = host->bus();
  bus.Advertise<CameraImage>();
  if (config.segmentation) bus.Advertise<SegmentationImage>();
  // Which states become frames is decided from each state's stamp where it arrives: the 85 of
  // every 100 world states a second that no frame shows, and every state of another shard's
  // episodes, are turned away undecoded.
  bus.SubscribeCdr(
      bus::Topic<WorldState>(),
      [&](bus::CdrSample sample) {
        WorldState w;
        std::string why;
        if (!bus::DeserializeCdr(sample.bytes, &w, &why)) {
          if (undecodable++ == 0) std::cerr << "h2r-renderer: a world state: " << why << "\n";
          return;
        }
        const render::Camera cam =
            render::RobotCamera(w.scenario, w.seed, config.width, config.height);
        const render::Frame frame = renderer->Render(w, cam);
        bus.Publish(core.MakeImage(w, frame, "robot"));
        if (config.segmentation) bus.Publish(core.MakeLabels(w, frame));
        if (config.observer) {
          const render::Camera obs = render::ObserverCamera(w.scenario, w.seed);
          bus.Publish(core.MakeImage(w, renderer->Render(w, obs), "observer"));
        }
      },
      [&](std::span<const uint8_t> cdr) {
        const auto stamp = bus::PeekStamp(cdr);
        if (!stamp) return false;  // every WorldState begins with its episode and stamp
        std::lock_guard lock(clocks_mu);
        return core.Due(stamp->episode_id, stamp->sim_time_ns);
      });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) {
    std::lock_guard lock(clocks_mu);
    core.Forget(o.episode_id);
  });
  uint64_t reported_skips = 0;
  const int code = host->Run(std::chrono::milliseconds(50), [&] {
    std::lock_guard lock(clocks_mu);
    if (core.skipped() > reported_skips) {
      host->CountLate(core.skipped() - reported_skips);
      reported_skips = core.skipped();
    }
  });
  std::cerr << "h2r-renderer: " << core.frames() << " frames rendered, " << core.skipped()
            << " skipped"
            << (undecodable ? ", " + std::to_string(undecodable) + " world states undecodable" : "")
            << "\n";
  return code;
}
