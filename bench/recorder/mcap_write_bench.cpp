// Sustained MCAP writing of camera-sized messages (default 230400 bytes: a 320x240 rgb8 frame)
// through h2r::mcap::Writer, for each compression. Prints one JSON line:
//   {"bench":"mcap_write","message_bytes":...,"messages":...,"payload":"image",
//    "results":[{"compression":"zstd","level":1,"mb_per_s":...,"msgs_per_s":...,
//                "ratio":...,"file_bytes":...,"seconds":...,"cpu_seconds":...,
//                "mb_per_cpu_s":...}, ...]}
// mb_per_s counts message payload bytes (10^6 bytes per MB) over the wall time from Open to
// Close; mb_per_cpu_s the same over the process's CPU time (user + system), which is the
// figure to trust on a loaded machine. The file goes to --dir (the page cache, unless --fsync). The
// payload is a seeded synthetic image (smooth shading + noise, compressible like a render) or
// random bytes.
//   h2r-bench-mcap-write --messages 2000 --variants zstd:1,lz4:0,none
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mcap/writer.h"

namespace {

namespace fs = std::filesystem;
using h2r::mcap::Compression;

// A width x height rgb8 frame: shaded blobs over a gradient plus sensor-like noise.
std::vector<uint8_t> MakeImage(size_t bytes, uint64_t seed, int frame) {
  std::mt19937_64 rng(seed + static_cast<uint64_t>(frame));
  std::vector<uint8_t> out(bytes);
  const size_t width = 320;
  for (size_t i = 0; i + 2 < bytes; i += 3) {
    const size_t pixel = i / 3;
    const double x = static_cast<double>(pixel % width);
    const double y = static_cast<double>(pixel / width);
    const double shade = 0.5 + 0.5 * std::sin(0.03 * x + 0.02 * y + 0.1 * frame);
    const int noise = static_cast<int>(rng() % 7) - 3;
    out[i] = static_cast<uint8_t>(std::clamp(60 + 120 * shade + noise, 0.0, 255.0));
    out[i + 1] = static_cast<uint8_t>(std::clamp(90 + 80 * shade + noise, 0.0, 255.0));
    out[i + 2] = static_cast<uint8_t>(std::clamp(40 + 60 * (1 - shade) + noise, 0.0, 255.0));
  }
  return out;
}

double CpuSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"MCAP write throughput"};
  size_t message_bytes = 230400;
  int messages = 1500;
  std::string variants = "zstd:1,zstd:-1,lz4:0,none";
  std::string payload = "image";
  std::string dir = fs::temp_directory_path().string();
  uint64_t chunk_size = 4ull << 20;
  bool fsync = false;
  uint64_t seed = 1;
  app.add_option("--message-bytes", message_bytes, "bytes per message");
  app.add_option("--messages", messages, "messages per variant");
  app.add_option("--variants", variants, "comma-separated compression:level (zstd, lz4, none)");
  app.add_option("--payload", payload, "image or random")
      ->check(CLI::IsMember({"image", "random"}));
  app.add_option("--dir", dir, "where the files go (deleted afterwards)");
  app.add_option("--chunk-size", chunk_size, "chunk size in bytes");
  app.add_flag("--fsync", fsync, "fsync every chunk (measures the disk, not the page cache)");
  app.add_option("--seed", seed, "payload seed");
  CLI11_PARSE(app, argc, argv);

  // A pool of distinct frames, cycled, so compression sees realistic (not identical) inputs.
  std::vector<std::vector<uint8_t>> frames;
  std::mt19937_64 rng(seed);
  for (int f = 0; f < 16; ++f) {
    if (payload == "image") {
      frames.push_back(MakeImage(message_bytes, seed, f));
    } else {
      std::vector<uint8_t> b(message_bytes);
      for (auto& x : b) x = static_cast<uint8_t>(rng());
      frames.push_back(std::move(b));
    }
  }

  nlohmann::json results = nlohmann::json::array();
  std::stringstream list(variants);
  for (std::string item; std::getline(list, item, ',');) {
    const std::string name = item.substr(0, item.find(':'));
    const int level =
        item.find(':') == std::string::npos ? 0 : std::stoi(item.substr(item.find(':') + 1));
    h2r::mcap::WriterOptions options;
    options.chunk_size = chunk_size;
    options.fsync_chunks = fsync;
    options.compression_level = level;
    if (name == "zstd") {
      options.compression = Compression::kZstd;
    } else if (name == "lz4") {
      options.compression = Compression::kLz4;
    } else if (name == "none") {
      options.compression = Compression::kNone;
    } else {
      std::cerr << "unknown compression '" << name << "'\n";
      return 2;
    }
    const std::string path =
        (fs::path(dir) / ("h2r_bench_" + std::to_string(::getpid()) + "_" + name + ".mcap"))
            .string();
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = CpuSeconds();
    auto opened = h2r::mcap::Writer::Open(path, options);
    if (!opened.ok()) {
      std::cerr << opened.status().ToString() << "\n";
      return 1;
    }
    auto& w = *opened.value();
    const auto schema =
        w.AddSchema("h2r::CameraImage", "omgidl", std::string_view("module h2r {};"));
    const auto channel = w.AddChannel(schema.value(), "h2r/CameraImage", "cdr", {}).value();
    for (int i = 0; i < messages; ++i) {
      const uint64_t t = 1'000'000'000ull + 33'333'333ull * static_cast<uint64_t>(i);
      if (auto s = w.Write({channel, static_cast<uint32_t>(i), t, t, frames[i % frames.size()]});
          !s.ok()) {
        std::cerr << s.ToString() << "\n";
        return 1;
      }
    }
    if (auto s = w.Close(); !s.ok()) {
      std::cerr << s.ToString() << "\n";
      return 1;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double cpu_seconds = CpuSeconds() - cpu_start;
    const uint64_t file_bytes = fs::file_size(path);
    fs::remove(path);
    const double payload_bytes = static_cast<double>(message_bytes) * messages;
    results.push_back({{"compression", name},
                       {"level", level},
                       {"mb_per_s", payload_bytes / seconds / 1e6},
                       {"msgs_per_s", messages / seconds},
                       {"ratio", payload_bytes / static_cast<double>(file_bytes)},
                       {"file_bytes", file_bytes},
                       {"seconds", seconds},
                       {"cpu_seconds", cpu_seconds},
                       {"mb_per_cpu_s", payload_bytes / cpu_seconds / 1e6}});
  }
  std::cout << nlohmann::json{{"bench", "mcap_write"},    {"message_bytes", message_bytes},
                              {"messages", messages},     {"payload", payload},
                              {"chunk_size", chunk_size}, {"fsync", fsync},
                              {"results", results}}
                   .dump()
            << "\n";
  return 0;
}
