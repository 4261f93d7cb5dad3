// The command-line edges that must refuse or say what they skipped: `h2r study` settings that
// make no sense, `h2r recover` onto its own input, `h2r info` on a damaged file, `h2r score` of
// a folder with one damaged recording. Each runs the real binary.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bus/topics.h"
#include "mcap/writer.h"
#include "messages.h"

namespace {

namespace fs = std::filesystem;

struct CommandResult {
  int code = -1;
  std::string out, err;
};

// Runs `args` through the shell with stdout and stderr captured.
CommandResult Command(const std::string& args, const fs::path& dir) {
  const fs::path o = dir / "stdout", e = dir / "stderr";
  const int status =
      std::system((args + " > '" + o.string() + "' 2> '" + e.string() + "'").c_str());
  CommandResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream so(o), se(e);
  r.out.assign(std::istreambuf_iterator<char>(so), {});
  r.err.assign(std::istreambuf_iterator<char>(se), {});
  return r;
}

std::string H2r() { return std::string(H2R_BIN_DIR) + "/h2r"; }

class RobustCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("h2r_robust_cli_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A small whole recording of one episode (its request and outcome), like the recorder's.
  fs::path Recording(const std::string& id) {
    const fs::path path = dir_ / (id + ".mcap");
    auto w = h2r::mcap::Writer::Open(path.string(), {});
    EXPECT_TRUE(w.ok());
    auto& writer = *w.value();
    h2r::EpisodeRequest req;
    req.episode_id = id;
    req.seed = 5;
    req.mistake = h2r::Mistake::kWrongAction;
    h2r::EpisodeOutcome outcome;
    outcome.episode_id = id;
    outcome.success = true;
    outcome.reason = "success";
    const auto schema = writer.AddSchema("h2r::EpisodeRequest", "omgidl", h2r::bus::IdlText());
    const auto c1 = writer.AddChannel(schema.value(), "h2r/EpisodeRequest", "cdr", {});
    const auto c2 = writer.AddChannel(schema.value(), "h2r/EpisodeOutcome", "cdr", {});
    const std::vector<uint8_t> a = h2r::bus::SerializeCdr(req), b = h2r::bus::SerializeCdr(outcome);
    h2r::mcap::Message m;
    m.channel_id = c1.value();
    m.log_time = 1;
    m.data = a;
    EXPECT_TRUE(writer.Write(m).ok());
    m.channel_id = c2.value();
    m.log_time = 2;
    m.data = b;
    EXPECT_TRUE(writer.Write(m).ok());
    // Enough data that a cut leaves a damaged, not an empty, file.
    std::vector<uint8_t> filler(100000, 7);
    const auto c3 = writer.AddChannel(0, "test/filler", "binary", {});
    m.channel_id = c3.value();
    m.data = filler;
    for (int i = 0; i < 20; ++i) {
      m.log_time = 3 + i;
      EXPECT_TRUE(writer.Write(m).ok());
    }
    EXPECT_TRUE(writer.Close().ok());
    return path;
  }
  fs::path dir_;
};

TEST_F(RobustCli, StudyRefusesSettingsThatMakeNoSense) {
  const std::string base =
      H2r() + " study --participants 1 --domain 0 --out '" + (dir_ / "s").string() + "'";
  for (const std::string bad :
       {"--correction-deadline -5", "--correction-deadline 0", "--episode-timeout 0",
        "--episode-timeout -1", "--episode-timeout 1 --correction-deadline 2",
        "--correction-deadline nan", "--stall-timeout 1", "--max-attempts 0",
        "--simulators 0", "--simulators 17", "--simulators 2 --no-launch",
        "--camera-rate 0", "--camera-rate 7.5 --no-launch"}) {
    const CommandResult r = Command(base + " " + bad, dir_);
    EXPECT_EQ(r.code, 2) << bad << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << bad;
  }
  // Nothing was started or written.
  EXPECT_FALSE(fs::exists(dir_ / "s" / "study.json"));
  // --resume of a folder that is no study, and --resume with settings of its own.
  CommandResult r = Command(H2r() + " study --resume '" + dir_.string() + "' --domain 0", dir_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("study.json"), std::string::npos) << r.err;
  r = Command(H2r() + " study --resume '" + dir_.string() + "' --participants 3", dir_);
  EXPECT_EQ(r.code, 2) << r.err;
}

TEST_F(RobustCli, RecoverRefusesToWriteOverItsInputUnderAnyName) {
  const fs::path in = Recording("ep-1");
  const auto size = fs::file_size(in);
  fs::create_directories(dir_ / "sub");
  fs::create_symlink(in, dir_ / "link.mcap");
  fs::create_hard_link(in, dir_ / "hard.mcap");
  for (const fs::path& out : {in, dir_ / "." / "ep-1.mcap", dir_ / "sub" / ".." / "ep-1.mcap",
                              dir_ / "link.mcap", dir_ / "hard.mcap"}) {
    const CommandResult r =
        Command(H2r() + " recover '" + in.string() + "' '" + out.string() + "'", dir_);
    EXPECT_EQ(r.code, 2) << out << "\n" << r.err;
    EXPECT_NE(r.err.find("same file"), std::string::npos) << r.err;
    EXPECT_EQ(fs::file_size(in), size) << "the input was touched via " << out;
  }
  // Through a symlink given as the input, too.
  CommandResult r = Command(
      H2r() + " recover '" + (dir_ / "link.mcap").string() + "' '" + in.string() + "'", dir_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(fs::file_size(in), size);
  // A real output is written whole under its name, with no temporary left beside it.
  r = Command(H2r() + " recover '" + in.string() + "' '" + (dir_ / "fixed.mcap").string() + "'",
              dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "fixed.mcap"));
  EXPECT_FALSE(fs::exists(dir_ / "fixed.mcap.part"));
  // A failed recovery (unreadable input) leaves nothing under OUT.
  {
    std::ofstream junk(dir_ / "junk.mcap");
    junk << "not an mcap file";
  }
  r = Command(H2r() + " recover '" + (dir_ / "junk.mcap").string() + "' '" +
                  (dir_ / "out2.mcap").string() + "'",
              dir_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out2.mcap"));
  EXPECT_FALSE(fs::exists(dir_ / "out2.mcap.part"));
}

TEST_F(RobustCli, InfoFailsOnADamagedFileAndScoreSkipsItByName) {
  const fs::path good = Recording("ep-a");
  const fs::path bad = Recording("ep-b");
  fs::resize_file(bad, fs::file_size(bad) * 2 / 3);  // cut: no summary, no footer
  CommandResult r = Command(H2r() + " info '" + good.string() + "'", dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  r = Command(H2r() + " info '" + bad.string() + "'", dir_);
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_NE(r.err.find("damaged"), std::string::npos) << r.err;
  EXPECT_FALSE(r.out.empty()) << "info still shows what it could read";
  // Score: the good episode is scored, a file with a corrupt chunk named and skipped (a cut
  // file is read up to the cut: what it holds is scored).
  fs::create_directories(dir_ / "set");
  fs::copy_file(good, dir_ / "set" / "ep-a.mcap");
  const fs::path corrupt = dir_ / "set" / "ep-b.mcap";
  fs::copy_file(Recording("ep-b"), corrupt, fs::copy_options::overwrite_existing);
  {
    std::fstream f(corrupt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(corrupt) / 2));
    const std::string garbage(4096, '\x5a');
    f.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  r = Command(H2r() + " score --json '" + (dir_ / "set").string() + "'", dir_);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("ep-b.mcap"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  ASSERT_EQ(j["episodes"].size(), 1u);
  EXPECT_EQ(j["episodes"][0]["episode_id"], "ep-a");
  ASSERT_EQ(j["skipped"].size(), 1u);
  const std::string skipped_file = j["skipped"][0]["file"];
  EXPECT_NE(skipped_file.find("ep-b.mcap"), std::string::npos);
}

}  // namespace
