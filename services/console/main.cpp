// h2r-console: real people in the human's place, in a browser (services/console/console_core.h).
#include <condition_variable>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "console_core.h"
#include "web_server.h"

extern "C" const char kConsolePage[];  // page/participant.html, compiled in
extern "C" const char kMonitorPage[];  // page/monitor.html

namespace {

using namespace h2r;

std::string RandomCode(std::random_device& rd, int n) {
  static constexpr char kAlphabet[] = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789";  // no 0/O, 1/I
  std::string code;
  for (int i = 0; i < n; ++i) code.push_back(kAlphabet[rd() % (sizeof(kAlphabet) - 1)]);
  return code;
}

std::string QueryValue(const std::string& target, const std::string& key) {
  const size_t q = target.find('?');
  if (q == std::string::npos) return "";
  const std::string query = target.substr(q + 1);
  size_t at = 0;
  while (at <= query.size()) {
    const size_t end = std::min(query.find('&', at), query.size());
    const std::string pair = query.substr(at, end - at);
    if (pair.rfind(key + "=", 0) == 0) return pair.substr(key.size() + 1);
    at = end + 1;
  }
  return "";
}

// A frame for the page: [4-byte little-endian header length][JSON header][JPEG].
std::string PackFrame(const CameraImage& image, int64_t rendered_wall_ns, int quality,
                      bool* ok) {
  std::vector<uchar> jpeg;
  *ok = true;
  if (image.encoding == "jpeg") {
    jpeg.assign(image.data.begin(), image.data.end());
  } else if (image.encoding == "rgb8" && image.data.size() >= size_t(image.height) * image.step) {
    const cv::Mat rgb(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC3,
                      const_cast<uint8_t*>(image.data.data()), image.step);
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    *ok = cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
  } else {
    *ok = false;
  }
  const std::string header =
      nlohmann::json{{"e", image.episode_id},
                     {"t", image.sim_time_ns},
                     {"q", image.world_seq},
                     {"w", image.width},
                     {"h", image.height},
                     {"r", static_cast<double>(rendered_wall_ns) * 1e-6},
                     {"s", static_cast<double>(WallNowNs()) * 1e-6}}
          .dump();
  std::string out(4, '\0');
  const uint32_t n = static_cast<uint32_t>(header.size());
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += header;
  out.append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-console: real participants in a browser take the instructor's place: they\n"
               "watch the robot, stop it, tell it what is wrong and rate their trust.\n"
               "Reads EpisodeStatus, WorldState, CameraImage (observer), CorrectionCommand,\n"
               "EpisodeOutcome, ServiceHeartbeat; writes EpisodeRequest, Interruption, Reminder,\n"
               "HumanAnnotation, TrustReport. Serves the participant's page on / and the\n"
               "researcher's on /monitor."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  std::string plan_path, listen = "127.0.0.1:8080", access_code, monitor_code, address_file;
  int jpeg_quality = 80;
  app.add_option("--plan", plan_path, "the study's plan (console_plan.json, from h2r study)")
      ->required();
  app.add_option("--listen", listen, "ADDR:PORT to serve on (port 0: any free port)");
  app.add_option("--access-code", access_code,
                 "code participants must enter (default: none on 127.0.0.1, random otherwise)");
  app.add_option("--monitor-code", monitor_code,
                 "code of the researcher's page (default: none on 127.0.0.1, random otherwise)");
  app.add_option("--address-file", address_file,
                 "write {url, access_code, monitor_code} as JSON here once listening");
  app.add_option("--jpeg-quality", jpeg_quality, "JPEG quality of the live view")
      ->check(CLI::Range(10, 100));
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;

  console::Config config;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("max_message_bytes", &config.max_message_bytes, &error) ||
      !file->Get("max_text_chars", &config.max_text_chars, &error) ||
      !file->Get("rate_per_s", &config.rate_per_s, &error) ||
      !file->Get("rate_burst", &config.rate_burst, &error) ||
      !file->Get("grid_cols", &config.grid_cols, &error) ||
      !file->Get("grid_rows", &config.grid_rows, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-console: " << error << "\n";
    return bus::kExitUsage;
  }
  std::ifstream plan_in(plan_path);
  const nlohmann::json plan_json = nlohmann::json::parse(plan_in, nullptr, false);
  std::vector<console::Slot> slots;
  if (!plan_in.is_open() || plan_json.is_discarded()) {
    std::cerr << "h2r-console: " << plan_path << ": cannot read a JSON plan\n";
    return bus::kExitUsage;
  }
  if (!console::PlanFromJson(plan_json, &slots, &error)) {
    std::cerr << "h2r-console: " << plan_path << ": " << error << "\n";
    return bus::kExitUsage;
  }
  const size_t colon = listen.rfind(':');
  console::WebOptions web;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no port");
    web.address = listen.substr(0, colon);
    if (web.address.size() > 2 && web.address.front() == '[') {
      web.address = web.address.substr(1, web.address.size() - 2);
    }
    const int port = std::stoi(listen.substr(colon + 1));
    if (port < 0 || port > 65535) throw std::out_of_range("port");
    web.port = static_cast<uint16_t>(port);
  } catch (const std::exception&) {
    std::cerr << "h2r-console: --listen " << listen << ": ADDR:PORT expected\n";
    return bus::kExitUsage;
  }
  const bool loopback = web.address.rfind("127.", 0) == 0 || web.address == "::1";
  std::random_device rd;
  if (!loopback && access_code.empty()) access_code = RandomCode(rd, 8);
  if (!loopback && monitor_code.empty()) monitor_code = RandomCode(rd, 12);
  config.access_code = access_code;
  config.monitor_code = monitor_code;

  auto host = bus::ServiceHost::Create("h2r-console", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-console: " << error << "\n";
    return bus::kExitFailure;
  }
  bus::Bus& bus = host->bus();
  const uint64_t seed = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  console::ConsoleCore core(config, plan_json.value("study_id", "s1"), std::move(slots), seed);
  std::mutex mu;  // the core: the web thread and the bus thread both call it
  std::unique_ptr<console::WebServer> server;

  bus.Advertise<EpisodeRequest>();
  bus.Advertise<Interruption>();
  bus.Advertise<Reminder>();
  bus.Advertise<HumanAnnotation>();
  bus.Advertise<TrustReport>();
  // What one call of the core produced: published and sent outside the lock.
  auto dispatch = [&](console::Outbox& out) {
    for (const auto& m : out.requests) bus.Publish(m);
    for (Interruption& m : out.interruptions) {
      m.published_wall_ns = WallNowNs();
      bus.Publish(m);
    }
    for (Reminder& r : out.reminders) {
      r.published_wall_ns = WallNowNs();  // promptness is measured from this moment
      bus.Publish(r);
    }
    for (const auto& m : out.annotations) bus.Publish(m);
    for (const auto& m : out.trust) bus.Publish(m);
    for (auto& [conn, text] : out.to_client) server->SendText(conn, std::move(text));
    for (uint64_t conn : out.close) server->Close(conn);
    for (const std::string& line : out.log) std::cerr << "h2r-console: " << line << "\n";
  };
  auto with_core = [&](auto&& fn) {
    console::Outbox out;
    {
      std::lock_guard lock(mu);
      fn(out);
    }
    dispatch(out);
  };

  console::WebHandlers handlers;
  handlers.http = [&](const console::HttpRequest& r) {
    console::HttpResponse res;
    const std::string path = r.target.substr(0, r.target.find('?'));
    const std::string code = r.code.empty() ? QueryValue(r.target, "code") : r.code;
    if (r.method != "GET") {
      res.status = 405;
      res.body = "GET only\n";
    } else if (path == "/") {
      res.content_type = "text/html; charset=utf-8";
      res.body = kConsolePage;
    } else if (path == "/monitor") {
      res.content_type = "text/html; charset=utf-8";
      res.body = kMonitorPage;
    } else if (path == "/monitor/state.json" || path == "/monitor/trust.csv") {
      std::lock_guard lock(mu);
      if (!core.MonitorCodeOk(code)) {
        res.status = 403;
        res.body = "monitor code required\n";
      } else if (path == "/monitor/trust.csv") {
        res.content_type = "text/csv; charset=utf-8";
        res.headers["Content-Disposition"] = "attachment; filename=\"trust.csv\"";
        res.body = core.TrustCsv();
      } else {
        nlohmann::json j = core.MonitorJson();
        j["frames"] = {{"sent", server->frames_sent()}, {"dropped", server->frames_dropped()}};
        res.content_type = "application/json";
        res.body = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      }
    } else if (path == "/healthz") {
      res.body = "ok\n";
    } else {
      res.status = 404;
      res.body = "not found\n";
    }
    return res;
  };
  handlers.accept_ws = [&](const console::HttpRequest& r) {
    if (console::OriginAllowed(r.origin, r.host)) return true;
    with_core([&](console::Outbox& out) {
      core.Refuse(0, console::Refusal::kOrigin, "Origin " + r.origin.substr(0, 100), out);
    });
    return false;
  };
  handlers.opened = [&](uint64_t conn) {
    std::lock_guard lock(mu);
    core.OnConnect(conn, false, WallNowNs());
  };
  handlers.text = [&](uint64_t conn, std::string text) {
    with_core([&](console::Outbox& out) { core.OnText(conn, text, WallNowNs(), out); });
  };
  handlers.refused = [&](uint64_t conn, std::string why) {
    with_core([&](console::Outbox& out) {
      core.Refuse(conn, why == "binary" ? console::Refusal::kBinary : console::Refusal::kTooLarge,
                  why == "binary" ? "a binary message" : "over the WebSocket's size limit", out);
    });
  };
  handlers.closed = [&](uint64_t conn) {
    with_core([&](console::Outbox& out) { core.OnDisconnect(conn, WallNowNs(), out); });
  };
  web.max_ws_message_bytes = std::max<size_t>(config.max_message_bytes * 8, 64 * 1024);
  server = console::WebServer::Start(web, std::move(handlers), &error);
  if (!server) {
    std::cerr << "h2r-console: " << error << "\n";
    return bus::kExitFailure;
  }
  const std::string shown = web.address.find(':') != std::string::npos
                                ? "[" + web.address + "]" : web.address;
  const std::string url = "http://" + shown + ":" + std::to_string(server->port()) + "/";
  std::cerr << "h2r-console: participants: " << url
            << (access_code.empty() ? "" : "  (access code " + access_code + ")") << "\n"
            << "h2r-console: researcher:   " << url << "monitor"
            << (monitor_code.empty() ? "" : "  (monitor code " + monitor_code + ")") << "\n";
  if (!address_file.empty()) {
    std::ofstream(address_file) << nlohmann::json{{"url", url},
                                                  {"access_code", access_code},
                                                  {"monitor_code", monitor_code}}
                                       .dump()
                                << "\n";
  }

  bus.Subscribe<EpisodeStatus>([&](const EpisodeStatus& s) {
    with_core([&](console::Outbox& out) { core.OnStatus(s, out); });
  });
  bus.Subscribe<WorldState>([&](const WorldState& w) {
    std::lock_guard lock(mu);
    core.OnWorld(w);
  });
  // Camera frames as raw CDR: the writer's source stamp is when the frame was rendered. JPEG
  // encoding runs on a thread of its own, so the bus thread (the robot's pauses and answers)
  // never waits for it; an episode's newer frame replaces one still waiting to be encoded.
  struct PendingFrame {
    CameraImage image;
    int64_t rendered_wall_ns = 0;
    std::vector<uint64_t> to;
  };
  std::mutex frames_mu;
  std::condition_variable frames_cv;
  std::map<std::string, PendingFrame> pending;  // by episode
  bool frames_quit = false;
  std::thread encoder([&] {
    while (true) {
      std::unique_lock lock(frames_mu);
      frames_cv.wait(lock, [&] { return frames_quit || !pending.empty(); });
      if (frames_quit) return;
      PendingFrame f = std::move(pending.begin()->second);
      pending.erase(pending.begin());
      lock.unlock();
      bool ok = false;
      std::string frame = PackFrame(f.image, f.rendered_wall_ns, jpeg_quality, &ok);
      if (!ok) {
        host->CountDropped();
        continue;
      }
      for (size_t i = 0; i < f.to.size(); ++i) {
        server->SendFrame(f.to[i], i + 1 == f.to.size() ? std::move(frame) : frame);
      }
    }
  });
  bus.SubscribeCdr(bus::Topic<CameraImage>(), [&](bus::CdrSample sample) {
    CameraImage image;
    std::string why;
    if (!bus::DeserializeCdr(sample.bytes, &image, &why) || image.camera != "observer") return;
    std::vector<uint64_t> to;
    {
      std::lock_guard lock(mu);
      to = core.OnFrame(image);
    }
    if (to.empty()) return;
    {
      std::lock_guard lock(frames_mu);
      const std::string episode = image.episode_id;
      if (pending.contains(episode)) host->CountDropped();  // the encoder is behind
      pending[episode] = {std::move(image), sample.source_wall_ns, std::move(to)};
    }
    frames_cv.notify_one();
  });
  bus.Subscribe<CorrectionCommand>([&](const CorrectionCommand& c) {
    with_core([&](console::Outbox& out) { core.OnCorrection(c, out); });
  });
  bus.Subscribe<EpisodeOutcome>([&](const EpisodeOutcome& o) {
    with_core([&](console::Outbox& out) { core.OnOutcome(o, out); });
  });
  bus.Subscribe<ServiceHeartbeat>([&](const ServiceHeartbeat& hb) {
    std::lock_guard lock(mu);
    core.OnHeartbeat(hb, WallNowNs());
  });
  const int code = host->Run(std::chrono::milliseconds(100));
  {
    std::lock_guard lock(frames_mu);
    frames_quit = true;
  }
  frames_cv.notify_one();
  encoder.join();
  {
    std::lock_guard lock(mu);
    std::cerr << "h2r-console: " << core.episodes_done() << " of " << core.episodes_total()
              << " episodes done; " << core.refused_total() << " client messages refused; "
              << server->frames_sent() << " frames sent, " << server->frames_dropped()
              << " dropped for slow browsers\n";
  }
  server.reset();
  return code;
}
