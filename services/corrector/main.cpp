// h2r-corrector: picks the most likely correction (the paper's eq. 1) on the bus.
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "corrector_core.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-corrector: turns the attention into the robot's correction.\n"
               "Reads AttentionMap, WorldState, CameraImage, ReminderEncoding; writes "
               "CorrectionCommand."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  corrector::Config config;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("min_probability", &config.min_probability, &error) ||
      !file->Get("alternatives", &config.alternatives, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-corrector: " << error << "\n";
    return bus::kExitUsage;
  }
  auto host = bus::ServiceHost::Create("h2r-corrector", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-corrector: " << error << "\n";
    return bus::kExitFailure;
  }
  corrector::CorrectorCore core("h2r-corrector@" + bus::SoftwareVersion(), config);
  bus::Bus& bus = host->bus();
  bus.Advertise<CorrectionCommand>();
  // The core keeps seconds of states and frames: they are moved in, not copied.
  bus.SubscribeOwned<WorldState>([&](WorldState w) { core.OnWorld(std::move(w)); });
  bus.SubscribeOwned<CameraImage>([&](CameraImage i) { core.OnImage(std::move(i)); });
  bus.Subscribe<ReminderEncoding>([&](const ReminderEncoding& e) { core.OnEncoding(e); });
  bus.Subscribe<AttentionMap>([&](const AttentionMap& m) { bus.Publish(core.Decide(m)); });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) { core.Forget(o.episode_id); });
  return host->Run(std::chrono::milliseconds(100));
}
