// Boost.Beast lives in this translation unit only.
#include "web_server.h"

#include <atomic>
#include <deque>
#include <optional>
#include <thread>
#include <unordered_map>
#include <utility>  // before Boost 1.74: its asio/awaitable.hpp uses std::exchange unincluded

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace h2r::console {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

HttpRequest ToRequest(const http::request<http::string_body>& req) {
  HttpRequest r;
  r.method = std::string(req.method_string());
  r.target = std::string(req.target());
  r.host = std::string(req[http::field::host]);
  r.origin = std::string(req[http::field::origin]);
  r.code = std::string(req["X-H2r-Code"]);
  return r;
}

}  // namespace

class WsSession;

struct WebServer::Impl {
  WebOptions options;
  WebHandlers handlers;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread thread;
  uint64_t next_conn = 1;
  std::unordered_map<uint64_t, std::weak_ptr<WsSession>> sockets;  // io thread only
  std::atomic<uint64_t> frames_dropped{0};
  std::atomic<uint64_t> frames_sent{0};

  void Accept();
};

// One browser's WebSocket: a read loop and a write queue (one write outstanding at a time).
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(WebServer::Impl& server, tcp::socket socket, uint64_t conn)
      : server_(server), ws_(std::move(socket)), conn_(conn) {}

  void Run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(server_.options.max_ws_message_bytes);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->server_.sockets[self->conn_] = self;
      if (self->server_.handlers.opened) self->server_.handlers.opened(self->conn_);
      self->Read();
    });
  }

  void Queue(std::string bytes, bool binary) {
    if (closing_) return;
    if (binary) {
      size_t frames = 0;
      for (const Out& o : queue_) frames += o.binary;
      // The write in progress (front) cannot be replaced; a queued frame can.
      if (frames >= server_.options.max_queued_frames) {
        for (size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) {
          if (queue_[i].binary) {
            queue_.erase(queue_.begin() + static_cast<long>(i));
            ++server_.frames_dropped;
            break;
          }
        }
      }
    }
    queue_.push_back({std::move(bytes), binary});
    if (!writing_) Write();
  }

  void Close() {
    if (closing_) return;
    closing_ = true;
    ws_.async_close(websocket::close_code::policy_error,
                    [self = shared_from_this()](beast::error_code) {});
  }

 private:
  struct Out {
    std::string bytes;
    bool binary;
  };

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) {
      self->OnRead(ec);
    });
  }

  void OnRead(beast::error_code ec) {
    auto& h = server_.handlers;
    if (ec) {
      if (ec == websocket::error::message_too_big && h.refused) h.refused(conn_, "too_large");
      server_.sockets.erase(conn_);
      if (h.closed) h.closed(conn_);
      return;
    }
    if (!ws_.got_text()) {
      if (h.refused) h.refused(conn_, "binary");
    } else if (h.text) {
      h.text(conn_, beast::buffers_to_string(buffer_.data()));
    }
    buffer_.consume(buffer_.size());
    Read();
  }

  void Write() {
    if (queue_.empty() || closing_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    ws_.binary(queue_.front().binary);
    ws_.async_write(net::buffer(queue_.front().bytes),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      if (!self->queue_.empty()) {
                        if (self->queue_.front().binary && !ec) ++self->server_.frames_sent;
                        self->queue_.pop_front();
                      }
                      if (ec) {
                        self->writing_ = false;
                        return;
                      }
                      self->Write();
                    });
  }

  WebServer::Impl& server_;
  websocket::stream<beast::tcp_stream> ws_;
  uint64_t conn_;
  beast::flat_buffer buffer_;
  std::deque<Out> queue_;
  bool writing_ = false;
  bool closing_ = false;
};

// One HTTP connection: requests in turn, until it upgrades to a WebSocket or closes.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(WebServer::Impl& server, tcp::socket socket)
      : server_(server), stream_(std::move(socket)) {}

  void Read() {
    parser_.emplace();
    parser_->body_limit(server_.options.max_http_body_bytes);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, size_t) {
                       self->OnRead(ec);
                     });
  }

 private:
  void OnRead(beast::error_code ec) {
    if (ec) {
      if (ec != http::error::end_of_stream) {
        // A request over the limits or malformed: say so, then close.
        if (ec == http::error::body_limit || ec == http::error::header_limit) {
          Reply(413, "request too large\n", false);
          return;
        }
      }
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    http::request<http::string_body> req = parser_->release();
    const HttpRequest r = ToRequest(req);
    if (websocket::is_upgrade(req)) {
      const std::string path = r.target.substr(0, r.target.find('?'));
      if (path != server_.options.ws_path ||
          (server_.handlers.accept_ws && !server_.handlers.accept_ws(r))) {
        Reply(403, "WebSocket refused\n", false);
        return;
      }
      stream_.expires_never();
      const uint64_t conn = server_.next_conn++;
      std::make_shared<WsSession>(server_, stream_.release_socket(), conn)->Run(std::move(req));
      return;
    }
    HttpResponse out;
    if (server_.handlers.http) {
      out = server_.handlers.http(r);
    } else {
      out.status = 404;
    }
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(out.status), req.version());
    res->set(http::field::server, "h2r-console");
    res->set(http::field::content_type, out.content_type);
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    res->set("Content-Security-Policy",
             "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; "
             "script-src 'self' 'unsafe-inline'; connect-src 'self'");
    for (const auto& [k, v] : out.headers) res->set(k, v);
    res->body() = std::move(out.body);
    res->keep_alive(req.keep_alive());
    res->prepare_payload();
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res](beast::error_code ec, size_t) {
                        if (ec || !res->keep_alive()) {
                          beast::error_code ignored;
                          self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                          return;
                        }
                        self->buffer_.consume(self->buffer_.size());
                        self->Read();
                      });
  }

  void Reply(int status, std::string body, bool keep_alive) {
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(status), 11);
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->body() = std::move(body);
    res->keep_alive(keep_alive);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  WebServer::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void WebServer::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (!ec) {
      // Small messages (a pause, the robot's answer) go out at once, not after the browser's
      // delayed ACK of the frame before them (Nagle: ~40 ms).
      beast::error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);
      std::make_shared<HttpSession>(*this, std::move(socket))->Read();
    }
    if (acceptor.is_open()) Accept();
  });
}

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::unique_ptr<WebServer> WebServer::Start(const WebOptions& options, WebHandlers handlers,
                                            std::string* error) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->handlers = std::move(handlers);
  beast::error_code ec;
  const auto address = net::ip::make_address(options.address, ec);
  if (ec) {
    *error = "--listen: not an IP address: " + options.address;
    return nullptr;
  }
  const tcp::endpoint endpoint(address, options.port);
  impl->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(endpoint, ec);
  if (!ec) impl->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    *error = "cannot listen on " + options.address + ":" + std::to_string(options.port) + ": " +
             ec.message();
    return nullptr;
  }
  impl->Accept();
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->ioc.run(); });
  return std::unique_ptr<WebServer>(new WebServer(std::move(impl)));
}

WebServer::~WebServer() {
  net::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    for (auto& [conn, weak] : impl->sockets) {
      if (auto s = weak.lock()) s->Close();
    }
  });
  // A moment for the close frames, then stop.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  impl_->ioc.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

uint16_t WebServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void WebServer::SendText(uint64_t conn, std::string text) {
  net::post(impl_->ioc, [impl = impl_.get(), conn, t = std::move(text)]() mutable {
    auto it = impl->sockets.find(conn);
    if (it == impl->sockets.end()) return;
    if (auto s = it->second.lock()) s->Queue(std::move(t), false);
  });
}

void WebServer::SendFrame(uint64_t conn, std::string bytes) {
  net::post(impl_->ioc, [impl = impl_.get(), conn, b = std::move(bytes)]() mutable {
    auto it = impl->sockets.find(conn);
    if (it == impl->sockets.end()) return;
    if (auto s = it->second.lock()) s->Queue(std::move(b), true);
  });
}

void WebServer::Close(uint64_t conn) {
  net::post(impl_->ioc, [impl = impl_.get(), conn] {
    auto it = impl->sockets.find(conn);
    if (it == impl->sockets.end()) return;
    if (auto s = it->second.lock()) s->Close();
  });
}

uint64_t WebServer::frames_dropped() const { return impl_->frames_dropped.load(); }
uint64_t WebServer::frames_sent() const { return impl_->frames_sent.load(); }

}  // namespace h2r::console
