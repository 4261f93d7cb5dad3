// h2r-instructor: the simulated participant panel on the bus.
#include <iostream>
#include <mutex>
#include <set>

#include "bus/cdr_peek.h"
#include "bus/cli.h"
#include "bus/service_host.h"
#include "participant/simulated_panel.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-instructor: the human side: notices the robot's mistake, writes a reminder,\n"
               "reports where the mistake is and how much it trusts the robot.\n"
               "Reads EpisodeRequest, WorldState, CorrectionCommand, EpisodeOutcome; writes Reminder,\n"
               "HumanAnnotation, TrustReport, and WatchProgress (how far it has watched, for a\n"
               "simulator in lockstep)."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  participant::Config config;
  std::string split = "train";
  app.add_option("--panel-seed", config.panel_seed, "seed of the panel's individual differences");
  app.add_option("--reminder-split", split, "paraphrase families the panel writes with: "
                                            "train|test")
      ->check(CLI::IsMember({"train", "test"}));
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("panel_seed", &config.panel_seed, &error) ||
      !file->Get("reaction_time_mean_s", &config.reaction_time_mean_s, &error) ||
      !file->Get("reaction_time_sd_s", &config.reaction_time_sd_s, &error) ||
      !file->Get("reaction_time_min_s", &config.reaction_time_min_s, &error) ||
      !file->Get("grid_cols", &config.grid_cols, &error) ||
      !file->Get("grid_rows", &config.grid_rows, &error) ||
      !file->Get("reminder_split", &split, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-instructor: " << error << "\n";
    return bus::kExitUsage;
  }
  config.reminder_split = split == "test" ? participant::Split::kTest : participant::Split::kTrain;
  auto host = bus::ServiceHost::Create("h2r-instructor", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-instructor: " << error << "\n";
    return bus::kExitFailure;
  }
  participant::SimulatedPanel core(config);
  bus::Bus& bus = host->bus();
  bus.Advertise<Reminder>();
  bus.Advertise<HumanAnnotation>();
  bus.Advertise<TrustReport>();
  bus.Advertise<WatchProgress>();
  participant::Outputs out;
  auto flush = [&] {
    for (Reminder& r : out.reminders) {
      r.published_wall_ns = WallNowNs();  // promptness is measured from this moment
      bus.Publish(r);
    }
    for (const auto& a : out.annotations) bus.Publish(a);
    for (const auto& t : out.trust) bus.Publish(t);
    for (WatchProgress& p : out.progress) {
      p.watcher = host->instance();
      bus.Publish(p);
    }
    out = {};
  };
  // The panel looks at no world state of an episode once it has nothing more to say (no
  // mistake, or it has already interrupted; its WatchProgress then promises silence for good,
  // which it sends on the episode's first state at the latest), until its outcome: those states
  // (half of the 100 a second) are turned away on the bus's receive thread, undecoded, without
  // waking this one. The set only ever holds episodes whose states the panel would ignore, so
  // its decisions are as before.
  std::mutex ignored_mu;
  std::set<std::string, std::less<>> ignored;
  auto ignore = [&](const std::string& id, bool yes) {
    std::lock_guard lock(ignored_mu);
    if (yes) {
      ignored.insert(id);
    } else {
      ignored.erase(id);
    }
  };
  auto flush_marking_alerts = [&] {
    for (const WatchProgress& p : out.progress) {
      if (p.quiet_until_sim_ns < 0) ignore(p.episode_id, true);
    }
    flush();
  };
  bus.Subscribe<EpisodeRequest>([&](const EpisodeRequest& r) {
    core.OnRequest(r, out);
    flush_marking_alerts();
  });
  bus.SubscribeCdr(
      bus::Topic<WorldState>(),
      [&](bus::CdrSample s) {
        WorldState w;
        std::string why;
        if (!bus::DeserializeCdr(s.bytes, &w, &why)) return;  // Cyclone validated it already
        core.OnWorld(w, out);
        flush_marking_alerts();
      },
      [&](std::span<const uint8_t> cdr) {
        const auto stamp = bus::PeekStamp(cdr);
        std::lock_guard lock(ignored_mu);
        return !stamp || !ignored.contains(stamp->episode_id);
      });
  bus.Subscribe<CorrectionCommand>([&](const CorrectionCommand& c) {
    core.OnCorrection(c, out);
    flush();
  });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) {
    core.OnOutcome(o, out);  // the panel forgets the episode: a rerun starts afresh
    ignore(o.episode_id, false);
    flush();
  });
  return host->Run(std::chrono::milliseconds(100));
}
