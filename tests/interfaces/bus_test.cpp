#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <set>
#include <thread>

#include "bus/cdr_peek.h"
#include "bus/cyclone_bus.h"
#include "bus/memory_bus.h"
#include "recording_status.h"
#include "tests/support/process.h"

namespace h2r::bus {
namespace {

using namespace std::chrono_literals;

WorldState SampleWorld() {
  WorldState w;
  w.episode_id = "ep-1";
  w.sim_time_ns = 123456789;
  w.seq = 42;
  w.scenario = Scenario::kFactory;
  w.phase = Phase::kTransport;
  w.joints = {{"j1", 0.5, -0.1, 2.0}, {"j2", 1.5, 0.0, -3.0}};
  w.gripper = {0.25, true, "gear_3"};
  w.bodies.push_back({"link_1", "jaco_link1.obj", {0.1f, 0.2f, 0.3f, 1}, {1, 1, 1},
                      {{0.1, 0.2, 0.3}, {1, 0, 0, 0}}, 7});
  w.objects.push_back({"gear_3", "gear", "grey", "spur", "small", {}, {0.08, 0.08, 0.02}, 3});
  w.places.push_back({"reject_bin", "bin", {}, {0.2, 0.2, 0.1}});
  w.plan.target_object = "gear_3";
  w.plan.relation = Relation::kInside;
  return w;
}

void ExpectSame(const WorldState& a, const WorldState& b) {
  EXPECT_EQ(a.episode_id, b.episode_id);
  EXPECT_EQ(a.sim_time_ns, b.sim_time_ns);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.scenario, b.scenario);
  EXPECT_EQ(a.phase, b.phase);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  EXPECT_EQ(a.joints[1].name, b.joints[1].name);
  EXPECT_EQ(a.joints[1].effort, b.joints[1].effort);
  EXPECT_EQ(a.gripper.held_object, b.gripper.held_object);
  ASSERT_EQ(a.bodies.size(), b.bodies.size());
  EXPECT_EQ(a.bodies[0].label, b.bodies[0].label);
  EXPECT_EQ(a.bodies[0].color.g, b.bodies[0].color.g);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  EXPECT_EQ(a.objects[0].extents.z, b.objects[0].extents.z);
  EXPECT_EQ(a.places[0].id, b.places[0].id);
  EXPECT_EQ(a.plan.relation, b.plan.relation);
}

TEST(Topics, EveryTopicHasAUniqueName) {
  std::set<std::string_view> names;
  for (const TopicInfo* t : AllTopics()) {
    EXPECT_TRUE(names.insert(t->name).second) << t->name;
    EXPECT_EQ(FindTopic(t->name), t);
  }
  EXPECT_EQ(FindTopic("h2r/NoSuchTopic"), nullptr);
  EXPECT_NE(IdlText().find("struct WorldState"), std::string_view::npos);
}

TEST(Cdr, RoundTripKeepsEveryField) {
  const WorldState w = SampleWorld();
  const std::vector<uint8_t> cdr = SerializeCdr(w);
  ASSERT_GE(cdr.size(), 8u);
  EXPECT_EQ(cdr[1], 0x01) << "final types are plain XCDR1, little endian";
  WorldState back;
  std::string error;
  ASSERT_TRUE(DeserializeCdr(cdr, &back, &error)) << error;
  ExpectSame(w, back);
}

// The recorder's status (h2r/RecordingStatus, its own header) goes through the same table.
TEST(Cdr, RecordingStatusRoundTrips) {
  RecordingStatus st;
  st.episode_id = "s1-p001-kitchen-wrong_action";
  st.ok = false;
  st.closed = false;
  st.path = "/study/recordings/s1-p001-kitchen-wrong_action.mcap";
  st.error = "No space left on device";
  st.messages = 1234;
  st.recorder = "h2r-recorder@host:42";
  RecordingStatus back;
  std::string error;
  ASSERT_TRUE(DeserializeCdr(SerializeCdr(st), &back, &error)) << error;
  EXPECT_EQ(back.episode_id, st.episode_id);
  EXPECT_FALSE(back.ok);
  EXPECT_EQ(back.error, st.error);
  EXPECT_EQ(back.messages, 1234u);
  EXPECT_EQ(back.recorder, st.recorder);
  EXPECT_EQ(FindTopic("h2r/RecordingStatus"), &Topic<RecordingStatus>());
  EXPECT_NE(IdlText().find("struct RecordingStatus"), std::string_view::npos);
}

TEST(Cdr, TruncatedOrCorruptBytesAreRefusedNotCrashed) {
  const std::vector<uint8_t> cdr = SerializeCdr(SampleWorld());
  int refused = 0;
  for (size_t n = 0; n < cdr.size(); ++n) {
    WorldState back;
    std::string error;
    if (!DeserializeCdr(std::span(cdr.data(), n), &back, &error)) {
      ++refused;
      EXPECT_FALSE(error.empty());
    }
  }
  EXPECT_GT(refused, static_cast<int>(cdr.size()) / 2);
  std::vector<uint8_t> bad = cdr;
  bad[1] = 0x55;
  WorldState back;
  std::string error;
  EXPECT_FALSE(DeserializeCdr(bad, &back, &error));
  EXPECT_NE(error.find("encapsulation"), std::string::npos);
  // A string length far past the end.
  bad = cdr;
  for (size_t i = 4; i < 8; ++i) bad[i] = 0xff;  // the episode_id length
  EXPECT_FALSE(DeserializeCdr(bad, &back, &error));
}

TEST(CdrPeek, ReadsTheKeyAndStampOfEveryEpisodeScopedType) {
  // Episode ids of every length modulo 8 move sim_time_ns's alignment padding about.
  for (const std::string id : {"", "a", "ab", "abc", "ep-1", "ep-12", "s1-p001-k", "s1-p001-ki"}) {
    WorldState w = SampleWorld();
    w.episode_id = id;
    w.sim_time_ns = -1234567890123;
    const std::vector<uint8_t> world_cdr = SerializeCdr(w);  // the stamp points into it
    auto stamp = PeekStamp(world_cdr);
    ASSERT_TRUE(stamp) << id;
    EXPECT_EQ(stamp->episode_id, id);
    EXPECT_EQ(stamp->sim_time_ns, w.sim_time_ns);
    CameraImage img;
    img.episode_id = id;
    img.sim_time_ns = 66'666'666;
    img.data.assign(300, 7);
    const std::vector<uint8_t> image_cdr = SerializeCdr(img);
    stamp = PeekStamp(image_cdr);
    ASSERT_TRUE(stamp) << id;
    EXPECT_EQ(stamp->episode_id, id);
    EXPECT_EQ(stamp->sim_time_ns, img.sim_time_ns);
    EpisodeOutcome o;
    o.episode_id = id;
    o.sim_time_ns = 5;
    const std::vector<uint8_t> outcome_cdr = SerializeCdr(o);
    stamp = PeekStamp(outcome_cdr);
    ASSERT_TRUE(stamp);
    EXPECT_EQ(stamp->sim_time_ns, 5);
  }
}

TEST(CdrPeek, RefusesBytesThatHoldNoStamp) {
  WorldState w = SampleWorld();
  const std::vector<uint8_t> cdr = SerializeCdr(w);
  EXPECT_FALSE(PeekStamp(std::span<const uint8_t>(cdr.data(), 3)));
  // Cut inside sim_time_ns.
  EXPECT_FALSE(PeekStamp(std::span<const uint8_t>(cdr.data(), 4 + 4 + 5 + 3 + 4)));
  std::vector<uint8_t> bad = cdr;
  bad[1] = 0x55;  // unknown encapsulation
  EXPECT_FALSE(PeekStamp(bad));
  bad = cdr;
  for (size_t i = 4; i < 8; ++i) bad[i] = 0xff;  // string length far past the end
  EXPECT_FALSE(PeekStamp(bad));
  bad = cdr;
  bad[4 + 4 + 4] = 'x';  // "ep-1" loses its terminating NUL
  EXPECT_FALSE(PeekStamp(bad));
  bad = cdr;
  for (size_t i = 4; i < 8; ++i) bad[i] = 0;  // length 0: not even the NUL
  EXPECT_FALSE(PeekStamp(bad));
}

TEST(CdrPeek, ReadsTheCameraOfAFrame) {
  // Ids of every length modulo 8 move world_seq's padding and the camera name's start about.
  for (const std::string id : {"", "a", "ab", "abc", "ep-1", "ep-12", "s1-p001-k", "s1-p001-ki"}) {
    for (const std::string camera : {"robot", "observer", ""}) {
      CameraImage img;
      img.episode_id = id;
      img.sim_time_ns = 9'933'333'333;
      img.world_seq = 0x0102030405060708ull;
      img.camera = camera;
      img.encoding = "rgb8";
      img.data.assign(300, 7);
      const std::vector<uint8_t> cdr = SerializeCdr(img);
      const auto s = PeekCameraStamp(cdr);
      ASSERT_TRUE(s) << id << " " << camera;
      EXPECT_EQ(s->stamp.episode_id, id);
      EXPECT_EQ(s->stamp.sim_time_ns, img.sim_time_ns);
      EXPECT_EQ(s->world_seq, img.world_seq);
      EXPECT_EQ(s->camera, camera);
      SegmentationImage seg;
      seg.episode_id = id;
      seg.sim_time_ns = 5;
      seg.world_seq = 6;
      seg.camera = camera;
      const auto t = PeekCameraStamp(SerializeCdr(seg));
      ASSERT_TRUE(t);
      EXPECT_EQ(t->world_seq, 6u);
      EXPECT_EQ(t->camera, camera);
    }
  }
  // Cut anywhere before the camera name's NUL, or a name without its NUL: refused.
  CameraImage img;
  img.episode_id = "ep-1";
  img.camera = "robot";
  const std::vector<uint8_t> cdr = SerializeCdr(img);
  // Header, id's length and "ep-1\0", padding to 8 (XCDR1: @final), stamp, seq, "robot\0".
  const size_t name_end = 4 + 4 + 5 + 7 + 8 + 8 + 4 + 6;
  ASSERT_TRUE(PeekCameraStamp(std::span<const uint8_t>(cdr.data(), name_end)));
  for (size_t n = 0; n < name_end; ++n) {
    EXPECT_FALSE(PeekCameraStamp(std::span<const uint8_t>(cdr.data(), n))) << n;
  }
  std::vector<uint8_t> bad = cdr;
  bad[name_end - 1] = 'x';
  EXPECT_FALSE(PeekCameraStamp(bad));
}

TEST(MemoryBus, CdrFiltersChooseWhatEachHandlerSees) {
  MemoryHub hub;
  MemoryBus a(hub), b(hub);
  std::vector<int64_t> even, all;
  b.SubscribeCdr(
      Topic<WorldState>(), [&](CdrSample s) { even.push_back(PeekStamp(s.bytes)->sim_time_ns); },
      [](std::span<const uint8_t> cdr) { return PeekStamp(cdr)->sim_time_ns % 2 == 0; });
  b.SubscribeCdr(Topic<WorldState>(),
                 [&](CdrSample s) { all.push_back(PeekStamp(s.bytes)->sim_time_ns); });
  WorldState w = SampleWorld();
  for (int i = 0; i < 5; ++i) {
    w.sim_time_ns = i;
    a.Publish(w);
  }
  b.Spin(10ms);
  EXPECT_EQ(even, (std::vector<int64_t>{0, 2, 4}));
  EXPECT_EQ(all, (std::vector<int64_t>{0, 1, 2, 3, 4}));
}

TEST(MemoryBus, OwningHandlersGetTheMessageAfterTheOthers) {
  MemoryHub hub;
  MemoryBus a(hub), b(hub);
  std::vector<std::string> order;
  std::vector<WorldState> kept1, kept2;
  b.SubscribeOwned<WorldState>([&](WorldState w) {
    order.push_back("owner1");
    kept1.push_back(std::move(w));
  });
  b.SubscribeOwned<WorldState>([&](WorldState w) {
    order.push_back("owner2");
    kept2.push_back(std::move(w));
  });
  b.Subscribe<WorldState>([&](const WorldState& w) {
    order.push_back("reader");
    EXPECT_EQ(w.bodies.size(), 1u);
  });
  std::vector<std::vector<uint8_t>> raw;
  b.SubscribeCdr(Topic<WorldState>(), [&](CdrSample s) { raw.push_back(std::move(s.bytes)); });
  const WorldState w = SampleWorld();
  a.Publish(w);
  EXPECT_EQ(b.Spin(10ms), 1);
  EXPECT_EQ(order, (std::vector<std::string>{"reader", "owner1", "owner2"}));
  ASSERT_EQ(kept1.size(), 1u);
  ASSERT_EQ(kept2.size(), 1u);
  ExpectSame(w, kept1[0]);
  ExpectSame(w, kept2[0]);
  ASSERT_EQ(raw.size(), 1u);
  EXPECT_EQ(raw[0], SerializeCdr(w)) << "raw subscribers see the message whole";
}

TEST(MemoryBus, DeliversTypedAndCdrInOrder) {
  MemoryHub hub;
  MemoryBus a(hub), b(hub);
  std::vector<int64_t> got;
  std::vector<std::vector<uint8_t>> raw;
  b.Subscribe<WorldState>([&](const WorldState& w) { got.push_back(w.sim_time_ns); });
  b.SubscribeCdr(Topic<WorldState>(), [&](const CdrSample& s) { raw.push_back(s.bytes); });
  WorldState w = SampleWorld();
  for (int i = 0; i < 3; ++i) {
    w.sim_time_ns = i;
    a.Publish(w);
  }
  EXPECT_EQ(b.Spin(10ms), 3);
  EXPECT_EQ(got, (std::vector<int64_t>{0, 1, 2}));
  ASSERT_EQ(raw.size(), 3u);
  EXPECT_EQ(raw[2], SerializeCdr(w));
  EXPECT_EQ(a.Spin(1ms), 0) << "a subscribed to nothing";
}

TEST(MemoryBus, PublishCdrDecodesAndRefusesGarbage) {
  MemoryHub hub;
  MemoryBus a(hub), b(hub);
  std::string text;
  b.Subscribe<Reminder>([&](const Reminder& r) { text = r.text; });
  Reminder r;
  r.episode_id = "e";
  r.text = "no, the blue cup";
  EXPECT_TRUE(a.PublishCdr(Topic<Reminder>(), SerializeCdr(r)));
  const std::vector<uint8_t> junk = {0, 9, 0, 0, 1, 2};
  EXPECT_FALSE(a.PublishCdr(Topic<Reminder>(), junk));
  EXPECT_EQ(a.counters().malformed, 1u);
  b.Spin(10ms);
  EXPECT_EQ(text, "no, the blue cup");
}

TEST(MemoryBus, WakeReturnsABlockedSpin) {
  MemoryHub hub;
  MemoryBus a(hub);
  a.Subscribe<Reminder>([](const Reminder&) {});
  std::thread t([&] {
    std::this_thread::sleep_for(50ms);
    a.Wake();
  });
  const auto start = std::chrono::steady_clock::now();
  a.Spin(10s);
  t.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
}

// This binary's band of DDS domains (see tests/support/process.h: bus_test 1-20,
// study_test 21-60, swap_test 61-100, netns_test 101-200, the recorder tests 201-230), so tests
// that ctest runs side by side never share a domain; the process id spreads concurrent runs of
// one binary over its band.
uint32_t PrivateDomain(uint32_t offset) { return h2r::testing::PrivateDomain(1, 20, offset); }

template <typename Pred>
bool SpinUntil(Bus& a, Bus& b, Pred done, std::chrono::milliseconds limit = 10s) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    a.Spin(5ms);
    b.Spin(5ms);
  }
  return true;
}

TEST(CycloneBus, TypedAndRawCdrAcrossParticipants) {
  std::string error;
  const uint32_t domain = PrivateDomain(0);
  auto pub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(pub) << error;
  auto sub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(sub) << error;
  std::vector<WorldState> typed;
  std::vector<CdrSample> raw;
  sub->Subscribe<WorldState>([&](const WorldState& w) { typed.push_back(w); });
  sub->SubscribeCdr(Topic<WorldState>(), [&](const CdrSample& s) { raw.push_back(s); });
  pub->Advertise<WorldState>();
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return pub->MatchedReaders(Topic<WorldState>()) >= 2; }));
  const WorldState w = SampleWorld();
  pub->Publish(w);
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return typed.size() == 1 && raw.size() == 1; }));
  ExpectSame(w, typed[0]);
  EXPECT_EQ(raw[0].bytes, SerializeCdr(w)) << "our serializer writes what Cyclone writes";
  // Replay path: the raw bytes published again arrive unchanged.
  ASSERT_TRUE(pub->PublishCdr(Topic<WorldState>(), raw[0].bytes));
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return raw.size() == 2; }));
  EXPECT_EQ(raw[1].bytes, raw[0].bytes);
  EXPECT_EQ(sub->counters().lost, 0u);
}

TEST(CycloneBus, CdrFiltersTurnSamplesAwayWhereTheyArrive) {
  std::string error;
  const uint32_t domain = PrivateDomain(3);
  auto pub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(pub) << error;
  auto sub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(sub) << error;
  // Two filtered handlers and one without a filter, on one topic.
  std::vector<int64_t> even, big, all;
  auto time_of = [](std::span<const uint8_t> cdr) { return PeekStamp(cdr)->sim_time_ns; };
  sub->SubscribeCdr(
      Topic<WorldState>(), [&](CdrSample s) { even.push_back(time_of(s.bytes)); },
      [&](std::span<const uint8_t> cdr) { return time_of(cdr) % 2 == 0; });
  sub->SubscribeCdr(
      Topic<WorldState>(), [&](CdrSample s) { big.push_back(time_of(s.bytes)); },
      [&](std::span<const uint8_t> cdr) { return time_of(cdr) >= 3; });
  std::vector<int64_t> none;
  sub->SubscribeCdr(
      Topic<EpisodeOutcome>(), [&](CdrSample s) { none.push_back(time_of(s.bytes)); },
      [](std::span<const uint8_t>) { return false; });
  pub->Advertise<WorldState>();
  pub->Advertise<EpisodeOutcome>();
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] {
    return pub->MatchedReaders(Topic<WorldState>()) >= 1 &&
           pub->MatchedReaders(Topic<EpisodeOutcome>()) >= 1;
  }));
  WorldState w = SampleWorld();
  for (int i = 0; i < 6; ++i) {
    w.sim_time_ns = i;
    pub->Publish(w);
  }
  EpisodeOutcome o;
  o.episode_id = "ep-1";
  pub->Publish(o);
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return even.size() == 3 && big.size() == 3; }));
  sub->SubscribeCdr(Topic<WorldState>(), [&](CdrSample s) { all.push_back(time_of(s.bytes)); });
  w.sim_time_ns = 7;
  pub->Publish(w);
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return all.size() == 1; }));
  for (int i = 0; i < 10; ++i) sub->Spin(5ms);
  EXPECT_EQ(even, (std::vector<int64_t>{0, 2, 4}));
  EXPECT_EQ(big, (std::vector<int64_t>{3, 4, 5, 7}));
  EXPECT_EQ(all, (std::vector<int64_t>{7}));
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(sub->counters().lost, 0u);
}

TEST(CycloneBus, OwningHandlersGetTheMessageAfterTheOthers) {
  std::string error;
  const uint32_t domain = PrivateDomain(4);
  auto pub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(pub) << error;
  auto sub = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(sub) << error;
  std::vector<std::string> order;
  std::vector<WorldState> kept1, kept2;
  sub->SubscribeOwned<WorldState>([&](WorldState w) {
    order.push_back("owner1");
    kept1.push_back(std::move(w));
  });
  sub->SubscribeOwned<WorldState>([&](WorldState w) {
    order.push_back("owner2");
    kept2.push_back(std::move(w));
  });
  sub->Subscribe<WorldState>([&](const WorldState& w) {
    order.push_back("reader");
    EXPECT_EQ(w.bodies.size(), 1u);
  });
  pub->Advertise<WorldState>();
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return pub->MatchedReaders(Topic<WorldState>()) >= 1; }));
  const WorldState w = SampleWorld();
  pub->Publish(w);
  ASSERT_TRUE(SpinUntil(*pub, *sub, [&] { return kept2.size() == 1; }));
  EXPECT_EQ(order, (std::vector<std::string>{"reader", "owner1", "owner2"}));
  ASSERT_EQ(kept1.size(), 1u);
  ExpectSame(w, kept1[0]);
  ExpectSame(w, kept2[0]);
}

TEST(CycloneBus, TwoDomainsDoNotHearEachOther) {
  std::string error;
  auto a1 = CycloneBus::Create(PrivateDomain(1), &error);
  auto a2 = CycloneBus::Create(PrivateDomain(1), &error);
  auto b1 = CycloneBus::Create(PrivateDomain(2), &error);
  ASSERT_TRUE(a1 && a2 && b1) << error;
  int on_a = 0, on_b = 0;
  a2->Subscribe<Reminder>([&](const Reminder&) { ++on_a; });
  b1->Subscribe<Reminder>([&](const Reminder&) { ++on_b; });
  a1->Advertise<Reminder>();
  ASSERT_TRUE(SpinUntil(*a1, *a2, [&] { return a1->MatchedReaders(Topic<Reminder>()) >= 1; }));
  Reminder r;
  r.episode_id = "x";
  a1->Publish(r);
  ASSERT_TRUE(SpinUntil(*a2, *b1, [&] { return on_a == 1; }));
  // Give the other domain ample time to (wrongly) hear it.
  for (int i = 0; i < 20; ++i) b1->Spin(10ms);
  EXPECT_EQ(on_b, 0);
  EXPECT_EQ(a1->MatchedReaders(Topic<Reminder>()), 1u);
}

TEST(CycloneBus, ExpectedMatchesAgreeWithWhatEachParticipantMatched) {
  std::string error;
  const uint32_t domain = PrivateDomain(5);
  auto a = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(a) << error;
  auto b = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(b) << error;
  EXPECT_EQ(a->ParticipantId().size(), 32u);
  EXPECT_NE(a->ParticipantId(), b->ParticipantId());
  // a: writes Reminder and WorldState, reads Reminder. b: reads both, WorldState also raw.
  a->Advertise<Reminder>();
  a->Advertise<WorldState>();
  a->Subscribe<Reminder>([](const Reminder&) {});
  b->Subscribe<Reminder>([](const Reminder&) {});
  b->Subscribe<WorldState>([](const WorldState&) {});
  b->SubscribeCdr(Topic<WorldState>(), [](const CdrSample&) {});
  // Reminder: 1 writer, 2 readers; WorldState: 1 writer, 2 readers.
  auto agree = [&] {
    auto expected = a->ExpectedMatches();
    const auto ma = a->Matched(), mb = b->Matched();
    const auto ea = expected[a->ParticipantId()], eb = expected[b->ParticipantId()];
    return ma.readers == ea.readers && ma.writers == ea.writers && mb.readers == eb.readers &&
           mb.writers == eb.writers && ea.readers == 4 && eb.writers == 3;
  };
  ASSERT_TRUE(SpinUntil(*a, *b, agree));
  const auto expected = a->ExpectedMatches();
  EXPECT_EQ(expected.at(a->ParticipantId()).writers, 1u);  // its own Reminder reader
  EXPECT_EQ(expected.at(b->ParticipantId()).readers, 0u);
  // A third participant that nobody has matched yet is expected to be matched.
  auto c = CycloneBus::Create(domain, &error);
  ASSERT_TRUE(c) << error;
  c->Subscribe<Reminder>([](const Reminder&) {});
  ASSERT_TRUE(SpinUntil(*a, *c, [&] { return a->ExpectedMatches()[a->ParticipantId()].readers == 5; }));
  ASSERT_TRUE(SpinUntil(*a, *c, [&] { return a->Matched().readers == 5; }));
}

}  // namespace
}  // namespace h2r::bus
