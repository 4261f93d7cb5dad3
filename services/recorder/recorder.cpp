#include "recorder.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "bus/cdr_peek.h"
#include "durable_file.h"

namespace h2r::recorder {

struct Recorder::Episode {
  std::string id;
  std::unique_ptr<mcap::Writer> writer;
  std::map<const bus::TopicInfo*, mcap::ChannelId> channels;
  std::map<const bus::TopicInfo*, uint32_t> sequence;
  std::map<std::string, std::pair<mcap::ChannelId, uint32_t>> view_channels;  // id, next seq
  mcap::SchemaId schema_base = 0;
  std::map<std::string, mcap::SchemaId> schemas;
  mcap::KeyValueMap metadata;
  int64_t outcome_wall_ns = 0;  // 0 until the outcome is recorded
  uint64_t messages = 0;
  int64_t unflushed_since_ns = 0;                     // steady time; 0: nothing unflushed
  std::map<std::string, uint64_t> shared_drops_at_open;  // Recorder::shared_drops_ then
  std::string path;       // the final name
  std::string temp_path;  // where it is written until closed
  bool lost = false;      // a write failed: the file cannot be kept whole
  bool only_request = true;  // nothing but its request (and heartbeats) written yet
  int64_t opened_ns = 0;     // steady time the file was opened
  std::string simulator_id;  // from the request: which simulator should serve it
};

namespace {

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::string EpisodeIdOf(std::span<const uint8_t> cdr) {
  // header (4) | DHEADER (4, XCDR2 appendable only) | uint32 length incl. NUL | chars
  if (cdr.size() < 12) return {};
  const bool delimited = cdr[1] == 0x09 || cdr[1] == 0x08;
  const size_t at = delimited ? 8 : 4;
  uint32_t len;
  std::memcpy(&len, cdr.data() + at, 4);
  if (cdr[1] == 0x08 || cdr[1] == 0x06 || cdr[1] == 0x00) len = __builtin_bswap32(len);
  if (len == 0 || len > 1024 || at + 4 + len > cdr.size()) return {};
  const char* s = reinterpret_cast<const char*>(cdr.data() + at + 4);
  if (s[len - 1] != '\0') return {};
  return std::string(s, len - 1);
}

Recorder::Recorder(Config config) : config_(std::move(config)), views_(config_.views) {
  writer_ = std::thread([this] { WriterLoop(); });
}

Recorder::~Recorder() { Stop(); }

void Recorder::Push(bus::CdrSample sample) {
  std::unique_lock lock(mu_);
  if (!stopping_ && queued_bytes_ + sample.bytes.size() <= config_.queue_bytes) {
    queued_bytes_ += sample.bytes.size();
    queue_.push_back(std::move(sample));
    cv_.notify_one();
    return;
  }
  lock.unlock();
  const std::string id =
      sample.topic == &bus::Topic<ServiceHeartbeat>() ? std::string() : EpisodeIdOf(sample.bytes);
  const std::string topic(sample.topic->name);
  lock.lock();
  ++totals_.dropped;
  ++totals_.dropped_by_topic[topic];
  if (id.empty()) {
    ++shared_drops_[topic];
  } else {
    ++episode_drops_[id][topic];
  }
}

void Recorder::Stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && !writer_.joinable()) return;
    stopping_ = true;
    cv_.notify_one();
  }
  if (writer_.joinable()) writer_.join();
}

Totals Recorder::totals() const {
  std::lock_guard lock(mu_);
  return totals_;
}

size_t Recorder::open_files() const {
  std::lock_guard lock(mu_);
  return episodes_.size();
}

void Recorder::WriterLoop() {
  // The DDS side must never stall (its history is short: a stalled reader loses samples), the
  // writer may lag behind (the queue absorbs it): on a busy machine, the writer yields first.
  const sched_param normal{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);  // the process may run SCHED_FIFO
  if (config_.writer_nice > 0) {
    setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), config_.writer_nice);
  }
  const std::chrono::nanoseconds idle = std::chrono::milliseconds(200);
  std::chrono::nanoseconds wait = idle;
  for (;;) {
    std::deque<bus::CdrSample> batch;
    bool stop;
    size_t backlog = 0;
    {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, wait, [&] { return !queue_.empty() || stopping_; });
      batch.swap(queue_);
      backlog = queued_bytes_;
      queued_bytes_ = 0;
      stop = stopping_;
    }
    // Behind: store chunks as they are until the backlog is small again (hysteresis 4:1).
    const size_t behind = config_.store_when_behind_bytes;
    const bool compress = behind == 0 || (compress_ ? backlog < behind : backlog <= behind / 4);
    if (compress != compress_) {
      compress_ = compress;
      for (auto& [id, ep] : episodes_) ep->writer->SetCompressChunks(compress_);
    }
    for (const bus::CdrSample& s : batch) Write(s);
    ExpireHeld(SteadyNowNs());
    // Sleep until the next file is due to close or to flush (at most `idle`), so both happen
    // on time.
    wait = std::min(CloseDue(WallNowNs(), idle), FlushDue(SteadyNowNs(), idle));
    if (stop) {
      std::unique_lock lock(mu_);
      if (!queue_.empty()) continue;  // drain what arrived meanwhile
      break;
    }
  }
  // At the end, a file that holds only a request for a simulator that was never on the bus is
  // not an episode (a flood leaves those); every other file is closed and kept.
  std::vector<std::string> ids;
  for (const auto& [id, ep] : episodes_) ids.push_back(id);
  for (const std::string& id : ids) {
    const Episode& ep = *episodes_.at(id);
    if (ep.only_request && !ep.simulator_id.empty() && !simulators_.contains(ep.simulator_id)) {
      Evict(id);
    } else {
      Close(id);
    }
  }
}

std::chrono::nanoseconds Recorder::FlushDue(int64_t now_ns, std::chrono::nanoseconds idle) {
  const auto after = static_cast<int64_t>(config_.flush_after_s * 1e9);
  int64_t next = idle.count();
  for (auto& [id, ep] : episodes_) {
    if (ep->unflushed_since_ns == 0) continue;
    const int64_t age = now_ns - ep->unflushed_since_ns;
    if (age >= after) {
      if (const mcap::Status st = ep->writer->Flush(); !st.ok()) {
        {
          std::lock_guard lock(mu_);
          ++totals_.errors;
        }
        Lost(*ep, st.message());
      }
      ep->unflushed_since_ns = 0;
    } else {
      next = std::min(next, after - age);
    }
  }
  return std::chrono::nanoseconds(std::max<int64_t>(next, 1'000'000));
}

Recorder::Episode* Recorder::Open(const std::string& episode_id) {
  if (auto it = episodes_.find(episode_id); it != episodes_.end()) return it->second.get();
  if (closed_.contains(episode_id)) return nullptr;
  // Episode ids become file names: refuse anything that could leave the directory.
  for (char c : episode_id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) {
      return nullptr;
    }
  }
  if (episode_id.empty() || episode_id[0] == '.') return nullptr;
  const std::string path = config_.out_dir + "/" + episode_id + ".mcap";
  const std::string temp = durable::TempPathFor(path);
  std::string error;
  auto fail = [&](const std::string& why) -> Episode* {
    // Reported once; later messages of the episode are counted as unroutable.
    closed_.insert(episode_id);
    std::cerr << "h2r-recorder: " << why << "\n";
    RecordingStatus st;
    st.episode_id = episode_id;
    st.ok = false;
    st.path = path;
    st.error = why;
    std::lock_guard lock(mu_);
    ++totals_.errors;
    ++totals_.lost_files;
    statuses_.push_back(std::move(st));
    return nullptr;
  };
  // At most max_open_files. A file that holds nothing but its request makes room (a flood of
  // requests looks like that; a real episode's simulator answers within milliseconds): first
  // one whose simulator is not on the bus, else one older than hold_unrequested_s, the oldest
  // first; with none such, the new file is refused (and reported lost).
  if (episodes_.size() >= config_.max_open_files) {
    const int64_t now = SteadyNowNs();
    const auto hold = static_cast<int64_t>(config_.hold_unrequested_s * 1e9);
    auto served = [&](const Episode& e) {
      auto alive = [&](const std::pair<const std::string, int64_t>& sim) {
        return now - sim.second < 5'000'000'000;
      };
      if (e.simulator_id.empty()) return std::any_of(simulators_.begin(), simulators_.end(), alive);
      const auto it = simulators_.find(e.simulator_id);
      return it != simulators_.end() && alive(*it);
    };
    Episode* victim = nullptr;
    for (bool unserved_only : {true, false}) {
      for (auto& [id, e] : episodes_) {
        if (!e->only_request) continue;
        if (unserved_only ? served(*e) : now - e->opened_ns < hold) continue;
        if (!victim || e->opened_ns < victim->opened_ns) victim = e.get();
      }
      if (victim) break;
    }
    if (!victim) {
      {
        std::lock_guard lock(mu_);
        ++totals_.refused;
      }
      return fail(episode_id + ": not recorded: " + std::to_string(episodes_.size()) +
                  " files open (--max-open-files), all of episodes in progress");
    }
    Evict(victim->id);
  }
  for (const std::string& earlier : {path, temp}) {
    if (!MoveAside(earlier, episode_id, &error)) return fail(error);
  }
  auto writer = mcap::Writer::Open(temp, config_.writer);
  if (!writer.ok()) return fail(writer.status().message());
  auto ep = std::make_unique<Episode>();
  ep->id = episode_id;
  ep->writer = std::move(writer.value());
  ep->writer->SetCompressChunks(compress_);
  ep->path = path;
  ep->temp_path = temp;
  ep->opened_ns = SteadyNowNs();
  ep->metadata["episode_id"] = episode_id;
  ep->metadata["software_version"] = config_.software_version;
  Episode* raw = ep.get();
  {
    std::lock_guard lock(mu_);
    ep->shared_drops_at_open = shared_drops_;
    episodes_[episode_id] = std::move(ep);
    ++totals_.files;
  }
  return raw;
}

void Recorder::Write(const bus::CdrSample& s) {
  if (s.topic == &bus::Topic<ServiceHeartbeat>()) {
    ServiceHeartbeat hb;
    std::string error;
    if (bus::DeserializeCdr(s.bytes, &hb, &error) && hb.service == "h2r-simulator") {
      if (hb.stopping) {
        simulators_.erase(hb.instance);
      } else {
        simulators_[hb.instance] = SteadyNowNs();
      }
    }
    for (auto& [id, ep] : episodes_) WriteTo(ep.get(), s);
    return;
  }
  const std::string id = EpisodeIdOf(s.bytes);
  if (id.empty()) {
    std::lock_guard lock(mu_);
    ++totals_.unroutable;
    return;
  }
  if (auto it = episodes_.find(id); it != episodes_.end()) {
    WriteTo(it->second.get(), s);
    return;
  }
  if (closed_.contains(id)) {
    std::lock_guard lock(mu_);
    ++totals_.late;
    return;
  }
  // A file only for an episode that was requested: what comes before its request (the topics
  // are not ordered with one another) waits a moment for it.
  if (s.topic != &bus::Topic<EpisodeRequest>()) {
    Hold(id, s);
    return;
  }
  Episode* ep = Open(id);
  std::deque<Held> held;
  if (auto h = held_.find(id); h != held_.end()) {
    held.swap(h->second);
    held_.erase(h);
    for (const Held& m : held) held_bytes_ -= m.sample.bytes.size();
  }
  if (!ep) {
    std::lock_guard lock(mu_);
    totals_.unrequested += held.size();
    return;
  }
  WriteTo(ep, s);
  for (const Held& m : held) WriteTo(ep, m.sample);
}

void Recorder::Hold(const std::string& id, const bus::CdrSample& s) {
  auto h = held_.find(id);
  if (held_bytes_ + s.bytes.size() > config_.held_bytes ||
      (h == held_.end() && held_.size() >= config_.max_held_episodes)) {
    std::lock_guard lock(mu_);
    ++totals_.unrequested;
    return;
  }
  if (h == held_.end()) h = held_.emplace(id, std::deque<Held>()).first;
  h->second.push_back({s, SteadyNowNs()});
  held_bytes_ += s.bytes.size();
}

void Recorder::ExpireHeld(int64_t now_ns) {
  const auto hold = static_cast<int64_t>(config_.hold_unrequested_s * 1e9);
  uint64_t expired = 0;
  for (auto it = held_.begin(); it != held_.end();) {
    if (now_ns - it->second.front().since_ns < hold) {
      ++it;
      continue;
    }
    for (const Held& m : it->second) held_bytes_ -= m.sample.bytes.size();
    expired += it->second.size();
    it = held_.erase(it);
  }
  if (expired == 0) return;
  std::lock_guard lock(mu_);
  const uint64_t before = totals_.unrequested;
  totals_.unrequested += expired;
  // Logged at the first and then at every 1000th, not per message: a flood must not flood the log.
  if (before == 0 || before / 1000 != totals_.unrequested / 1000) {
    std::cerr << "h2r-recorder: " << totals_.unrequested
              << " messages of episodes never requested, not recorded\n";
  }
}

void Recorder::WriteTo(Episode* ep, const bus::CdrSample& s) {
  if (ep->lost) return;  // already reported; its file is not kept
  auto ch = ep->channels.find(s.topic);
  if (ch == ep->channels.end()) {
    const std::string type(s.topic->type_name);
    auto schema = ep->writer->AddSchema(type, "omgidl", bus::IdlText());
    if (!schema.ok()) return;
    auto channel = ep->writer->AddChannel(schema.value(), s.topic->name, "cdr", {});
    if (!channel.ok()) return;
    ch = ep->channels.emplace(s.topic, channel.value()).first;
  }
  mcap::Message m;
  m.channel_id = ch->second;
  m.sequence = ep->sequence[s.topic]++;
  m.log_time = static_cast<mcap::Timestamp>(s.received_wall_ns);
  m.publish_time = static_cast<mcap::Timestamp>(s.source_wall_ns);
  m.data = s.bytes;
  const mcap::Status st = ep->writer->Write(m);
  if (!st.ok()) {
    {
      std::lock_guard lock(mu_);
      ++totals_.errors;
    }
    Lost(*ep, st.message());
    return;
  }
  {
    std::lock_guard lock(mu_);
    ++totals_.messages;
    ++ep->messages;
    if (ep->unflushed_since_ns == 0) ep->unflushed_since_ns = SteadyNowNs();
  }
  if (s.topic == &bus::Topic<ServiceHeartbeat>()) return;
  if (s.topic != &bus::Topic<EpisodeRequest>()) ep->only_request = false;
  // Episode metadata, from the messages that carry it.
  if (s.topic == &bus::Topic<EpisodeRequest>()) {
    EpisodeRequest r;
    std::string error;
    if (bus::DeserializeCdr(s.bytes, &r, &error)) {
      ep->metadata["study_id"] = r.study_id;
      ep->metadata["scenario"] = std::string(Name(r.scenario));
      ep->metadata["mistake"] = std::string(Name(r.mistake));
      ep->metadata["seed"] = std::to_string(r.seed);
      ep->metadata["participant"] = r.participant;
      ep->metadata["case"] = std::to_string(r.case_number);
      ep->simulator_id = r.simulator_id;
    }
  } else if (s.topic == &bus::Topic<ReminderEncoding>()) {
    ReminderEncoding e;
    std::string error;
    if (bus::DeserializeCdr(s.bytes, &e, &error)) ep->metadata["model_version"] = e.model_version;
  } else if (s.topic == &bus::Topic<EpisodeOutcome>()) {
    ep->outcome_wall_ns = s.received_wall_ns;
  }
  if (config_.foxglove_views) WriteViews(ep, s);
}


void Recorder::WriteViews(Episode* ep, const bus::CdrSample& s) {
  // Foxglove's views of the cameras, the scene and the attention (foxglove/views.h), stamped
  // as the message they come from.
  std::vector<foxglove::ViewMessage> views;
  std::string error;
  if (s.topic == &bus::Topic<CameraImage>()) {
    CameraImage m;
    if (bus::DeserializeCdr(s.bytes, &m, &error)) views = views_.OnCameraImage(m);
  } else if (s.topic == &bus::Topic<WorldState>()) {
    // A scene is made of one state in ten (10 of 100 Hz): the others are not decoded at all.
    const auto stamp = bus::PeekStamp(s.bytes);
    WorldState m;
    if ((!stamp || views_.SceneDue(stamp->episode_id, stamp->sim_time_ns)) &&
        bus::DeserializeCdr(s.bytes, &m, &error)) {
      views = views_.OnWorldState(m);
    }
  } else if (s.topic == &bus::Topic<AttentionMap>()) {
    AttentionMap m;
    if (bus::DeserializeCdr(s.bytes, &m, &error)) views = views_.OnAttentionMap(m);
  } else if (s.topic == &bus::Topic<EpisodeOutcome>()) {
    views_.Forget(ep->id);
  }
  for (const foxglove::ViewMessage& v : views) {
    auto ch = ep->view_channels.find(v.topic);
    if (ch == ep->view_channels.end()) {
      auto schema = ep->writer->AddSchema(v.schema, "omgidl", foxglove::IdlText());
      if (!schema.ok()) continue;
      auto channel = ep->writer->AddChannel(schema.value(), v.topic, "cdr", {});
      if (!channel.ok()) continue;
      ch = ep->view_channels.emplace(v.topic, std::make_pair(channel.value(), 0u)).first;
    }
    mcap::Message m;
    m.channel_id = ch->second.first;
    m.sequence = ch->second.second++;
    m.log_time = static_cast<mcap::Timestamp>(s.received_wall_ns);
    m.publish_time = static_cast<mcap::Timestamp>(s.source_wall_ns);
    m.data = v.cdr;
    const mcap::Status st = ep->writer->Write(m);
    std::lock_guard lock(mu_);
    if (!st.ok()) {
      ++totals_.errors;
      continue;
    }
    ++totals_.views;
    ++ep->messages;
  }
}

std::chrono::nanoseconds Recorder::CloseDue(int64_t now_wall_ns, std::chrono::nanoseconds idle) {
  const auto after = static_cast<int64_t>(config_.close_after_s * 1e9);
  int64_t next = idle.count();
  std::vector<std::string> due;
  for (const auto& [id, ep] : episodes_) {
    if (ep->outcome_wall_ns == 0) continue;
    const int64_t age = now_wall_ns - ep->outcome_wall_ns;
    if (age > after) {
      due.push_back(id);
    } else {
      next = std::min(next, after - age + 1);
    }
  }
  for (const std::string& id : due) Close(id);
  return std::chrono::nanoseconds(std::max<int64_t>(next, 1'000'000));
}

void Recorder::Close(const std::string& episode_id) {
  auto it = episodes_.find(episode_id);
  if (it == episodes_.end()) return;
  Episode& ep = *it->second;
  if (!ep.metadata.contains("model_version")) ep.metadata["model_version"] = "none";
  // This episode's drops: every topic of the file (zeros included), the episode's own drops,
  // and drops of episode-less messages (heartbeats) while the file was open.
  std::map<std::string, uint64_t> counts;
  for (const auto& [topic, channel] : ep.channels) counts[std::string(topic->name)] = 0;
  // Views are made from written messages, never queued: a dropped source message is counted on
  // its own topic, and its view is simply not made.
  for (const auto& [topic, channel] : ep.view_channels) counts[topic] = 0;
  {
    std::lock_guard lock(mu_);
    if (auto d = episode_drops_.find(episode_id); d != episode_drops_.end()) {
      for (const auto& [topic, n] : d->second) counts[topic] += n;
      episode_drops_.erase(d);
    }
    for (const auto& [topic, n] : shared_drops_) {
      const auto before = ep.shared_drops_at_open.find(topic);
      const uint64_t since = n - (before == ep.shared_drops_at_open.end() ? 0 : before->second);
      if (since > 0) counts[topic] += since;
    }
  }
  mcap::KeyValueMap drops;
  for (const auto& [topic, n] : counts) drops[topic] = std::to_string(n);
  mcap::Status st = ep.writer->WriteMetadata("h2r.episode", ep.metadata);
  if (const mcap::Status d = ep.writer->WriteMetadata("h2r.drops", drops); st.ok()) st = d;
  if (const mcap::Status c = ep.writer->Close(); st.ok()) st = c;
  // Kept only when whole: closed, synced and renamed; a lost file stays a .part.
  std::string error;
  bool ok = st.ok() && !ep.lost;
  if (!st.ok()) error = st.message();
  if (ok && !durable::Commit(ep.temp_path, ep.path, &error)) ok = false;
  if (!ok && !ep.lost) Lost(ep, error);
  if (ok) {
    RecordingStatus kept;
    kept.episode_id = episode_id;
    kept.ok = true;
    kept.closed = true;
    kept.path = ep.path;
    kept.messages = ep.messages;
    std::lock_guard lock(mu_);
    statuses_.push_back(std::move(kept));
  }
  std::lock_guard lock(mu_);
  if (!ok) ++totals_.errors;
  totals_.stored_chunks += ep.writer->stats().stored_chunks;
  closed_.insert(episode_id);
  episodes_.erase(it);
}

}  // namespace h2r::recorder

namespace h2r::recorder {

void Recorder::Lost(Episode& ep, const std::string& error) {
  if (ep.lost) return;
  ep.lost = true;
  std::cerr << "h2r-recorder: " << ep.id << ": recording lost: " << error << "\n";
  RecordingStatus st;
  st.episode_id = ep.id;
  st.ok = false;
  st.path = ep.path;
  st.error = error;
  st.messages = ep.messages;
  std::lock_guard lock(mu_);
  ++totals_.lost_files;
  statuses_.push_back(std::move(st));
}

void Recorder::Evict(const std::string& episode_id) {
  auto it = episodes_.find(episode_id);
  if (it == episodes_.end()) return;
  const std::string temp = it->second->temp_path;
  episodes_.erase(it);  // closes the writer
  std::error_code ec;
  std::filesystem::remove(temp, ec);
  std::lock_guard lock(mu_);
  ++totals_.evicted;
  if (totals_.evicted == 1 || totals_.evicted % 1000 == 0) {
    std::cerr << "h2r-recorder: " << totals_.evicted << " files of episodes that had only a "
              << "request closed and removed, to keep at most " << config_.max_open_files
              << " open (a flood of requests?)\n";
  }
}

bool Recorder::MoveAside(const std::string& path, const std::string& episode_id,
                         std::string* error) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) return true;
  const fs::path dir = fs::path(config_.out_dir) / "aborted";
  fs::create_directories(dir, ec);
  for (int n = 1; n < 100000; ++n) {
    const fs::path to = dir / (episode_id + "." + std::to_string(n) + ".mcap");
    if (fs::exists(to, ec)) continue;
    fs::rename(path, to, ec);
    if (ec) {
      *error = path + ": cannot move the earlier file aside to " + to.string() + ": " +
               ec.message();
      return false;
    }
    std::cerr << "h2r-recorder: " << episode_id << " starts again: moved " << path << " to "
              << to.string() << "\n";
    std::lock_guard lock(mu_);
    ++totals_.moved_aside;
    return true;
  }
  *error = path + ": too many earlier files in " + dir.string();
  return false;
}

std::vector<RecordingStatus> Recorder::TakeStatuses() {
  std::lock_guard lock(mu_);
  std::vector<RecordingStatus> out;
  out.swap(statuses_);
  return out;
}

}  // namespace h2r::recorder
