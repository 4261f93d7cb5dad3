// DDS Security end to end (docs/security.md): a secure `h2r study` on loopback with two
// intruders on its domain, one with no credentials and one with a stolen valid identity (the
// renderer's) that has no permission to command the arm; the same study without security as
// the reference; and bad credentials, which must be one readable error and a non-zero exit.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "bus/security.h"
#include "tests/support/process.h"

namespace h2r {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using testing::RunCommand;
using testing::ServicesOnDomain;
using testing::Slurp;
using testing::Spawn;
using testing::Stop;
using testing::Wait;

// This test's band: 91-100 (tests/support/process.h).
int PrivateDomain(int offset) { return testing::PrivateDomain(91, 10, offset); }
// This run's temporary path `name` (Fresh: with whatever was there removed first).
fs::path Temp(const std::string& name) {
  return fs::temp_directory_path() / ("h2r-secure-" + std::to_string(getpid()) + "-" + name);
}
fs::path Fresh(const std::string& name) { return testing::TempPath("secure", name); }
const std::string kBin = H2R_BIN_DIR;
const std::string kLoopback = "file://" + std::string(H2R_SOURCE_DIR) +
                              "/deploy/cyclonedds/loopback.xml";

// A fresh PKI (deploy/security/make-pki.sh), made once per test binary run.
fs::path MakePki(const std::string& name, const std::string& options = "") {
  const fs::path dir = Fresh(name);
  const auto [rc, out] = RunCommand(std::string(H2R_SOURCE_DIR) + "/deploy/security/make-pki.sh " +
                                    dir.string() + " " + options + " 2>&1");
  EXPECT_EQ(rc, 0) << out;
  return dir;
}

std::vector<std::string> StudyArgs(int domain, const fs::path& out) {
  return {kBin + "/h2r", "study", "--participants", "1", "--grid", "paper", "--seed", "7",
          "--domain", std::to_string(domain), "--out", out.string()};
}

// Starts the intruder with CYCLONEDDS_URI = `uri` (the environment is the child's own).
pid_t StartIntruder(const std::string& uri, int domain, const fs::path& out,
                    const std::vector<std::string>& episodes, bool listen_only) {
  std::vector<std::string> args = {"/usr/bin/env", "CYCLONEDDS_URI=" + uri,
                                   kBin + "/../tests/h2r-test-secure-intruder", "--domain",
                                   std::to_string(domain), "--out", out.string()};
  for (const std::string& e : episodes) args.insert(args.end(), {"--episode", e});
  if (listen_only) args.push_back("--listen-only");
  return Spawn(args, out.string() + ".log");
}

json ReadJson(const fs::path& p) {
  const std::string text = Slurp(p);
  EXPECT_FALSE(text.empty()) << p;
  return text.empty() ? json::object() : json::parse(text);
}

// Per recording (by file name): the message count of each control topic.
std::map<std::string, std::map<std::string, int>> ControlCounts(const fs::path& recordings) {
  std::map<std::string, std::map<std::string, int>> counts;
  for (const auto& f : fs::directory_iterator(recordings)) {
    const auto [rc, out] = RunCommand(kBin + "/h2r info --json " + f.path().string());
    EXPECT_EQ(rc, 0) << f.path();
    if (rc != 0) continue;
    auto& c = counts[f.path().filename().string()];
    for (const auto& ch : json::parse(out)["channels"]) {
      const std::string topic = ch["topic"];
      if (topic == "h2r/CorrectionCommand" || topic == "h2r/EpisodeOutcome" ||
          topic == "h2r/TrustReport" || topic == "h2r/EpisodeRequest" ||
          topic == "h2r/Reminder") {
        c[topic] = ch["count"];
      }
    }
  }
  return counts;
}

std::map<std::string, json> ByEpisode(const json& report) {
  std::map<std::string, json> m;
  for (const auto& e : report["episodes"]) m[e["episode_id"]] = e;
  return m;
}

TEST(SecureStudy, IntrudersAreShutOutAndOutcomesEqualAnInsecureStudy) {
  const fs::path pki = MakePki("pki");
  const int plain_domain = PrivateDomain(0), secure_domain = PrivateDomain(1);

  // 1. The reference, without security, with a listening intruder: on an open domain it
  //    matches the study's writers and hears the world.
  const fs::path plain = Fresh("plain");
  const pid_t spy = StartIntruder(kLoopback, plain_domain, Temp("spy.json"), {}, true);
  const pid_t plain_study = Spawn(StudyArgs(plain_domain, plain), Temp("plain.log"));
  ASSERT_EQ(Wait(plain_study, 300s), 0) << Slurp(Temp("plain.log"));
  Stop(spy, 10s);
  const json spied = ReadJson(Temp("spy.json"));
  EXPECT_GT(spied["matched_writers"]["h2r/WorldState"].get<int>(), 0) << spied.dump();
  EXPECT_GT(spied["received"]["h2r/WorldState"].get<int>(), 0) << spied.dump();
  EXPECT_GT(spied["received"]["h2r/EpisodeOutcome"].get<int>(), 0) << spied.dump();
  const json plain_report = ReadJson(plain / "report.json");
  ASSERT_EQ(plain_report["episodes"].size(), 4u);
  std::vector<std::string> ids;
  for (const auto& e : plain_report["episodes"]) ids.push_back(e["episode_id"]);

  // 2. The secure study, with two intruders forging corrections, outcomes, trust and status
  //    for its episodes (their ids are the reference's: same seed) and for made-up ones.
  std::string renderer_xml, error;
  ASSERT_TRUE(bus::SecurityXml({pki.string(), "authenticated"}, "renderer", &renderer_xml, &error))
      << error;
  const fs::path secure = Fresh("secure");
  const pid_t stranger = StartIntruder(kLoopback, secure_domain, Temp("stranger.json"), ids, false);
  const pid_t insider = StartIntruder(bus::SecureUri(kLoopback, renderer_xml), secure_domain,
                                      Temp("insider.json"), ids, false);
  auto args = StudyArgs(secure_domain, secure);
  args.insert(args.end(), {"--secure", pki.string()});
  const pid_t secure_study = Spawn(args, Temp("secure.log"));
  const int secure_rc = Wait(secure_study, 300s);
  Stop(stranger, 10s);
  Stop(insider, 10s);
  ASSERT_EQ(secure_rc, 0) << Slurp(Temp("secure.log"));

  // Without credentials: it can make writers (its own participant), but nobody matches them,
  // and it hears nothing.
  const json s = ReadJson(Temp("stranger.json"));
  EXPECT_EQ(s["participant"], "ok") << s.dump();
  for (const char* topic : {"h2r/CorrectionCommand", "h2r/EpisodeOutcome", "h2r/TrustReport",
                            "h2r/EpisodeStatus", "h2r/EpisodeRequest"}) {
    EXPECT_EQ(s["writers"][topic], "ok") << topic << " " << s.dump();
    EXPECT_GT(s["sent"][topic].get<int>(), 0) << topic << " " << s.dump();
    EXPECT_EQ(s["matched_readers"][topic], 0) << topic << " " << s.dump();
  }
  for (const auto& [topic, n] : s["received"].items()) EXPECT_EQ(n, 0) << topic << s.dump();
  for (const auto& [topic, n] : s["matched_writers"].items()) EXPECT_EQ(n, 0) << topic << s.dump();

  // With the renderer's identity: authenticated (it hears the world, which the renderer may
  // read), but every writer that would command the arm or write the results is refused, and
  // so are the readers of the human's words.
  const json i = ReadJson(Temp("insider.json"));
  EXPECT_EQ(i["participant"], "ok") << i.dump();
  for (const char* topic : {"h2r/CorrectionCommand", "h2r/EpisodeOutcome", "h2r/TrustReport",
                            "h2r/EpisodeStatus", "h2r/EpisodeRequest"}) {
    EXPECT_TRUE(i["writers"].contains(topic)) << topic << " " << i.dump();
    EXPECT_NE(i["writers"][topic], "ok") << topic << " " << i.dump();
  }
  EXPECT_NE(i["readers"]["h2r/Reminder"], "ok") << i.dump();
  EXPECT_NE(i["readers"]["h2r/CorrectionCommand"], "ok") << i.dump();
  EXPECT_EQ(i["readers"]["h2r/WorldState"], "ok") << i.dump();
  EXPECT_GT(i["received"]["h2r/WorldState"].get<int>(), 0) << i.dump();

  // The study: the same episodes with the same outcomes as without security, served by the
  // real services only.
  const json secure_report = ReadJson(secure / "report.json");
  EXPECT_EQ(secure_report["study"]["security"]["protection"], "authenticated");
  const auto a = ByEpisode(plain_report), b = ByEpisode(secure_report);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [id, e] : a) {
    ASSERT_TRUE(b.contains(id)) << id;
    EXPECT_EQ(b.at(id)["success"], e["success"]) << id;
    EXPECT_EQ(b.at(id)["reason"], e["reason"]) << id;
    EXPECT_EQ(b.at(id)["trust"], e["trust"]) << id;
    EXPECT_EQ(b.at(id)["served_by"].size(), e["served_by"].size()) << b.at(id).dump();
    EXPECT_EQ(b.at(id).dump().find("intruder"), std::string::npos) << b.at(id).dump();
  }
  // Nothing the intruders sent was recorded: the same files (no "intruder-N" episode) with
  // the same numbers of requests, reminders, corrections, outcomes and trust reports.
  const auto plain_counts = ControlCounts(plain / "recordings");
  const auto secure_counts = ControlCounts(secure / "recordings");
  EXPECT_EQ(secure_counts, plain_counts);
  EXPECT_EQ(secure_counts.size(), 4u);
  EXPECT_TRUE(ServicesOnDomain(secure_domain).empty());
  for (const char* name : {"pki", "plain", "secure", "plain.log", "secure.log", "spy.json",
                           "spy.json.log", "stranger.json", "stranger.json.log", "insider.json",
                           "insider.json.log"}) {
    fs::remove_all(Temp(name));
  }
}

// A study with broken credentials stops at once, before any service starts, naming what is
// wrong, and exits 2.
void ExpectRefused(const std::vector<std::string>& args, const std::vector<std::string>& words) {
  const fs::path log = Fresh("refused.log");
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = Spawn(args, log);
  EXPECT_EQ(Wait(pid, 60s), 2) << Slurp(log);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 60s);
  const std::string text = Slurp(log);
  for (const std::string& w : words) EXPECT_NE(text.find(w), std::string::npos) << w << "\n" << text;
}

TEST(SecureStudy, BadCredentialsAreOneReadableErrorAndExit2) {
  const int domain = PrivateDomain(0);
  const fs::path pki = MakePki("pki-bad");
  auto study = [&](const fs::path& dir, const std::string& protection = "authenticated") {
    auto args = StudyArgs(domain, Temp("bad-out"));
    args.insert(args.end(), {"--secure", dir.string(), "--protection", protection});
    return args;
  };
  // A missing certificate.
  fs::remove(pki / "corrector" / "cert.pem");
  ExpectRefused(study(pki), {"identity 'corrector'", "cert.pem"});
  // No such PKI.
  ExpectRefused(study(Temp("nowhere")), {"no such PKI directory"});
  // A governance file whose signed text was changed.
  {
    std::string g = Slurp(pki / "governance-encrypted.p7s");
    const size_t at = g.find("<enable_join_access_control>true");
    ASSERT_NE(at, std::string::npos);
    g.replace(at, 33, "<enable_join_access_control>fals");
    std::ofstream(pki / "governance-encrypted.p7s") << g;
  }
  ExpectRefused(study(pki, "encrypted"),
                {"cannot join DDS domain", "governance or permissions file is not signed"});
  // Expired certificates.
  const fs::path expired = MakePki("pki-expired", "--expired");
  ExpectRefused(study(expired), {"cannot join DDS domain", "xpired"});
  // The same through h2r launch.
  ExpectRefused({kBin + "/h2r", "launch", "--domain", std::to_string(domain), "--services",
                 "h2r-corrector", "--secure", expired.string()},
                {"h2r launch", "identity 'corrector'"});
  EXPECT_TRUE(ServicesOnDomain(domain).empty());
  for (const char* name : {"pki-bad", "pki-expired", "bad-out", "refused.log"}) {
    fs::remove_all(Temp(name));
  }
}

}  // namespace
}  // namespace h2r
