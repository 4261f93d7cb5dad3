// foxglove/bridge: the Foxglove WebSocket protocol's server side, frames in, frames out.
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "bridge.h"

namespace h2r::foxglove {
namespace {

using nlohmann::json;

BridgeCore Core() {
  return BridgeCore(
      "test",
      {{1, "h2r/CameraImage", "cdr", "h2r::CameraImage", "module h2r {};", "omgidl"},
       {2, "foxglove/scene", "cdr", "foxglove::SceneUpdate", "module foxglove {};", "omgidl"}},
      {{"h2r/Reminder", {"cdr", "json"}}});
}

TEST(BridgeCore, GreetsWithServerInfoAndEveryChannel) {
  BridgeCore core = Core();
  const auto greeting = core.Connect(7);
  ASSERT_EQ(greeting.size(), 2u);
  const json info = json::parse(greeting[0]);
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["capabilities"], json::array({"clientPublish"}));
  const json advertise = json::parse(greeting[1]);
  EXPECT_EQ(advertise["op"], "advertise");
  ASSERT_EQ(advertise["channels"].size(), 2u);
  EXPECT_EQ(advertise["channels"][1]["topic"], "foxglove/scene");
  EXPECT_EQ(advertise["channels"][1]["schemaName"], "foxglove::SceneUpdate");
  EXPECT_EQ(advertise["channels"][1]["schemaEncoding"], "omgidl");
  EXPECT_EQ(advertise["channels"][1]["schema"], "module foxglove {};");
}

TEST(BridgeCore, MessagesReachSubscribersOnlyWithTheirSubscriptionId) {
  BridgeCore core = Core();
  core.Connect(1);
  core.Connect(2);
  const uint8_t payload[] = {0xAA, 0xBB};
  EXPECT_TRUE(core.OnMessage(1, 5, payload).empty());
  EXPECT_TRUE(core.OnText(1, R"({"op":"subscribe","subscriptions":[{"id":40,"channelId":1}]})")
                  .text.empty());
  EXPECT_TRUE(core.Subscribed(1));
  EXPECT_FALSE(core.Subscribed(2));
  const auto frames = core.OnMessage(1, 0x0102030405060708ull, payload);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].first, 1u);
  const std::vector<uint8_t> want = {0x01, 40, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, 0xAA, 0xBB};
  EXPECT_EQ(frames[0].second, want);
  // A second subscription id for the same id is refused; an unknown channel is refused.
  EXPECT_EQ(
      core.OnText(1, R"({"op":"subscribe","subscriptions":[{"id":40,"channelId":2}]})").text.size(),
      1u);
  EXPECT_EQ(
      core.OnText(2, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":9}]})").text.size(),
      1u);
  core.OnText(1, R"({"op":"unsubscribe","subscriptionIds":[40]})");
  EXPECT_FALSE(core.Subscribed(1));
  EXPECT_TRUE(core.OnMessage(1, 5, payload).empty());
  // A client that goes takes its subscriptions with it.
  core.OnText(2, R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":2}]})");
  EXPECT_TRUE(core.Subscribed(2));
  core.Disconnect(2);
  EXPECT_FALSE(core.Subscribed(2));
}

TEST(BridgeCore, ClientsPublishOnlyWhatIsAllowedOnChannelsTheyAdvertised) {
  BridgeCore core = Core();
  core.Connect(1);
  std::vector<uint8_t> frame = {0x01, 5, 0, 0, 0, '{', '}'};
  auto r = core.OnBinary(1, frame);
  EXPECT_FALSE(r.published.has_value());
  ASSERT_EQ(r.text.size(), 1u);
  EXPECT_EQ(json::parse(r.text[0])["level"], 2);
  // Not publishable: refused.
  r = core.OnText(1, R"({"op":"advertise","channels":[{"id":5,"topic":"h2r/CorrectionCommand",
                         "encoding":"cdr","schemaName":"h2r::CorrectionCommand"}]})");
  EXPECT_EQ(r.text.size(), 1u);
  EXPECT_FALSE(core.OnBinary(1, frame).published.has_value());
  r = core.OnText(1, R"({"op":"advertise","channels":[{"id":5,"topic":"h2r/Reminder",
                         "encoding":"json","schemaName":"h2r::Reminder"}]})");
  EXPECT_TRUE(r.text.empty());
  r = core.OnBinary(1, frame);
  ASSERT_TRUE(r.published.has_value());
  EXPECT_EQ(r.published->topic, "h2r/Reminder");
  EXPECT_EQ(r.published->encoding, "json");
  EXPECT_EQ(r.published->payload, std::vector<uint8_t>({'{', '}'}));
  core.OnText(1, R"({"op":"unadvertise","channelIds":[5]})");
  EXPECT_FALSE(core.OnBinary(1, frame).published.has_value());
}

TEST(BridgeCore, MalformedInputGivesAStatusNeverAThrow) {
  BridgeCore core = Core();
  core.Connect(1);
  for (const char* bad : {"", "not json", "[]", R"({"op":1})", R"({"op":"subscribe"})",
                          R"({"op":"subscribe","subscriptions":[{"id":"x"}]})",
                          R"({"op":"advertise","channels":[{}]})", R"({"op":"fly"})"}) {
    const auto r = core.OnText(1, bad);
    ASSERT_EQ(r.text.size(), 1u) << bad;
    EXPECT_EQ(json::parse(r.text[0])["op"], "status") << bad;
  }
  EXPECT_EQ(core.OnBinary(1, std::vector<uint8_t>{0x01, 0}).text.size(), 1u);
  EXPECT_TRUE(core.OnText(99, R"({"op":"subscribe"})").text.empty());  // unknown client
}

}  // namespace
}  // namespace h2r::foxglove
