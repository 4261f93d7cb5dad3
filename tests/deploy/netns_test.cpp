// Three hosts, each a network namespace with its own address on a bridge, multicast off:
// deploy/netns-demo.sh runs the study across them (simulator and renderer; encoder, fusion
// and corrector; instructor, trust tracker, recorder and the study) and then on one host with
// the same seed. Every episode must have the same outcome; the same again with DDS Security
// (--secure: every participant under its identity, both studies). Needs root: skipped
// otherwise.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;

using h2r::testing::Slurp;

// Runs a command; returns its exit status and stdout+stderr.
std::pair<int, std::string> RunCommand(const std::string& command) {
  return h2r::testing::RunCommand(command + " 2>&1");
}

// The probabilities of an episode of report.json; compared with a tolerance (below).
constexpr const char* kProbabilities[] = {"correction_probability", "top_solution_probability"};

// An episode of report.json without what depends on timing or on which build served it, and
// without its probabilities: when the renderer trails the simulator differently (a loaded
// machine), the fusion may lay the words over the neighbouring frame, which moves a
// probability in its 7th decimal and decides the same (h2r score --compare's definition of
// the same outcome: peak cell, correction and outcome).
nlohmann::json Decisions(nlohmann::json e) {
  for (const char* key : {"latency_ms", "alert_sim_time_s", "detail", "served_by"}) e.erase(key);
  for (const char* key : kProbabilities) e.erase(key);
  return e;
}

// `options`: more options for netns-demo.sh ("--secure").
void ThreeNamespacesSameOutcomesAsOneHost(const std::string& options) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  if (RunCommand("ip netns list").first != 0) GTEST_SKIP() << "no `ip netns` here (iproute2)";
  const fs::path out = fs::temp_directory_path() / ("h2r-netns-test-" + std::to_string(getpid()));
  fs::remove_all(out);
  // Each test binary that joins DDS has a band of domains of its own (bus_test 1-20,
  // study_test 21-60, swap_test 61-100, netns_test 101-160, the console tests 161-200, the
  // recorder tests 201-230), so tests
  // that ctest runs side by side never share a domain; the process id spreads concurrent runs of
  // one binary over its band.
  // The demo uses `domain` for three hosts and domain + 1 for one.
  const int domain = 101 + 2 * (getpid() % 30);  // 101-160; the console tests have 161-200
  // A known race outside the deployment: on a loaded machine the first frames of a freshly
  // started renderer can miss the first alert ("no camera frame at or before the alert"),
  // on one host as on three. A difference caused by it gets one more try; any other fails.
  auto startup_race = [](const nlohmann::json& report) {
    for (const auto& e : report["episodes"]) {
      if (e["detail"].is_string() &&
          e["detail"].get<std::string>().find("no camera frame") != std::string::npos) {
        return true;
      }
    }
    return false;
  };
  nlohmann::json three, one;
  for (int attempt = 1; attempt <= 2; ++attempt) {
    fs::remove_all(out);
    auto [code, text] = RunCommand(std::string(H2R_SOURCE_DIR) + "/deploy/netns-demo.sh --bin " +
                                   H2R_BIN_DIR + " --out " + out.string() +
                                   " --participants 1 --grid paper --seed 7 --compare --domain " +
                                   std::to_string(domain) + " " + options);
    if (code == 77) GTEST_SKIP() << "cannot create network namespaces here: " << text;
    // Whatever happened, the namespaces are gone.
    std::smatch m;
    const std::regex tag_re("namespaces (h2r[0-9]+)-");
    if (std::regex_search(text, m, tag_re)) {
      EXPECT_EQ(RunCommand("ip netns list").second.find(m[1].str() + "-"), std::string::npos)
          << "namespaces left behind";
    }
    if (fs::exists(out / "three-hosts" / "report.json")) {
      three = nlohmann::json::parse(Slurp(out / "three-hosts" / "report.json"));
    }
    if (fs::exists(out / "one-host" / "report.json")) {
      one = nlohmann::json::parse(Slurp(out / "one-host" / "report.json"));
    }
    if (code == 0) break;
    const bool retry = attempt == 1 && code == 1 &&
                       text.find("the episodes differ") != std::string::npos &&
                       (startup_race(three) || startup_race(one));
    if (!retry) FAIL() << text << Slurp(out / "three-hosts.log");
    std::cerr << "netns_test: a renderer start-up race changed an episode; one more try\n"
              << text << "\n";
  }
  ASSERT_EQ(three["episodes"].size(), 4u);
  ASSERT_EQ(three["episodes"].size(), one["episodes"].size());
  for (size_t i = 0; i < one["episodes"].size(); ++i) {
    EXPECT_EQ(Decisions(three["episodes"][i]), Decisions(one["episodes"][i]))
        << "episode " << one["episodes"][i]["episode_id"];
    for (const char* key : kProbabilities) {
      const auto& a = three["episodes"][i][key];
      const auto& b = one["episodes"][i][key];
      ASSERT_EQ(a.is_number(), b.is_number()) << key;
      if (a.is_number()) {
        EXPECT_NEAR(a.get<double>(), b.get<double>(), 1e-3)
            << key << " of episode " << one["episodes"][i]["episode_id"];
      }
    }
    EXPECT_NE(three["episodes"][i]["reason"], "not_run");
  }
  // Each service answered from the host the manifest put it on.
  std::map<std::string, std::string> host_of;
  for (const auto& s : three["services"]) host_of[s["service"]] = s["host"];
  // The eight services (the study's own heartbeat is not listed among them).
  EXPECT_EQ(host_of.size(), 8u) << three["services"].dump();
  EXPECT_EQ(host_of["h2r-simulator"], "h2r-sim");
  EXPECT_EQ(host_of["h2r-renderer"], "h2r-sim");
  EXPECT_EQ(host_of["h2r-language-encoder"], "h2r-model");
  EXPECT_EQ(host_of["h2r-attention-fusion"], "h2r-model");
  EXPECT_EQ(host_of["h2r-corrector"], "h2r-model");
  EXPECT_EQ(host_of["h2r-instructor"], "h2r-study");
  EXPECT_EQ(host_of["h2r-trust-tracker"], "h2r-study");
  EXPECT_EQ(host_of["h2r-recorder"], "h2r-study");
  // Unicast only: the generated configurations turned multicast off.
  const std::string xml = Slurp(out / "logs" / "model" / "cyclonedds-model.xml");
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("10.99.0.2"), std::string::npos);
  if (!options.empty()) {
    EXPECT_EQ(three["study"]["security"]["protection"], "authenticated") << three["study"].dump();
    EXPECT_EQ(one["study"]["security"]["protection"], "authenticated") << one["study"].dump();
  }
  fs::remove_all(out);
}

TEST(MultiHost, ThreeNamespacesSameOutcomesAsOneHost) { ThreeNamespacesSameOutcomesAsOneHost(""); }

// The two runs of this binary follow each other, so they share its domains.
TEST(MultiHost, ThreeNamespacesSecureSameOutcomesAsOneHost) {
  ThreeNamespacesSameOutcomesAsOneHost("--secure");
}

}  // namespace
