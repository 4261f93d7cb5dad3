// Launch manifests: the shipped ones load, bad ones are refused with the line, unicast
// discovery configurations name the group's address and every peer, and `h2r launch
// --manifest --host` starts exactly the group's services.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "launch.h"

#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;
using h2r::front::LoadManifest;
using h2r::front::Manifest;

const std::string kManifests = std::string(H2R_SOURCE_DIR) + "/deploy/manifests/";

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("h2r-manifest-" + std::to_string(getpid()) + "-" + name);
  std::ofstream(p) << text;
  return p;
}

// Runs a command; returns its exit status and stdout+stderr.
std::pair<int, std::string> RunCommand(const std::string& command) {
  return h2r::testing::RunCommand(command + " 2>&1");
}

TEST(Manifest, ShippedManifestsLoad) {
  for (const char* name : {"one-host.yaml", "three-hosts.yaml", "two-simulators.yaml"}) {
    Manifest m;
    std::string error;
    ASSERT_TRUE(LoadManifest(kManifests + name, &m, &error)) << error;
    EXPECT_FALSE(m.services.empty()) << name;
  }
  Manifest m;
  std::string error;
  ASSERT_TRUE(LoadManifest(kManifests + "three-hosts.yaml", &m, &error));
  EXPECT_EQ(m.cyclonedds, "unicast");
  ASSERT_EQ(m.hosts.size(), 3u);
  std::map<std::string, std::vector<std::string>> by_host;
  for (const auto& s : m.services) by_host[s.host].push_back(s.service);
  EXPECT_EQ(by_host["sim"], (std::vector<std::string>{"h2r-simulator", "h2r-renderer"}));
  EXPECT_EQ(by_host["model"], (std::vector<std::string>{"h2r-language-encoder",
                                                        "h2r-attention-fusion", "h2r-corrector"}));
  EXPECT_EQ(by_host["study"], (std::vector<std::string>{"h2r-instructor", "h2r-trust-tracker",
                                                        "h2r-recorder"}));
}

TEST(Manifest, BadManifestsNameTheLine) {
  const std::string hosts = "hosts:\n  a: {address: 10.0.0.1}\n";
  struct Case {
    std::string text, expect;
  } cases[] = {
      {hosts + "services:\n  - {service: simulator, host: a}\nhsots: 1\n", ":5: unknown key 'hsots'"},
      {hosts + "services:\n  - {service: simulator, host: a, arg: [x]}\n", ":4: unknown key 'arg'"},
      {hosts + "services:\n  - {service: simulater, host: a}\n", "unknown service 'simulater'"},
      {hosts + "services:\n  - {service: renderer, host: b}\n", ":4: host group 'b' is not under 'hosts'"},
      {hosts + "services:\n  - {host: a}\n", "needs 'service' and 'host'"},
      {"cyclonedds: unicast\nhosts:\n  a: {}\nservices:\n  - {service: renderer, host: a}\n",
       "needs an address for unicast discovery"},
      {"hosts: [a, b]\nservices: []\n", "'hosts' must map"},
      {hosts + "services:\n  - {service: renderer, host: a\n", "not valid YAML"},
      {hosts + "domain: 999\nservices:\n  - {service: renderer, host: a}\n", "domain must be 0..230"},
      {hosts + "cyclonedds: nowhere.xml\nservices:\n  - {service: renderer, host: a}\n",
       "cyclonedds must be loopback, unicast or an existing XML file"},
      {hosts + "security: /etc/pki\nservices:\n  - {service: renderer, host: a}\n",
       ":3: security must be a map with 'pki'"},
      {hosts + "security: {pki: p, protect: encrypted}\nservices:\n  - {service: renderer, host: a}\n",
       "unknown key 'protect'"},
      {hosts + "security: {pki: p, protection: secret}\nservices:\n  - {service: renderer, host: a}\n",
       ":3: protection must be 'authenticated' or 'encrypted'"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const fs::path p = Write("bad" + std::to_string(i++) + ".yaml", c.text);
    Manifest m;
    std::string error;
    EXPECT_FALSE(LoadManifest(p.string(), &m, &error)) << c.text;
    EXPECT_NE(error.find(c.expect), std::string::npos) << "got: " << error << "\nwant: " << c.expect;
    fs::remove(p);
  }
  Manifest m;
  std::string error;
  EXPECT_FALSE(LoadManifest("/nonexistent/manifest.yaml", &m, &error));
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
}

TEST(Manifest, SecurityNamesThePkiRelativeToTheManifest) {
  const fs::path p = Write("secure.yaml",
                           "hosts:\n  a: {address: 10.0.0.1}\nsecurity: {pki: pki, protection: "
                           "encrypted}\nservices:\n  - {service: corrector, host: a}\n");
  Manifest m;
  std::string error;
  ASSERT_TRUE(LoadManifest(p.string(), &m, &error)) << error;
  EXPECT_EQ(m.security.pki_dir, (p.parent_path() / "pki").string());
  EXPECT_EQ(m.security.protection, "encrypted");
  // Without `security:`, none.
  ASSERT_TRUE(LoadManifest(kManifests + "one-host.yaml", &m, &error)) << error;
  EXPECT_FALSE(m.security.enabled());
  // A manifest's PKI that is not there is refused by `h2r launch` before anything starts.
  auto [code, out] = RunCommand(std::string(H2R_BIN_DIR) + "/h2r launch --manifest " +
                                p.string() + " --host a --dry-run");
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("no such PKI directory"), std::string::npos) << out;
  fs::remove(p);
}

TEST(Manifest, UnicastConfigurationPerGroup) {
  Manifest m;
  std::string error, xml;
  ASSERT_TRUE(LoadManifest(kManifests + "three-hosts.yaml", &m, &error)) << error;
  ASSERT_TRUE(h2r::front::UnicastCycloneXml(m, "model", &xml, &error)) << error;
  EXPECT_NE(xml.find("<NetworkInterface address=\"10.99.0.2\"/>"), std::string::npos) << xml;
  for (const char* peer : {"10.99.0.1", "10.99.0.2", "10.99.0.3"}) {
    EXPECT_NE(xml.find(std::string("<Peer address=\"") + peer + "\"/>"), std::string::npos) << xml;
  }
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos);
  EXPECT_EQ(xml.find("@H2R_"), std::string::npos) << "a placeholder was left";
  EXPECT_FALSE(h2r::front::UnicastCycloneXml(m, "nowhere", &xml, &error));
}

TEST(Launch, StartsOnlyTheGroupsServices) {
  const std::string h2r = std::string(H2R_BIN_DIR) + "/h2r";
  auto [code, out] = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml --host model --dry-run");
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("CYCLONEDDS_URI=file://"), std::string::npos) << out;
  EXPECT_NE(out.find("/h2r-language-encoder --domain 0"), std::string::npos) << out;
  EXPECT_NE(out.find("/h2r-attention-fusion --domain 0"), std::string::npos) << out;
  EXPECT_NE(out.find("/h2r-corrector --domain 0"), std::string::npos) << out;
  EXPECT_EQ(out.find("h2r-simulator"), std::string::npos) << out;
  EXPECT_EQ(out.find("h2r-recorder"), std::string::npos) << out;

  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests +
                            "two-simulators.yaml --host local --domain 17 --dry-run");
  ASSERT_EQ(code, 0) << out;
  size_t sims = 0;
  for (size_t at = out.find("/h2r-simulator --domain 17"); at != std::string::npos;
       at = out.find("/h2r-simulator --domain 17", at + 1)) {
    ++sims;
  }
  EXPECT_EQ(sims, 2u) << out;
  EXPECT_NE(out.find("/h2r-recorder --domain 17 --out recordings"), std::string::npos) << out;

  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml --host model "
                            "--services corrector --dry-run");
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("/h2r-corrector"), std::string::npos) << out;
  EXPECT_EQ(out.find("/h2r-attention-fusion"), std::string::npos) << out;

  // Arguments follow --domain and the configuration file written from an inline map.
  const fs::path custom = Write("custom.yaml",
                                "hosts:\n  a: {address: 127.0.0.1}\nservices:\n"
                                "  - service: simulator\n    host: a\n    args: [--id, sim-a]\n"
                                "    config: {max_concurrent_episodes: 2}\n"
                                "  - {service: recorder, host: a, args: [--out, /tmp/rec]}\n");
  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + custom.string() + " --host a --dry-run");
  fs::remove(custom);
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("/h2r-simulator --domain 0 --config "), std::string::npos) << out;
  EXPECT_NE(out.find("h2r-simulator.yaml --id sim-a\n"), std::string::npos) << out;
  EXPECT_NE(out.find("/h2r-recorder --domain 0 --out /tmp/rec\n"), std::string::npos)
      << "the manifest's --out wins: " << out;

  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml --host study "
                            "--print-cyclonedds");
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("<NetworkInterface address=\"10.99.0.3\"/>"), std::string::npos) << out;

  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml --host nowhere");
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("no host group 'nowhere'; groups: sim model study"), std::string::npos) << out;
  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml");
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--manifest needs --host GROUP"), std::string::npos) << out;
  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests + "three-hosts.yaml --host sim "
                            "--services corrector");
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("runs no services of those named"), std::string::npos) << out;
}

// --lockstep gives the simulator, the renderer and the fusion the lockstep camera rate, as
// `h2r study` does, and --camera-rate another; the two renderers of a manifest keep their shards
// and are told the study is in lockstep (they rasterise on their own thread).
TEST(Launch, LockstepSetsTheCameraRateOfTheServicesThatFollowIt) {
  const std::string h2r = std::string(H2R_BIN_DIR) + "/h2r";
  auto [code, out] = RunCommand(h2r + " launch --manifest " + kManifests +
                                "three-hosts-two-simulators.yaml --host sim --lockstep --dry-run");
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("/h2r-simulator --domain 0 --lockstep --camera-rate 7.5"), std::string::npos)
      << out;
  EXPECT_NE(out.find("/h2r-renderer --domain 0 --shard 0/2 --lockstep --camera-rate 7.5"), std::string::npos)
      << out;
  EXPECT_NE(out.find("/h2r-renderer --domain 0 --shard 1/2 --lockstep --camera-rate 7.5"), std::string::npos)
      << out;
  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests +
                                   "three-hosts.yaml --host model --lockstep --camera-rate 15 --dry-run");
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("/h2r-attention-fusion --domain 0 --lockstep --camera-rate 15"),
            std::string::npos) << out;
  EXPECT_EQ(out.find("/h2r-corrector --domain 0 --lockstep --camera-rate"), std::string::npos)
      << out;
  std::tie(code, out) = RunCommand(h2r + " launch --manifest " + kManifests +
                                   "three-hosts.yaml --host sim --dry-run");
  ASSERT_EQ(code, 0) << out;
  EXPECT_EQ(out.find("--camera-rate"), std::string::npos) << "real time keeps 15 Hz: " << out;
}

}  // namespace
