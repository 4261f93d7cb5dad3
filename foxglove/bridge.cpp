#include "bridge.h"

#include <cstring>
#include <nlohmann/json.hpp>

namespace h2r::foxglove {

using nlohmann::json;

namespace {

constexpr uint8_t kMessageData = 0x01;        // server -> client binary opcode
constexpr uint8_t kClientMessageData = 0x01;  // client -> server binary opcode
constexpr int kWarning = 1;
constexpr int kError = 2;

template <typename T>
void PutLe(std::vector<uint8_t>& out, T v) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.insert(out.end(), b, b + sizeof(T));
}

}  // namespace

BridgeCore::BridgeCore(std::string name, std::vector<ServerChannel> channels,
                       std::map<std::string, std::set<std::string>> publishable)
    : name_(std::move(name)),
      channels_(std::move(channels)),
      publishable_(std::move(publishable)) {}

std::string BridgeCore::Status(int level, const std::string& message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
}

std::vector<std::string> BridgeCore::Connect(ClientId client) {
  clients_[client];
  std::vector<std::string> out;
  json info = {{"op", "serverInfo"},
               {"name", name_},
               {"capabilities", json::array({"clientPublish"})},
               {"supportedEncodings", json::array({"cdr", "json"})},
               {"metadata", json::object()},
               {"sessionId", name_ + "-" + std::to_string(client)}};
  out.push_back(info.dump());
  json channels = json::array();
  for (const ServerChannel& c : channels_) {
    channels.push_back({{"id", c.id},
                        {"topic", c.topic},
                        {"encoding", c.encoding},
                        {"schemaName", c.schema_name},
                        {"schema", c.schema},
                        {"schemaEncoding", c.schema_encoding}});
  }
  out.push_back(json{{"op", "advertise"}, {"channels", channels}}.dump());
  return out;
}

void BridgeCore::Disconnect(ClientId client) {
  auto it = clients_.find(client);
  if (it == clients_.end()) return;
  for (const auto& [sub, channel] : it->second.subscriptions) {
    if (--subscribers_[channel] == 0) subscribers_.erase(channel);
  }
  clients_.erase(it);
}

BridgeReply BridgeCore::OnText(ClientId client, std::string_view text) {
  BridgeReply reply;
  auto c = clients_.find(client);
  if (c == clients_.end()) return reply;
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) {
    reply.text.push_back(Status(kError, "not a JSON object with an \"op\""));
    return reply;
  }
  const std::string op = j["op"];
  try {
    if (op == "subscribe") {
      for (const json& s : j.at("subscriptions")) {
        const uint32_t id = s.at("id").get<uint32_t>();
        const uint32_t channel = s.at("channelId").get<uint32_t>();
        bool known = false;
        for (const ServerChannel& sc : channels_) known = known || sc.id == channel;
        if (!known) {
          reply.text.push_back(Status(kWarning, "no channel " + std::to_string(channel)));
          continue;
        }
        if (c->second.subscriptions.contains(id)) {
          reply.text.push_back(
              Status(kWarning, "subscription " + std::to_string(id) + " is already in use"));
          continue;
        }
        c->second.subscriptions[id] = channel;
        ++subscribers_[channel];
      }
    } else if (op == "unsubscribe") {
      for (const json& s : j.at("subscriptionIds")) {
        auto sub = c->second.subscriptions.find(s.get<uint32_t>());
        if (sub == c->second.subscriptions.end()) continue;
        if (--subscribers_[sub->second] == 0) subscribers_.erase(sub->second);
        c->second.subscriptions.erase(sub);
      }
    } else if (op == "advertise") {
      for (const json& ch : j.at("channels")) {
        ServerChannel adv;
        adv.id = ch.at("id").get<uint32_t>();
        adv.topic = ch.at("topic").get<std::string>();
        adv.encoding = ch.at("encoding").get<std::string>();
        adv.schema_name = ch.value("schemaName", std::string());
        auto allowed = publishable_.find(adv.topic);
        if (allowed == publishable_.end() || !allowed->second.contains(adv.encoding)) {
          reply.text.push_back(Status(kError, "cannot publish on " + adv.topic + " with encoding " +
                                                  adv.encoding + " (see h2r bridge --help)"));
          continue;
        }
        c->second.advertised[adv.id] = std::move(adv);
      }
    } else if (op == "unadvertise") {
      for (const json& id : j.at("channelIds")) c->second.advertised.erase(id.get<uint32_t>());
    } else {
      reply.text.push_back(Status(kWarning, "operation " + op + " is not supported"));
    }
  } catch (const json::exception& e) {
    reply.text.push_back(Status(kError, op + ": malformed: " + e.what()));
  }
  return reply;
}

BridgeReply BridgeCore::OnBinary(ClientId client, std::span<const uint8_t> frame) {
  BridgeReply reply;
  auto c = clients_.find(client);
  if (c == clients_.end()) return reply;
  if (frame.size() < 5 || frame[0] != kClientMessageData) {
    reply.text.push_back(Status(kError, "binary frame is not client message data"));
    return reply;
  }
  uint32_t channel;
  std::memcpy(&channel, frame.data() + 1, 4);
  auto adv = c->second.advertised.find(channel);
  if (adv == c->second.advertised.end()) {
    reply.text.push_back(
        Status(kError, "client channel " + std::to_string(channel) + " was not advertised"));
    return reply;
  }
  reply.published =
      ClientMessage{client, adv->second.topic, adv->second.encoding, adv->second.schema_name,
                    std::vector<uint8_t>(frame.begin() + 5, frame.end())};
  return reply;
}

std::vector<std::pair<ClientId, std::vector<uint8_t>>> BridgeCore::OnMessage(
    uint32_t channel_id, uint64_t timestamp_ns, std::span<const uint8_t> payload) const {
  std::vector<std::pair<ClientId, std::vector<uint8_t>>> out;
  if (!Subscribed(channel_id)) return out;
  for (const auto& [id, client] : clients_) {
    for (const auto& [sub, channel] : client.subscriptions) {
      if (channel != channel_id) continue;
      std::vector<uint8_t> frame;
      frame.reserve(13 + payload.size());
      frame.push_back(kMessageData);
      PutLe<uint32_t>(frame, sub);
      PutLe<uint64_t>(frame, timestamp_ns);
      frame.insert(frame.end(), payload.begin(), payload.end());
      out.emplace_back(id, std::move(frame));
    }
  }
  return out;
}

bool BridgeCore::Subscribed(uint32_t channel_id) const { return subscribers_.contains(channel_id); }

}  // namespace h2r::foxglove
