// The console's web edge: HTTP (pages, the monitor's JSON and CSV) and one WebSocket per browser,
// on one thread of its own. The only file that includes Boost.Beast (it compiles slowly); it
// knows nothing of the study: requests and messages go to the handlers, which main.cpp wires to
// the console's core.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace h2r::console {

struct HttpRequest {
  std::string method;   // "GET", ...
  std::string target;   // "/monitor?x=1"
  std::string host;     // the Host header
  std::string origin;   // the Origin header, "" when absent
  std::string code;     // the X-H2r-Code header, "" when absent
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  std::map<std::string, std::string> headers;  // extra headers (Content-Disposition, ...)
};

struct WebHandlers {
  // Every plain HTTP request. Runs on the server's thread.
  std::function<HttpResponse(const HttpRequest&)> http;
  // A WebSocket upgrade on the WebSocket path: false refuses it (403) before it opens.
  std::function<bool(const HttpRequest&)> accept_ws;
  std::function<void(uint64_t conn)> opened;
  std::function<void(uint64_t conn, std::string text)> text;
  // The transport refused something on an open WebSocket: "binary" (a binary message) or
  // "too_large" (over max_ws_message_bytes; the connection is then closed).
  std::function<void(uint64_t conn, std::string why)> refused;
  std::function<void(uint64_t conn)> closed;
};

struct WebOptions {
  std::string address = "127.0.0.1";
  uint16_t port = 8080;                 // 0: any free port (port() says which)
  std::string ws_path = "/ws";
  size_t max_ws_message_bytes = 64 * 1024;  // larger messages close the connection
  size_t max_http_body_bytes = 16 * 1024;
  size_t max_queued_frames = 2;         // per browser; a newer frame replaces the oldest queued
};

class WebServer final {
 public:
  // Binds and starts serving on a thread of its own. nullptr with *error when it cannot bind.
  static std::unique_ptr<WebServer> Start(const WebOptions& options, WebHandlers handlers,
                                          std::string* error);
  ~WebServer();  // closes every connection and joins the thread
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  uint16_t port() const;
  // Thread-safe: queue a text message, a frame (binary; dropped when max_queued_frames are still
  // unsent: a slow browser sees fewer, newer frames), or a close.
  void SendText(uint64_t conn, std::string text);
  void SendFrame(uint64_t conn, std::string bytes);
  void Close(uint64_t conn);
  uint64_t frames_dropped() const;
  uint64_t frames_sent() const;

  struct Impl;

 private:
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace h2r::console
