// Simulator benchmark: (1) the real-time factor of a 10-second episode at 1 kHz physics,
// median over seeds; (2) with --grid, the outcome rates over seeds x scenarios x mistakes
// with and without the oracle correction. Prints one JSON object.
//   h2r-bench-sim [--seeds N] [--grid] [--scenario kitchen|factory] [--mistake NAME]
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/episode.h"
#include "sim/offline.h"

namespace {

using h2r::Mistake;
using h2r::Scenario;

int Usage() {
  std::fprintf(stderr,
               "usage: h2r-bench-sim [--seeds N] [--grid] [--scenario kitchen|factory] "
               "[--mistake none|wrong_action|wrong_region|wrong_pose|wrong_spatial_relation] "
               "[--verbose]\n");
  return 2;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  bool grid = false, verbose = false;
  std::vector<Scenario> scenarios = {Scenario::kKitchen, Scenario::kFactory};
  std::vector<Mistake> mistakes = {Mistake::kNone, Mistake::kWrongAction, Mistake::kWrongRegion,
                                   Mistake::kWrongPose, Mistake::kWrongSpatialRelation};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
      if (seeds <= 0) return Usage();
    } else if (a == "--grid") {
      grid = true;
    } else if (a == "--verbose") {
      verbose = true;
    } else if (a == "--scenario" && i + 1 < argc) {
      const auto s = h2r::Parse<Scenario>(argv[++i]);
      if (!s) return Usage();
      scenarios = {*s};
    } else if (a == "--mistake" && i + 1 < argc) {
      const auto m = h2r::Parse<Mistake>(argv[++i]);
      if (!m) return Usage();
      mistakes = {*m};
    } else {
      return Usage();
    }
  }
  nlohmann::json out;
  // (1) Speed: a 10-second window of a mistake-free episode at 1 kHz, per seed.
  {
    std::vector<double> rtf, cpu_rtf;
    for (int seed = 1; seed <= seeds; ++seed) {
      for (Scenario sc : scenarios) {
        h2r::sim::EpisodeConfig c;
        c.scenario = sc;
        c.seed = seed;
        c.physics_dt_s = 0.001;
        c.max_sim_time_s = 10.0;
        const std::clock_t cpu0 = std::clock();
        const h2r::sim::OfflineResult r = h2r::sim::RunOffline(c, false);
        const double cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
        rtf.push_back(r.real_time_factor);
        cpu_rtf.push_back(cpu_s > 0 ? r.sim_time_s / cpu_s : 0);
      }
    }
    out["speed"] = {{"episode_sim_s", 10.0},
                    {"physics_hz", 1000},
                    {"runs", rtf.size()},
                    {"median_real_time_factor", Median(rtf)},
                    {"min_real_time_factor", *std::min_element(rtf.begin(), rtf.end())},
                    // Sim time over this process's CPU time: what the machine's load leaves out.
                    {"median_cpu_real_time_factor", Median(cpu_rtf)}};
  }
  // (2) Outcome rates.
  if (grid) {
    nlohmann::json cells = nlohmann::json::array();
    for (Scenario sc : scenarios) {
      for (Mistake m : mistakes) {
        for (bool oracle : {false, true}) {
          if (m == Mistake::kNone && oracle) continue;
          int success = 0;
          std::map<std::string, int> reasons;
          for (int seed = 1; seed <= seeds; ++seed) {
            h2r::sim::EpisodeConfig c;
            c.scenario = sc;
            c.mistake = m;
            c.seed = seed;
            const h2r::sim::OfflineResult r = h2r::sim::RunOffline(c, oracle);
            success += r.success ? 1 : 0;
            reasons[r.reason] += 1;
            if (verbose) {
              std::fprintf(stderr, "%s %s seed=%d oracle=%d: %s (%s) t=%.1f vis=%.2f fix=%.2f %s\n",
                           std::string(h2r::Name(sc)).c_str(), std::string(h2r::Name(m)).c_str(),
                           seed, oracle, r.reason.c_str(), r.detail.c_str(), r.sim_time_s,
                           r.visible_at_s, r.corrected_at_s, r.correction_error.c_str());
            }
          }
          cells.push_back({{"scenario", h2r::Name(sc)},
                           {"mistake", h2r::Name(m)},
                           {"oracle", oracle},
                           {"seeds", seeds},
                           {"success_rate", static_cast<double>(success) / seeds},
                           {"reasons", reasons}});
        }
      }
    }
    out["grid"] = cells;
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
