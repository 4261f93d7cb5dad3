// h2r-corrector: picks the most likely correction (the paper's eq. 1) on the bus.
#include <chrono>
#include <iostream>
#include <vector>

#include "bus/cdr_peek.h"
#include "bus/cli.h"
#include "bus/service_host.h"
#include "bus/topics.h"
#include "corrector_core.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-corrector: turns the attention into the robot's correction.\n"
               "Reads AttentionMap, WorldState, CameraImage, ReminderEncoding; writes "
               "CorrectionCommand."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  bool lockstep = false;
  app.add_flag("--lockstep", lockstep,
               "wait for the attended frame, its world state and the words as long as they take "
               "(up to 30 s of wall time; else 50 ms), so the choice never depends on delivery "
               "timing");
  bool explain = false;
  app.add_flag("--explain", explain,
               "say on stderr why each correction was chosen: the words as read, each candidate's "
               "attention share, looks and grounding score, the ranked corrections");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  corrector::Config config;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("min_probability", &config.min_probability, &error) ||
      !file->Get("alternatives", &config.alternatives, &error) ||
      !file->Get("min_object_share", &config.min_object_share, &error) || !file->Finish(&error)) {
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
  // The core keeps seconds of states and frames: they are moved in, not copied, and the states
  // stay encoded (only the attended frame's is ever read).
  bus.SubscribeCdr(bus::Topic<WorldState>(), [&](bus::CdrSample s) {
    const auto stamp = bus::PeekStamp(s.bytes);
    if (stamp) {
      core.OnWorldCdr(std::string(stamp->episode_id), stamp->sim_time_ns, std::move(s.bytes));
    }
  });
  bus.SubscribeOwned<CameraImage>([&](CameraImage i) { core.OnImage(std::move(i)); });
  bus.Subscribe<ReminderEncoding>([&](const ReminderEncoding& e) { core.OnEncoding(e); });
  // A map whose frame, world state or words have not come yet waits for them, briefly in real
  // time (they are nearly always here first), for as long as a lockstep path may take.
  using Clock = std::chrono::steady_clock;
  const auto wait = lockstep ? std::chrono::milliseconds(30000) : std::chrono::milliseconds(50);
  std::vector<std::pair<AttentionMap, Clock::time_point>> pending;
  auto decide_ready = [&] {
    const auto now = Clock::now();
    std::erase_if(pending, [&](const auto& p) {
      if (!core.HasInputs(p.first) && now < p.second) return false;
      std::string why;
      const CorrectionCommand cmd = core.Decide(p.first, explain ? &why : nullptr);
      if (explain) {
        std::cerr << p.first.episode_id << " at " << p.first.sim_time_ns / 1e9
                  << " s: " << Describe(cmd.choice) << "\n" << why << std::flush;
      }
      bus.Publish(cmd);
      return true;
    });
  };
  bus.Subscribe<AttentionMap>([&](const AttentionMap& m) {
    pending.emplace_back(m, Clock::now() + wait);
    decide_ready();
  });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) {
    std::erase_if(pending, [&](const auto& p) { return p.first.episode_id == o.episode_id; });
    core.Forget(o.episode_id);
  });
  return host->Run(std::chrono::milliseconds(5), decide_ready);
}
