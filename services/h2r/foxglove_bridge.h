// `h2r bridge`: serves the DDS bus to Foxglove (and any foxglove.websocket.v1 client) live.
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
int RunBridge(const BridgeOptions& options);

}  // namespace h2r::front
