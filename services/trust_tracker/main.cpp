// h2r-trust-tracker: per-participant trust estimates on the bus.
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "tracker.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{
      "h2r-trust-tracker: keeps each participant's trust estimate (Beta model).\n"
      "Reads TrustReport, EpisodeOutcome; writes TrustEstimate."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  trust::TrackerConfig config;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("prior_alpha", &config.prior_alpha, &error) ||
      !file->Get("prior_beta", &config.prior_beta, &error) ||
      !file->Get("report_weight", &config.report_weight, &error) ||
      !file->Get("success_weight", &config.success_weight, &error) ||
      !file->Get("failure_weight", &config.failure_weight, &error) ||
      !file->Get("forgetting", &config.forgetting, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-trust-tracker: " << error << "\n";
    return bus::kExitUsage;
  }
  auto host = bus::ServiceHost::Create("h2r-trust-tracker", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-trust-tracker: " << error << "\n";
    return bus::kExitFailure;
  }
  trust::TrustTracker tracker(config);
  bus::Bus& bus = host->bus();
  bus.Advertise<TrustEstimate>();
  bus.Subscribe<TrustReport>([&](const TrustReport& r) {
    auto estimate = tracker.OnReport(r);
    if (!estimate.ok()) {
      std::cerr << "h2r-trust-tracker: refused a report: " << estimate.error() << "\n";
      host->CountDropped();
      return;
    }
    // After each episode's last report: the estimate with everything the participant said.
    if (r.phase == TrustPhase::kAfter) bus.Publish(estimate.value());
  });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) { (void)tracker.OnOutcome(o); });
  const int code = host->Run(std::chrono::milliseconds(100));
  const auto& c = tracker.counters();
  std::cerr << "h2r-trust-tracker: " << c.accepted_reports << " reports, " << c.rejected_reports
            << " refused, " << c.duplicate_reports << " duplicates\n";
  return code;
}
