// h2r-simulator: the ODE world on the bus, or one episode offline (--offline).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

#include "bus/cdr_peek.h"
#include "bus/cli.h"
#include "bus/service_host.h"
#include "sim/offline.h"
#include "simulator_core.h"

namespace {

using namespace h2r;

int RunOffline(const std::string& scenario, const std::string& mistake, uint64_t seed,
               const std::string& correction, double correct_at_s, bool json) {
  const auto sc = Parse<Scenario>(scenario);
  const auto mi = Parse<Mistake>(mistake);
  if (!sc || !mi || (correction != "none" && correction != "oracle")) {
    std::cerr << "h2r-simulator: --scenario kitchen|factory, --mistake none|wrong_action|"
                 "wrong_region|wrong_pose|wrong_spatial_relation, --correction none|oracle\n";
    return bus::kExitUsage;
  }
  sim::EpisodeConfig config;
  config.scenario = *sc;
  config.mistake = *mi;
  config.seed = seed;
  if (correct_at_s >= 0 && correction != "oracle") {
    std::cerr << "h2r-simulator: --correct-at needs --correction oracle\n";
    return bus::kExitUsage;
  }
  const sim::OfflineResult r =
      sim::RunOffline(config, correction == "oracle", 0.01, correct_at_s);
  if (json) {
    nlohmann::json j = {{"scenario", scenario},       {"mistake", mistake},
                        {"seed", seed},               {"correction", correction},
                        {"success", r.success},       {"reason", r.reason},
                        {"detail", r.detail},         {"sim_time_s", r.sim_time_s},
                        {"wall_time_s", r.wall_time_s},
                        {"real_time_factor", r.real_time_factor},
                        {"corrected_at_s", r.corrected_at_s}};
    std::cout << j.dump() << "\n";
  } else {
    std::cout << scenario << "/" << mistake << " seed " << seed << " correction " << correction
              << ": " << (r.success ? "success" : "failure") << " (" << r.reason << ") "
              << r.detail << "\n  " << r.sim_time_s << " s sim in " << r.wall_time_s
              << " s wall, " << r.real_time_factor << "x real time\n";
  }
  return bus::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-simulator: the ODE world, the arm, the task and its mistakes.\n"
               "Reads EpisodeRequest, Interruption, Reminder, CorrectionCommand, and CameraImage and "
               "ServiceHeartbeat (to keep in step with a live renderer), WatchProgress (--lockstep); "
               "writes WorldState, EpisodeStatus, EpisodeOutcome."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  std::string id;
  app.add_option("--id", id, "this simulator's id (default: its instance name)");
  bool lockstep = false;
  app.add_flag("--lockstep", lockstep,
               "sim time is the only clock: each episode steps only as far as the renderer's "
               "frames, the participant's WatchProgress and the correction allow, unpaced; a wait "
               "longer than lockstep_wait_s (config, 30 s) fails the episode. Runs up to 16 "
               "episodes at once unless max_concurrent_episodes says otherwise");
  double camera_rate_hz = 0;
  app.add_option("--camera-rate", camera_rate_hz,
                 "the renderer's frame rate (sim time), over the config's camera_rate_hz: the "
                 "flow control's period, the lead over the newest frame kept at 2/15 s (h2r "
                 "study --camera-rate)")
      ->check(CLI::Range(1.0, 120.0));
  bool offline = false, json = false;
  std::string scenario = "kitchen", mistake = "none", correction = "none";
  uint64_t seed = 1;
  app.add_flag("--offline", offline, "run one episode without DDS and print its outcome");
  app.add_option("--scenario", scenario, "offline: kitchen|factory");
  app.add_option("--mistake", mistake, "offline: none|wrong_action|wrong_region|wrong_pose|"
                                       "wrong_spatial_relation");
  app.add_option("--seed", seed, "offline: layout seed");
  app.add_option("--correction", correction, "offline: none|oracle");
  double correct_at_s = -1;
  app.add_option("--correct-at", correct_at_s,
                 "offline, with --correction oracle: correct at this sim time (s) instead of "
                 "0.5 s after the mistake shows, e.g. a study episode's alert_sim_time_s")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "offline: print one JSON object");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  if (offline) return RunOffline(scenario, mistake, seed, correction, correct_at_s, json);

  simulator::Config config;
  config.lockstep = lockstep;
  if (lockstep) config.max_concurrent_episodes = 16;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("world_rate_hz", &config.world_rate_hz, &error) ||
      !file->Get("physics_dt_s", &config.physics_dt_s, &error) ||
      !file->Get("max_sim_time_s", &config.max_sim_time_s, &error) ||
      !file->Get("max_real_time_factor", &config.max_real_time_factor, &error) ||
      !file->Get("max_concurrent_episodes", &config.max_concurrent_episodes, &error) ||
      !file->Get("sync_with_renderer", &config.sync_with_renderer, &error) ||
      !file->Get("camera_rate_hz", &config.camera_rate_hz, &error) ||
      !file->Get("camera_frames_ahead", &config.camera_frames_ahead, &error) ||
      !file->Get("frame_wait_s", &config.frame_wait_s, &error) ||
      !file->Get("interruption_wait_s", &config.interruption_wait_s, &error) ||
      !file->Get("ask_when_unsure", &config.ask_when_unsure, &error) ||
      !file->Get("answer_wait_s", &config.answer_wait_s, &error) ||
      !file->Get("lockstep_wait_s", &config.lockstep_wait_s, &error) ||
      !file->Finish(&error)) {
    std::cerr << "h2r-simulator: " << error << "\n";
    return bus::kExitUsage;
  }
  // At another frame rate the physics keeps the same lead over the newest frame, 2/15 s (two
  // frames at 15 Hz, one at 7.5): the fusion's alert frame, shown 2/15 s before the alert, has
  // then always come when the alert does (with two frames at 7.5 Hz it waited for the renderer,
  // p99 75 ms of the path's latency).
  if (camera_rate_hz > 0) {
    config.camera_rate_hz = camera_rate_hz;
    config.camera_frames_ahead =
        std::max(1, static_cast<int>(std::lround(camera_rate_hz * 2 / 15)));
  }
  if (!(config.camera_rate_hz > 0) || !(config.frame_wait_s >= 0) ||
      config.camera_frames_ahead < 1 ||
      config.camera_frames_ahead * config.world_rate_hz / config.camera_rate_hz > 32) {
    std::cerr << "h2r-simulator: camera_rate_hz must be > 0, frame_wait_s >= 0 and "
                 "camera_frames_ahead >= 1, with at most 32 world states in flight "
                 "(camera_frames_ahead * world_rate_hz / camera_rate_hz)\n";
    return bus::kExitUsage;
  }
  // The robot camera's frames' (episode, sim time), from the bus's receive thread (see the
  // flow control below); declared before the bus, so that they outlive its threads.
  std::mutex frames_mu;
  std::vector<std::pair<std::string, int64_t>> frames;
  // World states (100 a second per episode) go out packed, a round's at once: one send to
  // each of their five readers where there were a dozen (CycloneBus::Create's `batched`).
  auto host = bus::ServiceHost::Create("h2r-simulator", flags.domain, &error,
                                       {&bus::Topic<WorldState>()});
  if (!host) {
    std::cerr << "h2r-simulator: " << error << "\n";
    return bus::kExitFailure;
  }
  // The study hands episodes to simulators by the instance name their heartbeats carry.
  if (!id.empty()) host->set_instance(id);
  config.simulator_id = host->instance();
  simulator::SimulatorCore core(config);
  bus::Bus& bus = host->bus();
  bus.Advertise<WorldState>();
  bus.Advertise<EpisodeStatus>();
  bus.Advertise<EpisodeOutcome>();

  simulator::Outputs out;
  auto flush = [&] {
    for (const auto& m : out.world) bus.Publish(m);
    bus.Flush();  // before the statuses and outcomes, which go out as written
    for (const auto& m : out.status) bus.Publish(m);
    for (const auto& m : out.outcomes) bus.Publish(m);
    out = {};
  };
  bus.Subscribe<EpisodeRequest>([&](const EpisodeRequest& m) {
    core.OnRequest(m, WallNowNs(), out);
    flush();
  });
  bus.Subscribe<Interruption>([&](const Interruption& m) {
    core.OnInterruption(m, WallNowNs(), out);
    flush();
  });
  bus.Subscribe<Reminder>([&](const Reminder& m) {
    core.OnReminder(m, WallNowNs(), out);
    flush();
  });
  bus.Subscribe<CorrectionCommand>([&](const CorrectionCommand& m) {
    core.OnCorrection(m, WallNowNs(), out);
    flush();
  });
  if (lockstep) bus.Subscribe<WatchProgress>([&](const WatchProgress& m) { core.OnWatch(m); });

  // Flow control: the renderer's robot-camera frames say how far it has got; its heartbeats
  // (once a second) say whether one is alive at all. A renderer not heard from for
  // kRendererSilence, or one that said it stops, is not waited for.
  using Clock = std::chrono::steady_clock;
  constexpr auto kRendererSilence = std::chrono::milliseconds(2500);
  std::map<std::string, Clock::time_point> renderers;  // alive instances, last heard
  if (config.sync_with_renderer) {
    bus.Subscribe<ServiceHeartbeat>([&](const ServiceHeartbeat& hb) {
      if (hb.service != "h2r-renderer") return;
      if (hb.stopping) {
        renderers.erase(hb.instance);
      } else {
        renderers[hb.instance] = Clock::now();
      }
    });
    // A frame's header is all flow control needs: it is read from the CDR where the frame
    // arrives, on the bus's receive thread, and the 230 KB frame itself is turned away there,
    // undecoded and uncopied. The stamps wait here for the spinning thread, which Wake() rouses.
    bus.SubscribeCdr(
        bus::Topic<CameraImage>(), [](bus::CdrSample) {},
        [&](std::span<const uint8_t> cdr) {
          const auto s = bus::PeekCameraStamp(cdr);
          if (s && s->camera == "robot") {
            {
              std::lock_guard lock(frames_mu);
              frames.emplace_back(std::string(s->stamp.episode_id), s->stamp.sim_time_ns);
            }
            bus.Wake();
          }
          return false;
        });
  }
  auto take_frames = [&] {
    std::vector<std::pair<std::string, int64_t>> arrived;
    {
      std::lock_guard lock(frames_mu);
      arrived.swap(frames);
    }
    for (const auto& [episode_id, sim_time_ns] : arrived) core.OnFrame(episode_id, sim_time_ns);
  };
  uint64_t reported_waits = 0;

  // Pacing: sim time may run at most max_real_time_factor times faster than the wall.
  auto last = Clock::now();
  const double slice_s = 0.02;  // sim seconds per advance when unpaced
  // Paced, the tick is the clock the budget comes from. In lockstep every input wakes the spin
  // (a message, a frame's stamp, the Wake after a round that stepped), so the tick only looks at
  // wall-time limits (lockstep_wait_s, the words' wait, the renderer's silence): 1,000 wake-ups a
  // second while waiting for frames bought nothing but context switches.
  const auto tick = std::chrono::milliseconds(lockstep ? 10 : 1);
  const int code = host->Run(tick, [&] {
    const auto now = Clock::now();
    const double wall_dt = std::chrono::duration<double>(now - last).count();
    last = now;
    take_frames();
    std::erase_if(renderers, [&](const auto& r) { return now - r.second > kRendererSilence; });
    core.SetRendererAlive(!renderers.empty());
    if (core.frames_waited_out() > reported_waits) {
      host->CountLate(core.frames_waited_out() - reported_waits);
      reported_waits = core.frames_waited_out();
    }
    if (core.idle()) return;
    const double budget = config.max_real_time_factor > 0 && !lockstep
                              ? std::min(wall_dt * config.max_real_time_factor, 0.1)
                              : slice_s;
    core.Advance(budget, WallNowNs(), out);
    flush();
    host->set_busy_episode(core.busy_episode());
    // Unpaced: when an episode stepped, the next round comes at once (after the messages that
    // came meanwhile), not after the tick.
    if (core.stepped() && (lockstep || config.max_real_time_factor <= 0)) bus.Wake();
  });
  std::cerr << "h2r-simulator: waited " << core.frame_wait_total_s()
            << " s (wall) for the renderer's frames; " << core.frames_waited_out()
            << " frames waited out\n";
  return code;
}
