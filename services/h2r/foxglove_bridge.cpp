// `h2r bridge`: the Foxglove WebSocket protocol (foxglove.websocket.v1) over the DDS bus. The
// protocol is foxglove/bridge.h's pure core; this translation unit is its edge, and the only
// one that includes Boost.Beast: one I/O thread owns every socket, the main thread spins the
// bus. Bus messages become message-data frames for the clients subscribed to their channel;
// the Foxglove views (foxglove/views.h) are made only while somebody watches them; messages
// clients publish are checked and published on the bus from the main thread.
//
// Slow clients: a client with more than kMaxQueuedBytes waiting to be sent loses message-data
// frames (counted, and reported as the bridge's dropped count) instead of holding up the bus.
#include "foxglove_bridge.h"

#include <sys/resource.h>

#include <time.h>

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "bridge.h"  // foxglove/
#include "bus/cli.h"
#include "bus/service_host.h"
#include "views.h"  // foxglove/

namespace h2r::front {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr size_t kMaxQueuedBytes = 64u << 20;

int64_t WallNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class Server;

// One WebSocket client, on the I/O thread.
class Session final : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Server& server, foxglove::ClientId id)
      : ws_(std::move(socket)), server_(server), id_(id) {}
  void Start();
  // From the I/O thread only.
  void Send(std::string frame, bool binary, bool droppable);
  foxglove::ClientId id() const { return id_; }

 private:
  void OnUpgradeRequest(beast::error_code ec);
  void Read();
  void WriteNext();
  void Fail(const char* what, beast::error_code ec);

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
  Server& server_;
  foxglove::ClientId id_;
  struct Out {
    std::string bytes;
    bool binary;
  };
  std::deque<Out> queue_;
  size_t queued_bytes_ = 0;
  bool open_ = false;
  bool closed_ = false;
};

// The acceptor, the sessions and the protocol core; the bus side calls Publish* from its thread.
class Server final {
 public:
  Server(net::io_context& io, foxglove::BridgeCore core)
      : io_(io), acceptor_(io), core_(std::move(core)) {}

  bool Listen(const std::string& address, uint16_t port, std::string* error) {
    beast::error_code ec;
    const auto ip = net::ip::make_address(address, ec);
    if (ec) {
      *error = "bad --address " + address + ": " + ec.message();
      return false;
    }
    const tcp::endpoint endpoint(ip, port);
    acceptor_.open(endpoint.protocol(), ec);
    if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) acceptor_.bind(endpoint, ec);
    if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
    if (ec) {
      *error = "cannot listen on " + address + ":" + std::to_string(port) + ": " + ec.message();
      return false;
    }
    Accept();
    return true;
  }
  uint16_t port() const { return acceptor_.local_endpoint().port(); }

  // Bus thread: one message on a channel, to every subscriber.
  void Publish(uint32_t channel, uint64_t timestamp_ns, std::span<const uint8_t> payload) {
    std::vector<std::pair<foxglove::ClientId, std::vector<uint8_t>>> frames;
    {
      std::lock_guard lock(mu_);
      frames = core_.OnMessage(channel, timestamp_ns, payload);
    }
    if (frames.empty()) return;
    net::post(io_, [this, frames = std::move(frames)]() mutable {
      for (auto& [client, frame] : frames) {
        auto s = sessions_.find(client);
        if (s == sessions_.end()) continue;
        s->second->Send(std::string(frame.begin(), frame.end()), /*binary=*/true,
                        /*droppable=*/true);
      }
    });
  }
  bool Subscribed(uint32_t channel) {
    std::lock_guard lock(mu_);
    return core_.Subscribed(channel);
  }
  // Bus thread: what clients published since the last call.
  std::vector<foxglove::ClientMessage> TakePublished() {
    std::lock_guard lock(mu_);
    return std::exchange(published_, {});
  }
  uint64_t dropped() const { return dropped_.load(); }
  void CountDropped() { ++dropped_; }

  // I/O thread: a session's protocol events.
  void Opened(const std::shared_ptr<Session>& s) {
    sessions_[s->id()] = s;
    std::vector<std::string> greeting;
    {
      std::lock_guard lock(mu_);
      greeting = core_.Connect(s->id());
    }
    for (std::string& g : greeting) s->Send(std::move(g), false, false);
    std::cerr << "h2r bridge: client " << s->id() << " connected\n";
  }
  void Closed(foxglove::ClientId id) {
    if (sessions_.erase(id) == 0) return;
    std::lock_guard lock(mu_);
    core_.Disconnect(id);
    std::cerr << "h2r bridge: client " << id << " disconnected\n";
  }
  void Received(const std::shared_ptr<Session>& s, std::string_view bytes, bool binary) {
    foxglove::BridgeReply reply;
    {
      std::lock_guard lock(mu_);
      reply = binary ? core_.OnBinary(
                           s->id(), {reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()})
                     : core_.OnText(s->id(), bytes);
      if (reply.published) published_.push_back(std::move(*reply.published));
    }
    for (std::string& t : reply.text) s->Send(std::move(t), false, false);
  }
  void Stop() {
    beast::error_code ec;
    acceptor_.close(ec);
    sessions_.clear();
  }

 private:
  void Accept() {
    acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec) return;  // closed
      std::make_shared<Session>(std::move(socket), *this, next_id_++)->Start();
      Accept();
    });
  }

  net::io_context& io_;
  tcp::acceptor acceptor_;
  std::mutex mu_;  // core_ and published_: the bus thread and the I/O thread
  foxglove::BridgeCore core_;
  std::vector<foxglove::ClientMessage> published_;
  std::map<foxglove::ClientId, std::shared_ptr<Session>> sessions_;  // I/O thread only
  foxglove::ClientId next_id_ = 1;
  std::atomic<uint64_t> dropped_{0};
};

void Session::Start() {
  // The upgrade request first: the client must offer foxglove.websocket.v1.
  http::async_read(
      ws_.next_layer(), buffer_, request_,
      [self = shared_from_this()](beast::error_code ec, size_t) { self->OnUpgradeRequest(ec); });
}

void Session::OnUpgradeRequest(beast::error_code ec) {
  if (ec) return Fail("read request", ec);
  if (!websocket::is_upgrade(request_)) return Fail("not a WebSocket upgrade", {});
  const std::string offered(request_[http::field::sec_websocket_protocol]);
  if (offered.find(kSubprotocol) == std::string::npos) {
    std::cerr << "h2r bridge: refused a client that does not offer " << kSubprotocol << "\n";
    return;
  }
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
    res.set(http::field::sec_websocket_protocol, kSubprotocol);
    res.set(http::field::server, "h2r bridge");
  }));
  ws_.async_accept(request_, [self = shared_from_this()](beast::error_code e) {
    if (e) return self->Fail("accept", e);
    self->open_ = true;
    self->server_.Opened(self);
    self->Read();
  });
}

void Session::Read() {
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) {
    if (ec) return self->Fail("read", ec);
    const auto data = self->buffer_.cdata();
    self->server_.Received(self,
                           std::string_view(static_cast<const char*>(data.data()), data.size()),
                           self->ws_.got_binary());
    self->buffer_.consume(self->buffer_.size());
    self->Read();
  });
}

void Session::Send(std::string frame, bool binary, bool droppable) {
  if (closed_) return;
  if (droppable && queued_bytes_ > kMaxQueuedBytes) {
    server_.CountDropped();
    return;
  }
  queued_bytes_ += frame.size();
  queue_.push_back({std::move(frame), binary});
  if (queue_.size() == 1) WriteNext();
}

void Session::WriteNext() {
  ws_.binary(queue_.front().binary);
  ws_.async_write(net::buffer(queue_.front().bytes),
                  [self = shared_from_this()](beast::error_code ec, size_t) {
                    if (ec) return self->Fail("write", ec);
                    self->queued_bytes_ -= self->queue_.front().bytes.size();
                    self->queue_.pop_front();
                    if (!self->queue_.empty()) self->WriteNext();
                  });
}

void Session::Fail(const char* what, beast::error_code ec) {
  if (closed_) return;
  closed_ = true;
  if (ec && ec != websocket::error::closed && ec != net::error::eof &&
      ec != net::error::operation_aborted) {
    std::cerr << "h2r bridge: client " << id_ << ": " << what << ": " << ec.message() << "\n";
  }
  if (open_) server_.Closed(id_);
}

// A Reminder from JSON (Foxglove's Publish panel): its fields by name, the rest defaulted.
bool ReminderFromJson(std::span<const uint8_t> bytes, Reminder* r, std::string* error) {
  const auto j = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (!j.is_object()) {
    *error = "h2r/Reminder: the JSON message is not an object";
    return false;
  }
  try {
    r->episode_id = j.at("episode_id").get<std::string>();
    r->text = j.at("text").get<std::string>();
    r->sim_time_ns = j.value("sim_time_ns", int64_t{0});
    r->published_wall_ns = j.value("published_wall_ns", int64_t{0});
    r->participant = j.value("participant", std::string("foxglove"));
    r->language = j.value("language", std::string("en"));
  } catch (const nlohmann::json::exception& e) {
    *error = std::string("h2r/Reminder: ") + e.what();
    return false;
  }
  if (r->published_wall_ns == 0) r->published_wall_ns = WallNs();
  return true;
}

}  // namespace

int RunBridge(const BridgeOptions& o) {
  // Watching must not slow the loop it watches: the bridge and every thread it starts (DDS's
  // too, which inherit it) run at nice 10, below the services it serves.
  if (setpriority(PRIO_PROCESS, 0, kBridgeNice) != 0) {
    std::cerr << "h2r bridge: could not lower its priority (nice " << kBridgeNice << ")\n";
  }
  setenv("CYCLONEDDS_URI",
         ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  // The channel table: every h2r topic, then the Foxglove views.
  std::vector<foxglove::ServerChannel> channels;
  std::map<const bus::TopicInfo*, uint32_t> topic_channel;
  for (const bus::TopicInfo* t : bus::AllTopics()) {
    const auto id = static_cast<uint32_t>(channels.size() + 1);
    channels.push_back({id, std::string(t->name), "cdr", std::string(t->type_name),
                        std::string(bus::IdlText()), "omgidl"});
    topic_channel[t] = id;
  }
  std::map<std::string, uint32_t> view_channel;
  if (o.views) {
    const std::vector<std::pair<std::string, const char*>> views = {
        {foxglove::CameraTopic("robot"), foxglove::kCompressedImage},
        {foxglove::CameraTopic("observer"), foxglove::kCompressedImage},
        {foxglove::kSceneTopic, foxglove::kSceneUpdate},
        {foxglove::kAttentionSecondTopic, foxglove::kCompressedImage},
        {foxglove::kAttentionTargetTopic, foxglove::kCompressedImage}};
    for (const auto& [topic, schema] : views) {
      const auto id = static_cast<uint32_t>(channels.size() + 1);
      channels.push_back({id, topic, "cdr", schema, std::string(foxglove::IdlText()), "omgidl"});
      view_channel[topic] = id;
    }
  }
  foxglove::BridgeCore core("h2r bridge", channels,
                            {{std::string(bus::Topic<Reminder>().name), {"cdr", "json"}}});

  std::string error;
  auto host = bus::ServiceHost::Create("h2r-bridge", o.domain, &error);
  if (!host) {
    std::cerr << "h2r bridge: " << error << "\n";
    return bus::kExitFailure;
  }
  net::io_context io;
  Server server(io, std::move(core));
  if (!server.Listen(o.address, o.port, &error)) {
    std::cerr << "h2r bridge: " << error << "\n";
    return bus::kExitUsage;
  }
  std::thread io_thread([&] {
    auto guard = net::make_work_guard(io);
    io.run();
  });
  std::cerr << "h2r bridge: serving domain " << o.domain << " on ws://" << o.address << ":"
            << server.port() << " (" << kSubprotocol << ", " << channels.size() << " channels)\n";

  bus::Bus& bus = host->bus();
  bus.Advertise<Reminder>();
  foxglove::Views views;
  auto any_view = [&](std::initializer_list<std::string> topics) {
    for (const std::string& t : topics) {
      if (auto it = view_channel.find(t); it != view_channel.end() && server.Subscribed(it->second))
        return true;
    }
    return false;
  };
  auto publish_views = [&](const std::vector<foxglove::ViewMessage>& out, int64_t wall_ns) {
    for (const foxglove::ViewMessage& v : out) {
      if (auto it = view_channel.find(v.topic); it != view_channel.end()) {
        server.Publish(it->second, static_cast<uint64_t>(wall_ns), v.cdr);
      }
    }
  };
  for (const bus::TopicInfo* t : bus::AllTopics()) {
    const uint32_t channel = topic_channel[t];
    bus.SubscribeCdr(*t, [&, t, channel](bus::CdrSample s) {
      server.Publish(channel, static_cast<uint64_t>(s.received_wall_ns), s.bytes);
      if (view_channel.empty()) return;
      std::string why;
      if (t == &bus::Topic<CameraImage>()) {
        // Robot frames are kept for the attention views whenever those are watched.
        if (!any_view({foxglove::CameraTopic("robot"), foxglove::CameraTopic("observer"),
                       foxglove::kAttentionSecondTopic, foxglove::kAttentionTargetTopic})) {
          return;
        }
        CameraImage m;
        if (bus::DeserializeCdr(s.bytes, &m, &why)) {
          publish_views(views.OnCameraImage(m), s.received_wall_ns);
        }
      } else if (t == &bus::Topic<WorldState>()) {
        if (!any_view({foxglove::kSceneTopic})) return;
        WorldState m;
        if (bus::DeserializeCdr(s.bytes, &m, &why)) {
          publish_views(views.OnWorldState(m), s.received_wall_ns);
        }
      } else if (t == &bus::Topic<AttentionMap>()) {
        if (!any_view({foxglove::kAttentionSecondTopic, foxglove::kAttentionTargetTopic})) return;
        AttentionMap m;
        if (bus::DeserializeCdr(s.bytes, &m, &why)) {
          publish_views(views.OnAttentionMap(m), s.received_wall_ns);
        }
      } else if (t == &bus::Topic<EpisodeOutcome>()) {
        EpisodeOutcome m;
        if (bus::DeserializeCdr(s.bytes, &m, &why)) views.Forget(m.episode_id);
      }
    });
  }

  uint64_t reported = 0;
  const int code = host->Run(std::chrono::milliseconds(10), [&] {
    // What clients published, onto the bus (Reminder: CDR checked by the bus, or JSON).
    for (const foxglove::ClientMessage& m : server.TakePublished()) {
      const bus::TopicInfo* topic = bus::FindTopic(m.topic);
      bool ok = false;
      std::string why;
      if (topic && m.encoding == "cdr") {
        ok = bus.PublishCdr(*topic, m.payload);
        if (!ok) why = m.topic + ": bytes are not a valid sample";
      } else if (topic == &bus::Topic<Reminder>() && m.encoding == "json") {
        Reminder r;
        ok = ReminderFromJson(m.payload, &r, &why);
        if (ok) bus.Publish(r);
      }
      std::cerr << "h2r bridge: client " << m.client << " published on " << m.topic << " ("
                << m.encoding << "): " << (ok ? "sent" : "refused: " + why) << "\n";
    }
    if (server.dropped() > reported) {
      host->CountDropped(server.dropped() - reported);
      reported = server.dropped();
    }
  });
  net::post(io, [&] { server.Stop(); });
  io.stop();
  io_thread.join();
  std::cerr << "h2r bridge: " << server.dropped() << " message frames dropped for slow clients\n";
  return code;
}

}  // namespace h2r::front
