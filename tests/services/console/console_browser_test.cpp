// Real people's side in real browsers: `h2r study --console` over every service process with two
// scripted participants in Debian's Chromium (js/participants.mjs), and hostile clients against a
// lone h2r-console (js/hostile.mjs). The browsers come from the system, never a download; the
// node packages from `npm ci` in js/ (deploy/test.sh).
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/recorder/reference_readers.h"
#include "tests/support/process.h"

namespace h2r {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using testing::Slurp;
using testing::Spawn;
using testing::Wait;

int PrivateDomain(int offset) { return testing::PrivateDomain(161, 40, offset); }
fs::path TempDir(const std::string& name) { return testing::FreshTempDir("console-test", name); }

// A port nobody listens on now (the kernel's choice).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

bool WaitForFile(const fs::path& p, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (fs::exists(p) && fs::file_size(p) > 0) return true;
    std::this_thread::sleep_for(200ms);
  }
  return false;
}

const std::string kJs = H2R_CONSOLE_JS_DIR;

void RequireTools() {
  setenv("PUPPETEER_SKIP_DOWNLOAD", "1", 1);  // the browser is Debian's, never a download
  ASSERT_TRUE(fs::exists(kJs + "/node_modules/puppeteer-core"))
      << "run `PUPPETEER_SKIP_DOWNLOAD=1 npm ci` in " << kJs << " (deploy/test.sh does)";
  ASSERT_TRUE(fs::exists("/usr/bin/chromium-headless-shell") || fs::exists("/usr/bin/chromium"))
      << "apt-get install chromium-headless-shell (deploy/install.sh)";
}

TEST(ConsoleBrowser, TwoParticipantsInRealBrowsersRunThePaperCases) {
  RequireTools();
  const int domain = PrivateDomain(0);
  const fs::path out = TempDir("study");
  const std::string listen = "127.0.0.1:" + std::to_string(FreePort());
  const pid_t study = Spawn({std::string(H2R_BIN_DIR) + "/h2r", "study", "--console",
                             "--participants", "2", "--grid", "paper", "--listen", listen,
                             "--domain", std::to_string(domain), "--out", out.string(), "--seed",
                             "11"},
                            out / "study.log");
  ASSERT_TRUE(WaitForFile(out / "console" / "address.json", 120s)) << Slurp(out / "study.log");
  const auto address = nlohmann::json::parse(Slurp(out / "console" / "address.json"));
  const fs::path shots = out / "shots";
  const pid_t people = Spawn({"node", kJs + "/participants.mjs", "--url", address["url"],
                              "--people", "2", "--shots", shots.string(), "--result",
                              (out / "participants.json").string()},
                             out / "participants.log", kJs);
  const int people_code = Wait(people, 800s);
  if (people_code != 0) kill(-study, SIGINT);
  const int study_code = Wait(study, 120s);
  ASSERT_EQ(people_code, 0) << Slurp(out / "participants.log") << "\n---\n"
                            << Slurp(out / "study.log");
  ASSERT_EQ(study_code, 0) << Slurp(out / "study.log");

  const auto people_json = nlohmann::json::parse(Slurp(out / "participants.json"));
  const auto report = nlohmann::json::parse(Slurp(out / "report.json"));
  ASSERT_EQ(report["episodes"].size(), 8u) << report.dump(1);
  std::map<std::string, nlohmann::json> by_id;
  for (const auto& e : report["episodes"]) by_id[e["episode_id"].get<std::string>()] = e;
  const std::string csv = Slurp(out / "trust.csv");

  // The recordings, read back by `h2r score`: the same words in them.
  const auto [score_code, score_json] = testing::RunCommand(
      std::string(H2R_BIN_DIR) + "/h2r score '" + (out / "recordings").string() +
      "' --json 2>/dev/null");
  ASSERT_EQ(score_code, 0) << score_json;
  const auto scored = nlohmann::json::parse(score_json);
  std::map<std::string, nlohmann::json> recorded;
  for (const auto& e : scored["episodes"]) recorded[e["episode_id"].get<std::string>()] = e;

  ASSERT_EQ(people_json["participants"].size(), 2u);
  std::set<std::string> ids, stopped;
  for (const auto& p : people_json["participants"]) {
    const std::string pid = p["id"];
    ids.insert(pid);
    EXPECT_TRUE(p["errors"].empty()) << p["errors"];
    EXPECT_EQ(p["episodes"].size(), 4u) << p.dump(1);
    EXPECT_GT(p["frames"].get<int>(), 20) << pid;
    EXPECT_EQ(p["foreign_frames"], 0) << pid << ": saw frames of another participant's episode";
    EXPECT_TRUE(p["pwned"].is_null()) << "markup in a reminder ran as script on " << pid;
    for (const auto& e : p["episodes"]) {
      const std::string id = e["id"];
      EXPECT_NE(id.find(pid), std::string::npos) << id << " is not " << pid << "'s";
      ASSERT_TRUE(by_id.contains(id)) << id;
      const auto& r = by_id[id];
      EXPECT_EQ(r["participant"], pid);
      EXPECT_NE(r["reason"], "not_run") << r.dump();
      if (!e["words"].empty()) {
        // The participant's own words, as typed, in the report and in the recording.
        EXPECT_EQ(r["reminder"], e["words"][0]) << r.dump();
        ASSERT_TRUE(recorded.contains(id)) << id;
        EXPECT_EQ(recorded[id]["reminder"], e["words"][0]);
        stopped.insert(id);
      }
      EXPECT_EQ(r["trust"]["before"], e["before"]) << r.dump();
      EXPECT_EQ(r["trust"]["after"], e["after"]) << r.dump();
      const std::string row = pid + "," + std::string(r["scenario"]) + "," +
                              std::to_string(r["case"].get<int>()) + ",";
      EXPECT_NE(csv.find(row + "before," + std::to_string(e["before"].get<int>())),
                std::string::npos) << row << "\n" << csv;
      EXPECT_NE(csv.find(row + "after," + std::to_string(e["after"].get<int>())),
                std::string::npos) << row << "\n" << csv;
      EXPECT_TRUE(fs::exists(out / "recordings" / (id + ".mcap"))) << id;
    }
  }
  EXPECT_TRUE(ids.contains("ada-lovelace"));  // an entered id
  // The second participant tried the first one's episode, with its own token and with theirs.
  const auto& second = people_json["participants"][1];
  std::set<std::string> refused;
  for (const auto& r : second["refused"]) refused.insert(r.get<std::string>());
  if (!second["tried"].is_null()) {
    EXPECT_TRUE(refused.contains("not_your_episode")) << second["refused"];
    EXPECT_TRUE(refused.contains("foreign_token")) << second["refused"];
  }
  // Markup in a reminder is shown as text on the researcher's page, and runs nowhere.
  EXPECT_NE(people_json["monitor"]["text"].get<std::string>().find("<script>window.__pwned"),
            std::string::npos);
  EXPECT_TRUE(people_json["monitor"]["pwned"].is_null());
  EXPECT_EQ(people_json["monitor"]["injected_elements"], 0);
  // The reference readers (npm's @mcap/core and Foxglove's omgidl decoder, tests/recorder/js)
  // decode every message of the recordings from the schemas stored in them, the new
  // h2r/Interruption among them (one at least in each episode the participant stopped).
  if (const std::string why = recorder::testing::ReferenceReadersMissing(); !why.empty()) {
    std::printf("reference readers not run: %s\n", why.c_str());
  } else {
    std::vector<std::string> files;
    for (const auto& f : fs::directory_iterator(out / "recordings")) {
      if (f.path().extension() == ".mcap") files.push_back(f.path().string());
    }
    EXPECT_EQ(files.size(), 8u);
    const auto [rc, output] = testing::RunCommand(recorder::testing::ReferenceReaderCommand(files));
    EXPECT_EQ(rc, 0) << output;
    std::istringstream lines(output);
    std::string line;
    size_t read = 0, interruptions = 0;
    while (std::getline(lines, line)) {
      if (line.empty() || line[0] != '{') continue;
      const auto j = nlohmann::json::parse(line);
      ++read;
      EXPECT_EQ(j.value("decode_errors", -1), 0) << line;
      const std::string id = fs::path(j.value("file", "")).stem().string();
      const int n = j["channels"].value("h2r/Interruption", 0);
      interruptions += n;
      if (stopped.contains(id)) {
        EXPECT_GE(n, 1) << id << ": no Interruption recorded\n" << line;
      }
    }
    EXPECT_EQ(read, files.size()) << output;
    std::printf("reference readers: %zu recordings decoded, %zu Interruptions among them\n", read,
                interruptions);
  }
  for (const char* f : {"participant-watching.png", "participant-stopped.png", "monitor.png"}) {
    EXPECT_TRUE(fs::exists(shots / f)) << f;
  }
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_TRUE(fs::exists(out / "trust_curves.png"));
  if (const char* keep = std::getenv("H2R_CONSOLE_SHOTS")) {
    fs::create_directories(keep);
    for (const auto& f : fs::directory_iterator(shots)) {
      fs::copy_file(f.path(), fs::path(keep) / f.path().filename(),
                    fs::copy_options::overwrite_existing);
    }
  }
  // A study's recordings are 100-300 MB: kept only when something failed, to look into.
  if (!::testing::Test::HasFailure()) fs::remove_all(out);
}

TEST(ConsoleBrowser, HostileClientsAreRefusedCountedAndTheServiceServesOn) {
  RequireTools();
  const int domain = PrivateDomain(1);
  const fs::path dir = TempDir("hostile");
  // A plan of four places; no other service is needed for what a client may send.
  nlohmann::json plan = {{"study_id", "s1"}, {"slots", nlohmann::json::array()}};
  for (const char* p : {"p001", "p002", "p003", "p004"}) {
    plan["slots"].push_back(
        {{"participant", p},
         {"episodes", {{{"episode_id", std::string("s1-") + p + "-kitchen-wrong_action"},
                        {"scenario", "kitchen"}, {"mistake", "wrong_action"}, {"seed", 5},
                        {"case_number", 1}}}}});
  }
  std::ofstream(dir / "plan.json") << plan.dump();
  const std::string listen = "127.0.0.1:" + std::to_string(FreePort());
  const pid_t console = Spawn({std::string(H2R_BIN_DIR) + "/h2r-console", "--domain",
                               std::to_string(domain), "--plan", (dir / "plan.json").string(),
                               "--listen", listen, "--access-code", "OPEN-SESAME",
                               "--monitor-code", "RESEARCH", "--address-file",
                               (dir / "address.json").string()},
                              dir / "console.log");
  ASSERT_TRUE(WaitForFile(dir / "address.json", 30s)) << Slurp(dir / "console.log");
  const auto address = nlohmann::json::parse(Slurp(dir / "address.json"));
  const pid_t hostile = Spawn({"node", kJs + "/hostile.mjs", "--url", address["url"], "--code",
                               "OPEN-SESAME", "--monitor-code", "RESEARCH", "--result",
                               (dir / "hostile.json").string()},
                              dir / "hostile.log", kJs);
  const int code = Wait(hostile, 120s);
  // The service is still up after all of it, and stops cleanly.
  int status = 0;
  const bool alive = waitpid(console, &status, WNOHANG) == 0;
  kill(console, SIGTERM);
  const int console_code = Wait(console, 20s);
  EXPECT_EQ(code, 0) << Slurp(dir / "hostile.log") << "\n---\n" << Slurp(dir / "console.log");
  EXPECT_TRUE(alive) << Slurp(dir / "console.log");
  EXPECT_EQ(console_code, 0) << Slurp(dir / "console.log");
  // Refusals are logged, a flood without a line per message.
  const std::string log = Slurp(dir / "console.log");
  EXPECT_NE(log.find("refused foreign_token"), std::string::npos);
  EXPECT_NE(log.find("refused too_large"), std::string::npos);
  EXPECT_NE(log.find("refused origin"), std::string::npos);
  EXPECT_LT(std::count(log.begin(), log.end(), '\n'), 200) << "a flood logged line by line";
  // The refusals as the console counted them (docs/console.md quotes them).
  const auto result = nlohmann::json::parse(Slurp(dir / "hostile.json"), nullptr, false);
  if (!result.is_discarded() && result.contains("refused")) {
    std::printf("refused: %s\n", result["refused"].dump().c_str());
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace h2r
