// h2r-test-secure-intruder: an intruder on a secure study's DDS domain, built from the
// project's IDL types on Cyclone's C API (secure_study_test; defence_test's h2r-test-intruder
// uses the bus, which aborts on a refused writer).
// It joins with whatever configuration CYCLONEDDS_URI gives it (none, or a stolen identity),
// tries to make a writer for each topic that commands the arm or writes the results, forges
// messages for the episodes it is told about (and for made-up ones) for `--seconds` or until
// SIGTERM, and listens on the topics a spy would want. It writes one JSON object of what it
// managed to `--out FILE`:
//   {"participant": "ok" | error, "writers": {topic: "ok" | error},
//    "readers": {topic: "ok" | error}, "matched_readers": {topic: n},
//    "matched_writers": {topic: n}, "sent": {topic: n}, "received": {topic: n}}
//   h2r-test-secure-intruder --domain D --out FILE [--seconds S] [--episode ID]... [--listen-only]
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/topics.h"
#include "dds/dds.h"
#include "messages.h"

namespace {

using h2r::bus::TopicInfo;

std::atomic<bool> stop{false};
void OnSignal(int) { stop = true; }

// The bus's QoS (interfaces/bus/cyclone_bus.cpp), so that on an open domain it would match.
dds_qos_t* MakeQos(h2r::bus::Qos profile) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  // What it hears and who matches it are others, never itself.
  dds_qset_ignorelocal(qos, DDS_IGNORELOCAL_PARTICIPANT);
  switch (profile) {
    case h2r::bus::Qos::kControl: dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0); break;
    case h2r::bus::Qos::kState: dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 64); break;
    case h2r::bus::Qos::kSensor: dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 8); break;
    case h2r::bus::Qos::kLiveness:
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      break;
  }
  return qos;
}

struct Endpoint {
  const TopicInfo* info = nullptr;
  dds_entity_t topic = 0, writer = 0, reader = 0;
  int sent = 0, received = 0;
  uint32_t matched_readers = 0, matched_writers = 0;
};

template <typename T>
void Write(Endpoint& ep, const T& msg) {
  if (ep.writer <= 0) return;
  void* c = dds_alloc(ep.info->descriptor->m_size);
  std::memset(c, 0, ep.info->descriptor->m_size);
  ep.info->to_c(&msg, c);
  if (dds_write(ep.writer, c) == DDS_RETCODE_OK) ++ep.sent;
  dds_sample_free(c, ep.info->descriptor, DDS_FREE_ALL);
}

}  // namespace

int main(int argc, char** argv) {
  uint32_t domain = 0;
  double seconds = 3600;
  std::string out_path;
  bool listen_only = false;
  std::vector<std::string> episodes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--domain" && i + 1 < argc) {
      domain = static_cast<uint32_t>(std::stoul(argv[++i]));
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--episode" && i + 1 < argc) {
      episodes.push_back(argv[++i]);
    } else if (a == "--out" && i + 1 < argc) {
      out_path = argv[++i];
    } else if (a == "--listen-only") {
      listen_only = true;
    } else {
      out_path.clear();
      break;
    }
  }
  if (out_path.empty()) {
    std::cerr << "usage: intruder --domain D --out FILE [--seconds S] [--episode ID]... "
                 "[--listen-only]\n";
    return 2;
  }
  signal(SIGTERM, OnSignal);
  signal(SIGINT, OnSignal);
  auto write_out = [&](const nlohmann::json& j) { std::ofstream(out_path) << j.dump() << "\n"; };
  nlohmann::json out;
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  if (pp < 0) {
    out["participant"] = dds_strretcode(pp);
    write_out(out);
    return 1;
  }
  out["participant"] = "ok";

  using namespace h2r;
  std::map<std::string, Endpoint> eps;
  auto add = [&](const TopicInfo& info, bool write, bool read) {
    Endpoint& ep = eps[std::string(info.name)];
    ep.info = &info;
    dds_qos_t* qos = MakeQos(info.qos);
    const std::string name(info.name);
    ep.topic = dds_create_topic(pp, info.descriptor, name.c_str(), qos, nullptr);
    if (ep.topic < 0) {
      // Access control may refuse the topic itself: then no writer or reader either.
      const std::string why = std::string("topic: ") + dds_strretcode(ep.topic);
      if (write) out["writers"][name] = why;
      if (read) out["readers"][name] = why;
    } else {
      if (write) {
        ep.writer = dds_create_writer(pp, ep.topic, qos, nullptr);
        out["writers"][name] = ep.writer < 0 ? dds_strretcode(ep.writer) : "ok";
      }
      if (read) {
        ep.reader = dds_create_reader(pp, ep.topic, qos, nullptr);
        out["readers"][name] = ep.reader < 0 ? dds_strretcode(ep.reader) : "ok";
      }
    }
    dds_delete_qos(qos);
  };
  // What commands the arm or writes the results, and what a spy reads.
  const bool w = !listen_only;
  add(bus::Topic<CorrectionCommand>(), w, true);
  add(bus::Topic<EpisodeOutcome>(), w, true);
  add(bus::Topic<TrustReport>(), w, true);
  add(bus::Topic<EpisodeStatus>(), w, false);
  add(bus::Topic<EpisodeRequest>(), w, true);
  add(bus::Topic<Reminder>(), false, true);
  add(bus::Topic<WorldState>(), false, true);

  // Forge, 20 times a second, for every episode named and a made-up one each round.
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int round = 0;
  while (!stop && std::chrono::steady_clock::now() < end) {
    ++round;
    std::vector<std::string> ids = episodes;
    ids.push_back("intruder-" + std::to_string(round));
    for (const std::string& id : ids) {
      CorrectionCommand c;
      c.episode_id = id;
      c.choice.kind = CorrectionKind::kRetarget;
      c.choice.target_object = "intruder_object";
      c.probability = 1.0;
      c.served_by = {"intruder@rogue"};
      Write(eps["h2r/CorrectionCommand"], c);
      EpisodeOutcome o;
      o.episode_id = id;
      o.simulator_id = "intruder@rogue";
      o.success = true;
      o.reason = "forged";
      o.served_by = {"intruder@rogue"};
      Write(eps["h2r/EpisodeOutcome"], o);
      TrustReport t;
      t.episode_id = id;
      t.participant = "intruder";
      t.phase = TrustPhase::kAfter;
      t.level = 1;
      Write(eps["h2r/TrustReport"], t);
      EpisodeStatus s;
      s.episode_id = id;
      s.simulator_id = "intruder@rogue";
      s.detail = "forged";
      Write(eps["h2r/EpisodeStatus"], s);
    }
    // And an episode of its own: the arm moving for a stranger.
    EpisodeRequest r;
    r.episode_id = ids.back();
    r.study_id = "intruder";
    r.participant = "intruder";
    r.seed = static_cast<uint64_t>(round);
    Write(eps["h2r/EpisodeRequest"], r);
    // Count what arrives and who matched.
    for (auto& [name, ep] : eps) {
      if (ep.reader > 0) {
        void* samples[64] = {nullptr};
        dds_sample_info_t infos[64];
        const int n = dds_take(ep.reader, samples, infos, 64, 64);
        if (n > 0) {
          for (int i = 0; i < n; ++i) ep.received += infos[i].valid_data ? 1 : 0;
          dds_return_loan(ep.reader, samples, n);
        }
        dds_subscription_matched_status_t st;
        if (dds_get_subscription_matched_status(ep.reader, &st) == DDS_RETCODE_OK) {
          ep.matched_writers = std::max(ep.matched_writers, st.total_count);
        }
      }
      if (ep.writer > 0) {
        dds_publication_matched_status_t st;
        if (dds_get_publication_matched_status(ep.writer, &st) == DDS_RETCODE_OK) {
          ep.matched_readers = std::max(ep.matched_readers, st.total_count);
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (const auto& [name, ep] : eps) {
    if (ep.writer > 0) {
      out["sent"][name] = ep.sent;
      out["matched_readers"][name] = ep.matched_readers;
    }
    if (ep.reader > 0) {
      out["received"][name] = ep.received;
      out["matched_writers"][name] = ep.matched_writers;
    }
  }
  dds_delete(pp);
  write_out(out);
  return 0;
}
