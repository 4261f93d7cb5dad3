// h2r-bench-wake: how late a thread wakes from an absolute-time sleep on this machine, the
// floor under `h2r replay --rate R` timing (which sleeps to each message's moment). Measured at
// normal priority and, when permitted, at the replay's real-time priority (SCHED_FIFO 10), with
// the replay's method too: sleep to 200 us before the moment, then spin. Prints one JSON line,
// then a table (microseconds).
#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace {

int64_t NowNs() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

void SleepTo(int64_t t) {
  const timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

// Lateness of `n` wake-ups `period_ns` apart; `spin_ns` > 0 sleeps to that much before each
// moment and spins the rest, as the replay does.
std::vector<double> Measure(int n, int64_t period_ns, int64_t spin_ns) {
  std::vector<double> late_us;
  late_us.reserve(static_cast<size_t>(n));
  int64_t next = NowNs() + period_ns;
  for (int i = 0; i < n; ++i) {
    SleepTo(next - spin_ns);
    while (NowNs() < next) {
    }
    late_us.push_back(static_cast<double>(NowNs() - next) * 1e-3);
    next += period_ns;
  }
  std::sort(late_us.begin(), late_us.end());
  return late_us;
}

double Quantile(const std::vector<double>& sorted, double q) {
  return sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * sorted.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-bench-wake: wake-up lateness of absolute-time sleeps on this machine (the "
               "floor under replay timing)"};
  double seconds = 10;
  int period_us = 1000;
  app.add_option("--seconds", seconds, "seconds per variant (default 10)")->check(CLI::PositiveNumber);
  app.add_option("--period-us", period_us, "microseconds between wake-ups (default 1000)")
      ->check(CLI::Range(50, 1'000'000));
  CLI11_PARSE(app, argc, argv);
  const int n = std::max(1, static_cast<int>(seconds * 1e6 / period_us));
  const int64_t period_ns = int64_t{period_us} * 1000;

  struct Variant {
    std::string name;
    bool realtime;
    int64_t spin_ns;
  };
  sched_param fifo{};
  fifo.sched_priority = 10;
  const bool rt_permitted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo) == 0;
  sched_param normal{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
  std::vector<Variant> variants = {{"normal", false, 0}};
  if (rt_permitted) {
    variants.push_back({"fifo10", true, 0});
    variants.push_back({"fifo10+spin200us", true, 200'000});
  }
  nlohmann::json results = nlohmann::json::object();
  std::vector<std::pair<std::string, std::vector<double>>> table;
  for (const Variant& v : variants) {
    pthread_setschedparam(pthread_self(), v.realtime ? SCHED_FIFO : SCHED_OTHER,
                          v.realtime ? &fifo : &normal);
    std::fprintf(stderr, "  %s: %d wake-ups, %d us apart...\n", v.name.c_str(), n, period_us);
    const std::vector<double> late = Measure(n, period_ns, v.spin_ns);
    results[v.name] = {{"p50_us", Quantile(late, 0.5)}, {"p99_us", Quantile(late, 0.99)},
                       {"p999_us", Quantile(late, 0.999)}, {"max_us", late.back()},
                       {"over_1ms", std::count_if(late.begin(), late.end(),
                                                  [](double us) { return us > 1000; })}};
    table.emplace_back(v.name, late);
  }
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
  std::printf("%s\n", nlohmann::json({{"bench", "wake"},
                                      {"wakeups", n},
                                      {"period_us", period_us},
                                      {"realtime_permitted", rt_permitted},
                                      {"lateness", results}})
                          .dump()
                          .c_str());
  std::printf("wake-up lateness, %d wake-ups %d us apart (microseconds)%s\n", n, period_us,
              rt_permitted ? "" : "; real-time priority not permitted here");
  std::printf("  %-18s %9s %9s %9s %9s %9s\n", "variant", "p50", "p99", "p99.9", "max", ">1 ms");
  for (const auto& [name, late] : table) {
    std::printf("  %-18s %9.1f %9.1f %9.1f %9.1f %9ld\n", name.c_str(), Quantile(late, 0.5),
                Quantile(late, 0.99), Quantile(late, 0.999), late.back(),
                std::count_if(late.begin(), late.end(), [](double us) { return us > 1000; }));
  }
  return 0;
}
