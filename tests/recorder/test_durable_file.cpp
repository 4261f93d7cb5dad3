// durable::WriteFile and Commit: a file is whole under its final name or not there at all, and
// an earlier version survives a failed write (here a file size limit, as a full disk would).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "durable_file.h"

namespace {

namespace fs = std::filesystem;

class DurableFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("h2r_durable_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Read(const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  fs::path dir_;
};

TEST_F(DurableFile, WritesWholeAndLeavesNoTemporary) {
  std::string error;
  const fs::path p = dir_ / "report.json";
  ASSERT_TRUE(h2r::durable::WriteFile(p.string(), "{\"a\": 1}\n", &error)) << error;
  EXPECT_EQ(Read(p), "{\"a\": 1}\n");
  ASSERT_TRUE(h2r::durable::WriteFile(p.string(), "second", &error)) << error;
  EXPECT_EQ(Read(p), "second");
  EXPECT_FALSE(fs::exists(h2r::durable::TempPathFor(p.string())));
}

// In a child with RLIMIT_FSIZE below the content's size: the write fails (EFBIG, SIGXFSZ
// ignored as the study and recorder do), the old file is untouched, no temporary is left.
TEST_F(DurableFile, FailedWriteLeavesTheEarlierFileAndNoTemporary) {
  const fs::path p = dir_ / "trust.csv";
  std::string error;
  ASSERT_TRUE(h2r::durable::WriteFile(p.string(), "old,content\n", &error)) << error;
  const pid_t pid = fork();
  if (pid == 0) {
    signal(SIGXFSZ, SIG_IGN);
    rlimit limit{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &limit);
    std::string e;
    const bool ok = h2r::durable::WriteFile(p.string(), std::string(100000, 'x'), &e);
    _exit(!ok && e.find("trust.csv") != std::string::npos ? 0 : 1);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the write must fail and say which file";
  EXPECT_EQ(Read(p), "old,content\n");
  EXPECT_FALSE(fs::exists(h2r::durable::TempPathFor(p.string())));
}

TEST_F(DurableFile, WriteViaKeepsTheExtensionAndCleansUpAFailedWriter) {
  std::string error;
  const fs::path p = dir_ / "curves.png";
  std::string seen;
  ASSERT_TRUE(h2r::durable::WriteVia(
      p.string(),
      [&](const std::string& temp, std::string*) {
        seen = temp;
        std::ofstream(temp) << "png";
        return true;
      },
      &error))
      << error;
  EXPECT_EQ(fs::path(seen).extension(), ".png");
  EXPECT_EQ(Read(p), "png");
  EXPECT_FALSE(h2r::durable::WriteVia((dir_ / "b.png").string(),
                                      [&](const std::string& temp, std::string* e) {
                                        std::ofstream(temp) << "half";
                                        *e = "encoder failed";
                                        return false;
                                      },
                                      &error));
  EXPECT_EQ(error, "encoder failed");
  EXPECT_FALSE(fs::exists(dir_ / "b.png"));
  EXPECT_FALSE(fs::exists(dir_ / "b.part.png"));
}

}  // namespace
