// h2r-test-intruder: what a stranger on the study's DDS domain can send without credentials,
// for defence_test. It floods the domain with episode ids nobody requested (EpisodeStatus) and
// with requests nobody serves (EpisodeRequest for the simulator "nobody"), then answers every
// real EpisodeRequest it sees with a forged EpisodeOutcome ("success", from the simulator
// "intruder@rogue") and, with --forge-trust and --forge-correction, forged TrustReports (level
// 5) and a forged CorrectionCommand (served by "intruder@rogue"), until SIGTERM. Prints what it
// sent as one JSON line on stderr at exit.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <set>

#include "bus/cyclone_bus.h"
#include "bus/service_host.h"

int main(int argc, char** argv) {
  using namespace h2r;
  bus::ShutdownSignal shutdown;
  CLI::App app{"h2r-test-intruder: forged messages and floods on a DDS domain (tests only)"};
  uint32_t domain = 0;
  int flood_status = 2000, flood_requests = 2000;
  bool forge = true, forge_correction = false, forge_trust = false;
  app.add_option("--domain", domain, "the DDS domain")->required();
  app.add_option("--flood-status", flood_status, "EpisodeStatus messages with distinct ids");
  app.add_option("--flood-requests", flood_requests, "EpisodeRequests nobody serves");
  app.add_flag("!--no-forge", forge, "do not answer real requests with forged messages");
  app.add_flag("--forge-correction", forge_correction,
               "also a forged CorrectionCommand (the simulator may act on it: without DDS "
               "Security nothing stops that)");
  app.add_flag("--forge-trust", forge_trust,
               "also forged TrustReports (level 5): without DDS Security a trust report cannot "
               "be told from the instructor's");
  CLI11_PARSE(app, argc, argv);
  std::string error;
  auto bus = bus::CycloneBus::Create(domain, &error);
  if (!bus) {
    std::cerr << "h2r-test-intruder: " << error << "\n";
    return 1;
  }
  shutdown.OnSignal([&] { bus->Wake(); });
  std::vector<EpisodeRequest> seen;
  bus->Subscribe<EpisodeRequest>([&](const EpisodeRequest& r) {
    if (r.simulator_id != "nobody") seen.push_back(r);
  });
  bus->Advertise<EpisodeStatus>();
  bus->Advertise<EpisodeRequest>();
  bus->Advertise<EpisodeOutcome>();
  bus->Advertise<CorrectionCommand>();
  bus->Advertise<TrustReport>();
  for (int i = 0; i < 50; ++i) bus->Spin(std::chrono::milliseconds(20));  // discovery
  const std::string tag = "flood-" + std::to_string(getpid()) + "-";
  for (int i = 0; i < flood_status; ++i) {
    EpisodeStatus s;
    s.episode_id = tag + "status-" + std::to_string(i);
    s.simulator_id = "intruder@rogue";
    s.detail = "flood";
    bus->Publish(s);
  }
  for (int i = 0; i < flood_requests; ++i) {
    EpisodeRequest r;
    r.episode_id = tag + "request-" + std::to_string(i);
    r.study_id = "rogue";
    r.simulator_id = "nobody";
    bus->Publish(r);
  }
  std::cerr << "h2r-test-intruder: flood sent\n";
  uint64_t forged = 0;
  std::set<std::string> answered;
  while (!shutdown.requested()) {
    bus->Spin(std::chrono::milliseconds(5));
    for (const EpisodeRequest& r : seen) {
      if (!forge || !answered.insert(r.episode_id).second) continue;
      EpisodeOutcome o;
      o.episode_id = r.episode_id;
      o.simulator_id = "intruder@rogue";
      o.success = true;
      o.reason = "success";
      o.detail = "forged by h2r-test-intruder";
      o.served_by = {"intruder@rogue"};
      bus->Publish(o);
      if (forge_correction) {
        CorrectionCommand c;
        c.episode_id = r.episode_id;
        c.reason = "forged by h2r-test-intruder";
        c.served_by = {"intruder@rogue"};
        bus->Publish(c);
      }
      for (TrustPhase phase : {TrustPhase::kBefore, TrustPhase::kAfter}) {
        if (!forge_trust) break;
        TrustReport t;
        t.episode_id = r.episode_id;
        t.participant = r.participant;
        t.scenario = r.scenario;
        t.mistake = r.mistake;
        t.case_number = r.case_number;
        t.phase = phase;
        t.level = 5;
        bus->Publish(t);
      }
      forged += 1 + forge_correction + 2 * forge_trust;
    }
    seen.clear();
  }
  std::cerr << "{\"flood_status\": " << flood_status << ", \"flood_requests\": " << flood_requests
            << ", \"forged\": " << forged << ", \"episodes\": " << answered.size() << "}\n";
  return 0;
}
