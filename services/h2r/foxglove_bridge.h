// `h2r bridge`: serves the DDS bus to Foxglove (and any foxglove.websocket.v1 client) live.
//
// Reads:  every h2r topic, as raw CDR (forwarded as it is to the clients subscribed to it);
//         CameraImage, WorldState and AttentionMap also become the Foxglove views
//         (foxglove/views.h) while a client watches them.
// Writes: h2r/Reminder, when a client publishes one (cdr, or json: episode_id, text).
// Network: one TCP port, 127.0.0.1:8765 by default (docs/recordings.md).
#pragma once

#include <cstdint>
#include <string>

namespace h2r::front {

struct BridgeOptions {
  std::string address = "127.0.0.1";  ///< loopback unless told otherwise
  uint16_t port = 8765;               ///< Foxglove's default; 0 picks a free port
  uint32_t domain = 0;
  bool views = true;  ///< also offer the Foxglove views (foxglove/views.h)
};

/// Runs until SIGINT/SIGTERM. Exit code 0, 2 for a bad address or a port in use, 1 when DDS
/// cannot start.
// The bridge's nice value: below the services, so that a watcher does not slow the loop.
inline constexpr int kBridgeNice = 10;

int RunBridge(const BridgeOptions& options);

}  // namespace h2r::front
