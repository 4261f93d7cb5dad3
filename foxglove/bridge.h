// The Foxglove WebSocket protocol (foxglove.websocket.v1), server side, as a pure core: it
// keeps the channel table, every client's subscriptions and client channels, and turns frames
// in into frames out. No sockets, no bus, no clock: `h2r bridge` (services/h2r/bridge.cpp)
// wires it to Boost.Beast and to the DDS bus.
//
//   server -> client  text   serverInfo (on connect), advertise (on connect), status (errors)
//   client -> server  text   subscribe, unsubscribe, advertise, unadvertise
//   server -> client  binary 0x01 | uint32 subscription id | uint64 timestamp ns | payload
//   client -> server  binary 0x01 | uint32 client channel id | payload
// (little endian; https://github.com/foxglove/ws-protocol, docs/spec.md, version 1.)
//
// Client publishing: a client advertises a channel for an h2r topic with encoding "cdr" (the
// bytes are checked against the topic's type before they are published) or, for h2r/Reminder,
// "json" (an object with the Reminder's fields, as Foxglove's Publish panel sends it).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace h2r::foxglove {

using ClientId = uint64_t;

/// A channel the server advertises.
struct ServerChannel {
  uint32_t id = 0;
  std::string topic;
  std::string encoding = "cdr";
  std::string schema_name;
  std::string schema;  ///< the schema text
  std::string schema_encoding = "omgidl";
};

/// A message a client published on a channel it advertised.
struct ClientMessage {
  ClientId client = 0;
  std::string topic;
  std::string encoding;  ///< "cdr" or "json"
  std::string schema_name;
  std::vector<uint8_t> payload;
};

/// What a frame from a client produced: text frames to send back to it, and at most one
/// published message.
struct BridgeReply {
  std::vector<std::string> text;
  std::optional<ClientMessage> published;
};

class BridgeCore final {
 public:
  /// `channels`: what the server offers (ids unique); `publishable`: topics clients may publish
  /// on, with the encodings accepted for each.
  BridgeCore(std::string name, std::vector<ServerChannel> channels,
             std::map<std::string, std::set<std::string>> publishable);

  /// A new client: the frames to greet it with (serverInfo, then advertise).
  std::vector<std::string> Connect(ClientId client);
  void Disconnect(ClientId client);
  /// A text frame (JSON) from a client. Malformed input gives a status frame, never a throw.
  BridgeReply OnText(ClientId client, std::string_view text);
  /// A binary frame from a client: a client-published message on a channel it advertised.
  BridgeReply OnBinary(ClientId client, std::span<const uint8_t> frame);

  /// The binary message-data frame for each client subscribed to `channel_id` (empty if none).
  std::vector<std::pair<ClientId, std::vector<uint8_t>>> OnMessage(
      uint32_t channel_id, uint64_t timestamp_ns, std::span<const uint8_t> payload) const;
  /// Whether any client is subscribed to `channel_id` (so a costly view can be skipped).
  bool Subscribed(uint32_t channel_id) const;
  const std::vector<ServerChannel>& channels() const { return channels_; }
  size_t clients() const { return clients_.size(); }

 private:
  struct Client {
    std::map<uint32_t, uint32_t> subscriptions;    // subscription id -> channel id
    std::map<uint32_t, ServerChannel> advertised;  // client channel id -> its channel
  };
  static std::string Status(int level, const std::string& message);

  std::string name_;
  std::vector<ServerChannel> channels_;
  std::map<std::string, std::set<std::string>> publishable_;
  std::map<ClientId, Client> clients_;
  std::map<uint32_t, size_t> subscribers_;  // channel id -> subscriptions to it
};

}  // namespace h2r::foxglove
