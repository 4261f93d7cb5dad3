// h2r-attention-fusion: region features and the two stacked attention layers on the bus.
#include <algorithm>
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "fusion_core.h"
#include "model/model_flag.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-attention-fusion: lays the reminder over the alert's camera frame.\n"
               "Reads CameraImage, ReminderEncoding; writes AttentionMap."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  std::string model_path = DefaultModelPath();
  app.add_option("--model", model_path, "model checkpoint, or 'none'");
  bool lockstep = false;
  app.add_flag("--lockstep", lockstep,
               "wait for the alert's frame as long as it takes (up to 30 s of wall time, instead "
               "of frame_wait_s): in lockstep the frame always comes, and the choice of frame "
               "must not depend on delivery timing; and compute the region features of the frame "
               "an alert picks alone, not of every frame on arrival");
  double camera_rate_hz = 0;
  app.add_option("--camera-rate", camera_rate_hz,
                 "the renderer's frame rate (sim time), over the config's frame_period_s; the "
                 "alert's frame stays the one shown 2/15 s before it (h2r study --camera-rate)")
      ->check(CLI::Range(1.0, 120.0));
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  fusion::Config config;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("model", &model_path, &error) ||
      !file->Get("frames_kept", &config.frames_kept, &error) ||
      !file->Get("frame_wait_s", &config.frame_wait_s, &error) ||
      !file->Get("frame_period_s", &config.frame_period_s, &error) ||
      !file->Get("frames_behind", &config.frames_behind, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-attention-fusion: " << error << "\n";
    return bus::kExitUsage;
  }
  if (camera_rate_hz > 0) {
    config.frame_period_s = 1.0 / camera_rate_hz;
    config.frames_behind = fusion::kDisplayLagS * camera_rate_hz;
  }
  if (!(config.frame_wait_s >= 0) || !(config.frame_period_s > 0) || !(config.frames_behind >= 0)) {
    std::cerr << "h2r-attention-fusion: frame_wait_s >= 0, frame_period_s > 0 and "
                 "frames_behind >= 0 are required\n";
    return bus::kExitUsage;
  }
  if (lockstep) {
    config.frame_wait_s = std::max(config.frame_wait_s, 30.0);
    config.features_on_demand = true;
  }
  std::unique_ptr<model::Model> model;
  if (!LoadModelFlag(model_path, &model, &error)) {
    std::cerr << "h2r-attention-fusion: " << error << "\n";
    return bus::kExitUsage;
  }
  auto host = bus::ServiceHost::Create("h2r-attention-fusion", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-attention-fusion: " << error << "\n";
    return bus::kExitFailure;
  }
  fusion::FusionCore core(model.get(), "h2r-attention-fusion@" + bus::SoftwareVersion(), config);
  bus::Bus& bus = host->bus();
  bus.Advertise<AttentionMap>();
  bus.SubscribeOwned<CameraImage>([&](CameraImage img) { core.OnImage(std::move(img)); });
  bus.Subscribe<ReminderEncoding>([&](const ReminderEncoding& e) {
    if (auto m = core.OnEncoding(e, WallNowNs())) bus.Publish(*m);
  });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) { core.Forget(o.episode_id); });
  return host->Run(std::chrono::milliseconds(5), [&] {
    for (const AttentionMap& m : core.Poll(WallNowNs())) bus.Publish(m);
  });
}
