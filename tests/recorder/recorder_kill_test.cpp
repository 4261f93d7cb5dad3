// Crash safety of the real h2r-recorder process: SIGKILL it in the middle of an episode, run
// `h2r recover` on every file it left, and count what survived.
//
// The publisher is this test: on a private DDS domain it plays two episodes of numbered
// messages (WorldState at 250 Hz, 320x240 RGB8 CameraImage at 15 Hz, a Reminder at 2 Hz).
// Episode 1 ends with an outcome and its file closes normally; during episode 2 the recorder
// is SIGKILLed while the publisher is still sending.
//
// What "written before the kill" means here: every message the publisher had handed to DDS
// (dds_write returned) before the kill() call. That is a superset of what the recorder had
// received or handed to its MCAP writer (a few messages are always still in flight), so
// "recovered >= 99 % of it" is a stricter check than the issue's. The recorder bounds its loss
// by writing each file's open chunk once its oldest message is flush_after_s (50 ms) old.
// The test also checks that what is recovered is exactly a prefix of what was sent, per topic
// (no message invented, reordered or skipped), and that the recovered files open in the
// reference readers (@mcap/core, omgidl) with every CRC checked.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bus/cyclone_bus.h"
#include "mcap/reader.h"
#include "reference_readers.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testing::FreshTempDir;
using testing::Slurp;

// Per topic: the numbers of the messages sent (or recovered), in order.
using Numbers = std::map<std::string, std::vector<uint64_t>>;

class Publisher {
 public:
  explicit Publisher(bus::CycloneBus& bus) : bus_(bus) {}

  void Start(const std::string& episode) {
    EpisodeRequest r;
    r.episode_id = episode;
    r.study_id = "kill-test";
    r.participant = "p1";
    r.seed = 1;
    bus_.Publish(r);
    sent_["h2r/EpisodeRequest"].push_back(0);
  }
  // Publishes the message due at tick `i` (one tick = 4 ms) of `episode`.
  void Tick(const std::string& episode, uint64_t i) {
    WorldState w;
    w.episode_id = episode;
    w.seq = world_seq_;
    w.sim_time_ns = static_cast<int64_t>(i) * 4'000'000;
    w.joints.resize(7);
    bus_.Publish(w);
    sent_[std::string(bus::Topic<WorldState>().name)].push_back(world_seq_++);
    if (i % 17 == 0) {
      CameraImage c;
      c.episode_id = episode;
      c.world_seq = image_seq_;
      c.camera = "scene";
      c.width = 320;
      c.height = 240;
      c.step = 320 * 3;
      c.data.assign(320 * 240 * 3, static_cast<uint8_t>(image_seq_));
      bus_.Publish(c);
      sent_[std::string(bus::Topic<CameraImage>().name)].push_back(image_seq_++);
    }
    if (i % 125 == 0) {
      Reminder m;
      m.episode_id = episode;
      m.sim_time_ns = static_cast<int64_t>(reminder_seq_);
      m.text = "you picked the wrong cup";
      bus_.Publish(m);
      sent_[std::string(bus::Topic<Reminder>().name)].push_back(reminder_seq_++);
    }
  }
  void End(const std::string& episode) {
    EpisodeOutcome o;
    o.episode_id = episode;
    o.success = true;
    o.reason = "corrected";
    bus_.Publish(o);
    sent_["h2r/EpisodeOutcome"].push_back(0);
  }
  const Numbers& sent() const { return sent_; }

 private:
  bus::CycloneBus& bus_;
  Numbers sent_;
  uint64_t world_seq_ = 0, image_seq_ = 0, reminder_seq_ = 0;
};

// The number a recovered message carries (as the Publisher numbered it); false for topics the
// publisher does not send (the recorder's own heartbeats).
bool NumberOf(const std::string& topic, std::span<const uint8_t> cdr, uint64_t* n) {
  std::string error;
  if (topic == bus::Topic<WorldState>().name) {
    WorldState w;
    EXPECT_TRUE(bus::DeserializeCdr(cdr, &w, &error)) << error;
    *n = w.seq;
  } else if (topic == bus::Topic<CameraImage>().name) {
    CameraImage c;
    EXPECT_TRUE(bus::DeserializeCdr(cdr, &c, &error)) << error;
    EXPECT_EQ(c.data.size(), 320u * 240 * 3);
    if (!c.data.empty()) {
      EXPECT_EQ(c.data.front(), static_cast<uint8_t>(c.world_seq));
    }
    *n = c.world_seq;
  } else if (topic == bus::Topic<Reminder>().name) {
    Reminder m;
    EXPECT_TRUE(bus::DeserializeCdr(cdr, &m, &error)) << error;
    *n = static_cast<uint64_t>(m.sim_time_ns);
  } else if (topic == "h2r/EpisodeRequest" || topic == "h2r/EpisodeOutcome") {
    *n = 0;
  } else {
    return false;
  }
  return true;
}

TEST(RecorderKill, RecoverRestoresNinetyNinePercentOfWhatWasSentBeforeSigkill) {
  const fs::path dir = FreshTempDir("kill");
  const fs::path out = dir / "recordings";
  const fs::path config = dir / "recorder.yaml";
  std::ofstream(config) << "close_after_s: 0.5\n";
  setenv("CYCLONEDDS_URI",
         ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 1);
  const int domain = testing::PrivateDomain(0);
  std::string error;
  auto bus = bus::CycloneBus::Create(domain, &error);
  ASSERT_TRUE(bus) << error;
  const pid_t recorder = testing::Spawn(
      {std::string(H2R_BIN_DIR) + "/h2r-recorder", "--domain", std::to_string(domain), "--out",
       out.string(), "--config", config.string()},
      dir / "recorder.log");
  // Discovery: the recorder reads every topic this test writes.
  const std::vector<const bus::TopicInfo*> topics = {
      &bus::Topic<EpisodeRequest>(), &bus::Topic<WorldState>(), &bus::Topic<CameraImage>(),
      &bus::Topic<Reminder>(), &bus::Topic<EpisodeOutcome>()};
  for (const bus::TopicInfo* t : topics) bus->Advertise(*t);
  bool matched = false;
  for (int i = 0; i < 500 && !matched; ++i) {
    matched = true;
    for (const bus::TopicInfo* t : topics) matched = matched && bus->MatchedReaders(*t) > 0;
    if (!matched) std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(matched) << Slurp(dir / "recorder.log");
  std::this_thread::sleep_for(300ms);

  Publisher pub(*bus);
  const auto play = [&](const std::string& episode, uint64_t from, uint64_t ticks) {
    auto next = std::chrono::steady_clock::now();
    for (uint64_t i = from; i < from + ticks; ++i) {
      pub.Tick(episode, i);
      next += 4ms;
      std::this_thread::sleep_until(next);
    }
  };
  pub.Start("ep-1");
  play("ep-1", 0, 750);  // 3 s
  pub.End("ep-1");
  std::this_thread::sleep_for(1500ms);  // ep-1.mcap closes 0.5 s after its outcome
  ASSERT_TRUE(fs::exists(out / "ep-1.mcap"));
  pub.Start("ep-2");
  play("ep-2", 0, 1500);  // 6 s into episode 2 ...
  ASSERT_EQ(kill(recorder, SIGKILL), 0);  // ... the recorder dies mid-episode
  const Numbers sent = pub.sent();        // everything published before the kill
  play("ep-2", 1500, 50);                 // and the publisher goes on for a while
  EXPECT_EQ(testing::Wait(recorder, 5s), -1) << "the recorder must have died of SIGKILL";

  uint64_t sent_total = 0;
  for (const auto& [topic, numbers] : sent) sent_total += numbers.size();
  EXPECT_FALSE(fs::exists(out / "ep-2.mcap")) << "a killed recording must not have its final name";
  // Recover every file (the complete one too: recover must keep all of a sound file).
  Numbers recovered;
  std::vector<std::string> recovered_files;
  std::map<std::string, uint64_t> per_file;
  for (const std::string name : {"ep-1", "ep-2"}) {
    // The killed episode's file never got its final name: it is still the .part.
    const fs::path in = out / (name + (name == std::string("ep-2") ? ".mcap.part" : ".mcap"));
    const fs::path fixed = dir / (name + ".recovered.mcap");
    ASSERT_TRUE(fs::exists(in)) << in;
    const auto [rc, said] =
        testing::RunCommand(std::string(H2R_BIN_DIR) + "/h2r recover '" +
                                                     in.string() + "' '" + fixed.string() + "'");
    ASSERT_EQ(rc, 0) << said;
    std::cout << said;
    auto reader = mcap::Reader::Open(fixed.string());
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    EXPECT_TRUE(reader.value()->has_summary());
    const mcap::Status st = reader.value()->ForEachMessage(
        [&](const mcap::MessageView& v) {
          ++per_file[name];
          uint64_t n = 0;
          if (NumberOf(v.channel.topic, v.message.data, &n)) recovered[v.channel.topic].push_back(n);
        },
        mcap::ReadOrder::kLogTime);
    EXPECT_TRUE(st.ok()) << st.ToString();
    recovered_files.push_back(fixed.string());
  }
  // Per topic, what was recovered is exactly the first messages sent, in order.
  uint64_t recovered_total = 0;
  for (const auto& [topic, numbers] : recovered) {
    ASSERT_TRUE(sent.contains(topic)) << topic;
    const std::vector<uint64_t>& s = sent.at(topic);
    ASSERT_LE(numbers.size(), s.size()) << topic;
    for (size_t i = 0; i < numbers.size(); ++i) {
      ASSERT_EQ(numbers[i], s[i]) << topic << " message " << i;
    }
    recovered_total += numbers.size();
  }
  const double kept = static_cast<double>(recovered_total) / static_cast<double>(sent_total);
  std::cout << "recovered " << recovered_total << " of " << sent_total
            << " messages sent before the SIGKILL (" << 100.0 * kept << " %)\n";
  for (const auto& [topic, numbers] : sent) {
    std::cout << "  " << topic << ": " << recovered[topic].size() << " / " << numbers.size()
              << "\n";
  }
  EXPECT_GE(kept, 0.99) << Slurp(dir / "recorder.log");

  // The recovered files open in the reference readers, CRCs checked, with the same counts.
  if (const std::string why = testing::ReferenceReadersMissing(); !why.empty()) {
    std::cout << "reference readers not run: " << why << "\n";
  } else {
    const auto [rc, output] =
        testing::RunCommand(testing::ReferenceReaderCommand(recovered_files));
    EXPECT_EQ(rc, 0) << output;
    std::istringstream lines(output);
    std::string line;
    size_t index = 0;
    while (std::getline(lines, line)) {
      if (line.empty() || line[0] != '{') continue;
      const auto j = nlohmann::json::parse(line);
      ASSERT_LT(index, recovered_files.size());
      EXPECT_FALSE(j.contains("error") || j.contains("errors")) << line;
      EXPECT_EQ(j.value("decode_errors", -1), 0) << line;
      EXPECT_TRUE(j.value("data_crc_checked", false)) << line;
      EXPECT_TRUE(j.value("summary_crc_checked", false)) << line;
      EXPECT_EQ(j.value("messages", uint64_t{0}), per_file[index == 0 ? "ep-1" : "ep-2"]) << line;
      ++index;
    }
    EXPECT_EQ(index, recovered_files.size()) << output;
  }
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace h2r::recorder
