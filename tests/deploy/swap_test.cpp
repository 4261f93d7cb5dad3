// Swapping one service: live (the LSTM encoder stopped mid-study and a bag-of-words encoder
// started in its place; the study carries on and says who served each episode) and offline
// (a study's recordings replayed into a candidate correction path, compared episode by
// episode with `h2r score --compare`).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace h2r {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using testing::ServicesOnDomain;
using testing::Slurp;
using testing::Spawn;
using testing::Stop;
using testing::Wait;

int PrivateDomain(int offset) { return testing::PrivateDomain(61, 20, offset); }
fs::path TempDir(const std::string& name) { return testing::TempPath("swap", name); }

const std::string kBin = H2R_BIN_DIR;

// Services this test starts itself use the loopback configuration, as `h2r study`'s do.
class LoopbackEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    setenv("CYCLONEDDS_URI",
           ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  }
};
const auto* const kLoopback = ::testing::AddGlobalTestEnvironment(new LoopbackEnvironment);

TEST(Swap, LiveEncoderSwapMidStudy) {
  const int domain = PrivateDomain(0);
  const fs::path out = TempDir("live"), log = TempDir("live.log"), enc_log = TempDir("bow.log");
  const pid_t study = Spawn({kBin + "/h2r", "study", "--participants", "3", "--grid", "paper",
                             "--seed", "5", "--domain", std::to_string(domain), "--out",
                             out.string(), "--swap-grace", "120"},
                            log);
  // Two episodes served by the LSTM encoder, then the swap (the bag-of-words encoder fits itself
  // at start: 10 s on an idle machine, 27 s seen on a loaded one; hence the longer grace).
  pid_t lstm = 0;
  for (int i = 0; i < 1200 && lstm == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    if (Slurp(log).find("[   2/12]") == std::string::npos) continue;
    const auto pids = ServicesOnDomain(domain, "h2r-language-encoder");
    if (!pids.empty()) lstm = pids.front();
  }
  ASSERT_NE(lstm, 0) << Slurp(log);
  ASSERT_EQ(kill(lstm, SIGTERM), 0);
  const pid_t bow = Spawn({kBin + "/h2r-language-encoder", "--encoder", "bow", "--domain",
                           std::to_string(domain)},
                          enc_log);
  const int code = Wait(study, 600s);
  Stop(bow);
  ASSERT_EQ(code, 0) << Slurp(log) << Slurp(enc_log);
  const auto report = nlohmann::json::parse(Slurp(out / "report.json"));
  ASSERT_EQ(report["episodes"].size(), 12u);
  std::set<std::string> encoders;
  int by_lstm = 0, by_bow = 0, gap = 0;
  for (const auto& e : report["episodes"]) {
    if (e["reason"] == "service_gap") {
      ++gap;
      EXPECT_NE(e["detail"].get<std::string>().find("h2r-language-encoder was being swapped"),
                std::string::npos) << e.dump();
      continue;
    }
    EXPECT_NE(e["reason"], "not_run") << e.dump();
    EXPECT_NE(e["reason"], "no_outcome") << e.dump();
    std::string encoder;
    for (const auto& s : e["served_by"]) {
      if (s.get<std::string>().rfind("h2r-language-encoder@", 0) == 0) encoder = s;
    }
    ASSERT_FALSE(encoder.empty()) << "every corrected episode names its encoder: " << e.dump();
    encoders.insert(encoder);
    (encoder.ends_with("+bow") ? by_bow : by_lstm)++;
  }
  EXPECT_GE(by_lstm, 2) << report["episodes"].dump();
  EXPECT_GE(by_bow, 1) << report["episodes"].dump();
  EXPECT_EQ(encoders.size(), 2u);
  // A participant's episodes run one after another and no episode starts while the gap is open,
  // so at most one episode per participant (3) was in flight to miss its correction. How many
  // of those reach their reminder during the gap depends on the machine's speed and on how
  // many simulators share the work (two by default).
  EXPECT_LE(gap, 3) << "only episodes in flight during the swap may miss their correction";
  ASSERT_EQ(report["study"]["service_gaps"].size(), 1u) << report["study"].dump();
  EXPECT_EQ(report["study"]["service_gaps"][0]["service"], "h2r-language-encoder");
  EXPECT_FALSE(report["study"]["service_gaps"][0]["to_s"].is_null());
  // The encodings name the two models too.
  std::set<std::string> versions(report["model_versions"].begin(), report["model_versions"].end());
  EXPECT_EQ(versions.size(), 2u) << report["model_versions"].dump();
  EXPECT_NE(Slurp(enc_log).find("bag of words"), std::string::npos) << Slurp(enc_log);
  EXPECT_TRUE(ServicesOnDomain(domain, "h2r-language-encoder").empty());
  fs::remove_all(out);
  fs::remove(log);
  fs::remove(enc_log);
}

TEST(Swap, OfflineAbOfTwoEncoders) {
  const int domain = PrivateDomain(1);
  const fs::path study = TempDir("ab-study"), log = TempDir("ab.log");
  ASSERT_EQ(Wait(Spawn({kBin + "/h2r", "study", "--participants", "1", "--grid", "paper",
                        "--seed", "3", "--domain", std::to_string(domain), "--out",
                        study.string()},
                       log),
                 600s),
            0)
      << Slurp(log);
  const std::string script = std::string(H2R_SOURCE_DIR) + "/deploy/ab-offline.sh";
  auto run_ab = [&](const std::string& manifest, const fs::path& out) {
    const std::string cmd = script + " --bin " + kBin + " --recordings " +
                            (study / "recordings").string() + " --out " + out.string() +
                            " --domain " + std::to_string(PrivateDomain(2)) + " --manifest " +
                            H2R_SOURCE_DIR + "/deploy/manifests/" + manifest + " > " +
                            (out.string() + ".log") + " 2>&1";
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  // Control: the same LSTM path replayed reproduces what the network decided: the attention
  // peak and the kind of correction of every episode. (The object or place a correction
  // names comes from the corrector's newest WorldState, and a replay keeps playing the world
  // after the original correction, so that part may differ when the replayed path is slower
  // than the study's was: README, "Swapping one service".)
  const fs::path same = TempDir("ab-lstm");
  ASSERT_EQ(run_ab("candidate-lstm.yaml", same), 0) << Slurp(same.string() + ".log");
  const auto control = nlohmann::json::parse(Slurp(same / "compare.json"));
  EXPECT_EQ(control["summary"]["episodes_in_both"], 4) << control["summary"].dump();
  for (const auto& e : control["episodes"]) {
    EXPECT_EQ(e["a"]["attention_peak_cell"], e["b"]["attention_peak_cell"]) << Slurp(same / "compare.md");
    EXPECT_EQ(e["a"]["correction_kind"], e["b"]["correction_kind"]) << Slurp(same / "compare.md");
    EXPECT_EQ(e["a"]["encoding_status"], e["b"]["encoding_status"]);
  }
  // The bag-of-words candidate: every episode decided again, by the new version.
  const fs::path bow = TempDir("ab-bow");
  ASSERT_EQ(run_ab("candidate-encoder.yaml", bow), 0) << Slurp(bow.string() + ".log");
  const auto c = nlohmann::json::parse(Slurp(bow / "compare.json"));
  EXPECT_EQ(c["summary"]["episodes_in_both"], 4) << c["summary"].dump();
  for (const auto& e : c["episodes"]) {
    EXPECT_FALSE(e["b"]["correction"].is_null()) << e.dump();
    EXPECT_TRUE(e["b"]["outcome"].is_null()) << "a replay has no outcome: " << e.dump();
    EXPECT_FALSE(e["a"]["outcome"].is_null()) << e.dump();
  }
  bool bow_version = false, lstm_in_b = false;
  for (const auto& v : c["b"]["versions"]) {
    bow_version |= v.get<std::string>().ends_with("+bow");
    lstm_in_b |= v.get<std::string>().rfind("h2r-language-encoder@", 0) == 0 &&
                 !v.get<std::string>().ends_with("+bow");
  }
  EXPECT_TRUE(bow_version) << c["b"]["versions"].dump();
  EXPECT_FALSE(lstm_in_b) << c["b"]["versions"].dump();
  const std::string md = Slurp(bow / "compare.md");
  EXPECT_NE(md.find("| episode | case | A peak |"), std::string::npos) << md;
  EXPECT_NE(md.find("4 episodes in both"), std::string::npos) << md;
  for (const fs::path& p : {study, same, bow}) fs::remove_all(p);
  for (const fs::path& p : {log, fs::path(same.string() + ".log"), fs::path(bow.string() + ".log")}) {
    fs::remove(p);
  }
}

}  // namespace
}  // namespace h2r
