#include "bus/cyclone_bus.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <set>
#include <vector>

#include "dds/dds.h"
#include "dds/ddsi/ddsi_serdata.h"

namespace h2r::bus {
namespace {

constexpr uint32_t kBatch = 64;

// Owns a dds_qos_t.
struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr MakeQos(Qos profile) {
  QosPtr qos(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  switch (profile) {
    case Qos::kControl: dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0); break;
    case Qos::kState: dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 64); break;
    case Qos::kSensor: dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 8); break;
    case Qos::kLiveness:
      // Late joiners (a study starting) see every live service's newest heartbeat at once;
      // the data dies with the writer, so a dead service disappears.
      dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
      break;
  }
  return qos;
}

std::string Err(const char* what, dds_return_t rc) {
  return std::string(what) + ": " + dds_strretcode(rc);
}

std::string GuidHex(const dds_guid_t& g) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (uint8_t b : g.v) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

// Every alive endpoint that `reader` (of DCPSPublication or DCPSSubscription) knows of, as
// (participant GUID, topic name).
std::vector<std::pair<std::string, std::string>> AliveEndpoints(dds_entity_t reader) {
  std::vector<std::pair<std::string, std::string>> out;
  constexpr uint32_t kMax = 4096;
  std::vector<void*> samples(kMax, nullptr);
  std::vector<dds_sample_info_t> infos(kMax);
  const dds_return_t n =
      dds_read_mask(reader, samples.data(), infos.data(), kMax, kMax,
                    DDS_ANY_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ALIVE_INSTANCE_STATE);
  if (n <= 0) return out;
  for (dds_return_t i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
    out.emplace_back(GuidHex(e->participant_key), e->topic_name ? e->topic_name : "");
  }
  dds_return_loan(reader, samples.data(), n);
  return out;
}

// The domains on which this process turned write batching on: every writer of such a domain in
// this process batches, so a bus there that batches nothing still flushes each write.
std::mutex batching_mu;
std::set<uint32_t> batching_domains;

}  // namespace

std::unique_ptr<CycloneBus> CycloneBus::Create(uint32_t domain, std::string* error,
                                               Writers writers,
                                               std::vector<const TopicInfo*> batched) {
  dds_entity_t configured = 0;  // the domain made with that configuration, deleted with the bus
  if (!batched.empty()) {
    // The domain's configuration is CYCLONEDDS_URI's with write batching on top (a later
    // element of the list overrides an earlier one); it holds for this process's writers only.
    const char* uri = std::getenv("CYCLONEDDS_URI");
    std::string config = uri != nullptr && *uri != '\0' ? std::string(uri) + "," : std::string();
    config += "<Internal><WriteBatch>true</WriteBatch></Internal>";
    configured = dds_create_domain(domain, config.c_str());
    if (configured < 0) {
      if (error) {
        *error = Err(("cannot configure DDS domain " + std::to_string(domain) +
                      " for batched writes (a batching bus must be its process's first on the "
                      "domain)").c_str(),
                     configured);
      }
      return nullptr;
    }
  }
  bool domain_batches = false;
  {
    std::lock_guard lock(batching_mu);
    if (configured > 0) batching_domains.insert(domain);
    domain_batches = batching_domains.count(domain) > 0;
  }
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  if (pp < 0) {
    if (error) *error = Err(("cannot join DDS domain " + std::to_string(domain)).c_str(), pp);
    if (configured > 0) dds_delete(configured);
    return nullptr;
  }
  const dds_entity_t ws = dds_create_waitset(pp);
  const dds_entity_t guard = dds_create_guardcondition(pp);
  if (ws < 0 || guard < 0 || dds_waitset_attach(ws, guard, 0) < 0) {
    if (error) *error = "cannot create the DDS waitset";
    dds_delete(pp);
    if (configured > 0) dds_delete(configured);
    return nullptr;
  }
  auto bus = std::unique_ptr<CycloneBus>(
      new CycloneBus(domain, pp, ws, guard, writers, std::move(batched)));
  bus->configured_domain_ = configured;
  bus->domain_batches_ = domain_batches;
  return bus;
}

CycloneBus::CycloneBus(uint32_t domain, int32_t participant, int32_t waitset, int32_t guard,
                       Writers writers, std::vector<const TopicInfo*> batched)
    : domain_(domain), participant_(participant), waitset_(waitset), guard_(guard),
      writers_(writers), batched_(std::move(batched)) {}

CycloneBus::~CycloneBus() {
  dds_delete(participant_);
  if (configured_domain_ > 0) {
    dds_delete(configured_domain_);
    std::lock_guard lock(batching_mu);
    batching_domains.erase(domain_);
  }
}

CycloneBus::Endpoint& CycloneBus::Ensure(const TopicInfo& topic) {
  std::lock_guard lock(mu_);
  Endpoint& ep = endpoints_[&topic];
  if (ep.topic == 0) {
    QosPtr qos = MakeQos(topic.qos);
    const std::string name(topic.name);
    ep.topic = dds_create_topic(participant_, topic.descriptor, name.c_str(), qos.get(), nullptr);
    // A topic that cannot be created is a programming error (bad name or descriptor).
    if (ep.topic < 0) {
      fprintf(stderr, "fatal: %s\n", Err(("dds_create_topic " + name).c_str(), ep.topic).c_str());
      abort();
    }
  }
  return ep;
}

int32_t CycloneBus::EnsureWriter(const TopicInfo& topic) {
  Endpoint& ep = Ensure(topic);
  std::lock_guard lock(mu_);
  if (ep.writer == 0) {
    QosPtr qos = MakeQos(topic.qos);
    if (writers_ == Writers::kKeepAll) dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
    ep.writer = dds_create_writer(participant_, ep.topic, qos.get(), nullptr);
    if (ep.writer < 0) {
      fprintf(stderr, "fatal: %s\n", Err("dds_create_writer", ep.writer).c_str());
      abort();
    }
  }
  return ep.writer;
}

int32_t CycloneBus::MakeReader(const TopicInfo& topic, Endpoint& ep) {
  QosPtr qos = MakeQos(topic.qos);
  const dds_entity_t reader = dds_create_reader(participant_, ep.topic, qos.get(), nullptr);
  if (reader < 0) {
    fprintf(stderr, "fatal: %s\n", Err("dds_create_reader", reader).c_str());
    abort();
  }
  const dds_entity_t cond = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset_, cond, reader);
  return reader;
}

int32_t CycloneBus::MakeCdrReader(const TopicInfo& topic, Endpoint& ep) {
  QosPtr qos = MakeQos(topic.qos);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
  ep.info = &topic;
  ep.bus = this;
  dds_listener_t* listener = dds_create_listener(&ep);
  dds_lset_data_available(listener, &CycloneBus::OnCdrArrival);
  const dds_entity_t reader = dds_create_reader(participant_, ep.topic, qos.get(), listener);
  dds_delete_listener(listener);
  if (reader < 0) {
    fprintf(stderr, "fatal: %s\n", Err("dds_create_reader", reader).c_str());
    abort();
  }
  return reader;
}

void CycloneBus::AdvertiseErased(const TopicInfo& topic) { EnsureWriter(topic); }

void CycloneBus::PublishErased(const TopicInfo& topic, const void* msg) {
  void* sample = dds_alloc(topic.descriptor->m_size);
  std::memset(sample, 0, topic.descriptor->m_size);
  topic.to_c(msg, sample);
  WriteC(topic, sample);
  dds_sample_free(sample, topic.descriptor, DDS_FREE_ALL);
}

// Recorded bytes go straight into the C sample that dds_write takes: no C++ struct between,
// which halves the copies of a camera image.
bool CycloneBus::PublishCdr(const TopicInfo& topic, std::span<const uint8_t> cdr) {
  void* sample = dds_alloc(topic.descriptor->m_size);
  std::memset(sample, 0, topic.descriptor->m_size);
  const bool ok = DeserializeCdrToC(topic, cdr, sample, nullptr);
  if (ok) {
    WriteC(topic, sample);
  } else {
    std::lock_guard lock(mu_);
    ++counters_.malformed;
  }
  dds_sample_free(sample, topic.descriptor, DDS_FREE_ALL);
  return ok;
}

void CycloneBus::WriteC(const TopicInfo& topic, const void* sample) {
  const int32_t writer = EnsureWriter(topic);
  const dds_return_t rc = dds_write(writer, sample);
  const bool held = std::find(batched_.begin(), batched_.end(), &topic) != batched_.end();
  // Where the domain batches, a topic not batched goes out now, as it would without.
  if (domain_batches_ && !held) dds_write_flush(writer);
  std::lock_guard lock(mu_);
  if (held && std::find(unflushed_.begin(), unflushed_.end(), writer) == unflushed_.end()) {
    unflushed_.push_back(writer);
  }
  if (rc < 0) {
    ++counters_.lost;
    fprintf(stderr, "warning: %s\n", Err(("dds_write " + std::string(topic.name)).c_str(), rc).c_str());
    return;
  }
  ++counters_.published;
}

void CycloneBus::Flush() {
  std::vector<int32_t> writers;
  {
    std::lock_guard lock(mu_);
    writers.swap(unflushed_);
  }
  for (const int32_t w : writers) dds_write_flush(w);
}

void CycloneBus::SubscribeErased(const TopicInfo& topic, std::function<void(const void*)> h) {
  Endpoint& ep = Ensure(topic);
  if (ep.reader == 0) ep.reader = MakeReader(topic, ep);
  ep.handlers.push_back(std::move(h));
}

void CycloneBus::SubscribeOwnedErased(const TopicInfo& topic, std::function<void(void*)> h) {
  Endpoint& ep = Ensure(topic);
  if (ep.reader == 0) ep.reader = MakeReader(topic, ep);
  ep.owning_handlers.push_back(std::move(h));
}

void CycloneBus::SubscribeCdr(const TopicInfo& topic, CdrHandler handler) {
  SubscribeCdr(topic, std::move(handler), CdrFilter());
}

void CycloneBus::SubscribeCdr(const TopicInfo& topic, CdrHandler handler, CdrFilter accept) {
  Endpoint& ep = Ensure(topic);
  {
    std::lock_guard lock(ep.arrived_mu);
    ep.cdr_filters.push_back(std::move(accept));
  }
  ep.cdr_handlers.push_back(std::move(handler));
  if (ep.cdr_reader == 0) ep.cdr_reader = MakeCdrReader(topic, ep);
}

int CycloneBus::DrainTyped(const TopicInfo& topic, Endpoint& ep) {
  int delivered = 0;
  for (;;) {
    void* samples[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const int n = dds_take(ep.reader, samples, infos, kBatch, kBatch);
    if (n <= 0) break;
    std::vector<void*> messages;
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      void* cpp = topic.new_cpp();
      topic.from_c(samples[i], cpp);
      messages.push_back(cpp);
    }
    dds_return_loan(ep.reader, samples, n);
    for (void* cpp : messages) {
      // Copy: a handler may subscribe more handlers.
      const auto handlers = ep.handlers;
      const auto owners = ep.owning_handlers;
      for (const auto& h : handlers) h(cpp);
      // The last owner takes the message itself, any before it a copy.
      for (size_t i = 0; i < owners.size(); ++i) {
        if (i + 1 == owners.size()) {
          owners[i](cpp);
        } else {
          void* copy = topic.clone_cpp(cpp);
          owners[i](copy);
          topic.delete_cpp(copy);
        }
      }
      topic.delete_cpp(cpp);
      ++delivered;
    }
    if (static_cast<uint32_t>(n) < kBatch) break;
  }
  return delivered;
}

void CycloneBus::OnCdrArrival(int32_t reader, void* arg) {
  auto* ep = static_cast<Endpoint*>(arg);
  for (;;) {
    ddsi_serdata* data[kBatch];
    dds_sample_info_t infos[kBatch];
    const int n = dds_takecdr(reader, data, kBatch, infos, DDS_ANY_STATE);
    if (n <= 0) break;
    const int64_t now = WallNowNs();
    std::vector<Endpoint::Arrived> samples;
    for (int i = 0; i < n; ++i) {
      if (infos[i].valid_data) {
        const size_t size = ddsi_serdata_size(data[i]);
        ddsrt_iovec_t ref;
        ddsi_serdata* held = ddsi_serdata_to_ser_ref(data[i], 0, size, &ref);
        const bool contiguous = ref.iov_len == size;
        // The filters judge the bytes where they lie (a fragmented sample is copied out first).
        std::vector<uint8_t> bytes;
        if (!contiguous) {
          bytes.resize(size);
          ddsi_serdata_to_ser(data[i], 0, size, bytes.data());
        }
        const std::span<const uint8_t> view =
            contiguous ? std::span<const uint8_t>(static_cast<const uint8_t*>(ref.iov_base), size)
                       : std::span<const uint8_t>(bytes);
        uint64_t takers = ~0ull;
        {
          std::lock_guard lock(ep->arrived_mu);
          const size_t filters = std::min<size_t>(ep->cdr_filters.size(), 64);
          for (size_t f = 0; f < filters; ++f) {
            if (ep->cdr_filters[f] && !ep->cdr_filters[f](view)) takers &= ~(1ull << f);
          }
        }
        if (takers != 0) {
          Endpoint::Arrived a;
          a.handlers = takers;
          a.sample.topic = ep->info;
          // Copied from a reference to the sample's bytes, not into a zero-filled buffer: one
          // pass over a 230 KB frame instead of two.
          if (contiguous) {
            a.sample.bytes.assign(view.begin(), view.end());
          } else {
            a.sample.bytes = std::move(bytes);
          }
          a.sample.source_wall_ns = infos[i].source_timestamp;
          a.sample.received_wall_ns = now;
          samples.push_back(std::move(a));
        }
        ddsi_serdata_to_ser_unref(held, &ref);
      }
      ddsi_serdata_unref(data[i]);
    }
    if (!samples.empty()) {
      {
        std::lock_guard lock(ep->arrived_mu);
        for (Endpoint::Arrived& a : samples) ep->arrived.push_back(std::move(a));
      }
      ep->bus->Wake();
    }
    if (static_cast<uint32_t>(n) < kBatch) break;
  }
}

int CycloneBus::DrainCdr(Endpoint& ep) {
  std::deque<Endpoint::Arrived> samples;
  {
    std::lock_guard lock(ep.arrived_mu);
    samples.swap(ep.arrived);
  }
  // Copied once per drain, not per sample (camera frames are the hot path); a handler that
  // subscribes another one reaches the next drain.
  const auto handlers = ep.cdr_handlers;
  for (Endpoint::Arrived& a : samples) {
    // Each handler that took the sample; the last of them gets it moved, the others a copy.
    size_t last = handlers.size();
    for (size_t i = 0; i < handlers.size(); ++i) {
      if (i >= 64 || (a.handlers >> i) & 1) last = i;
    }
    for (size_t i = 0; i < last; ++i) {
      if (i >= 64 || (a.handlers >> i) & 1) handlers[i](a.sample);
    }
    if (last < handlers.size()) handlers[last](std::move(a.sample));
  }
  return static_cast<int>(samples.size());
}

int CycloneBus::Spin(std::chrono::milliseconds timeout) {
  dds_attach_t triggered[kBatch];
  const dds_return_t n =
      dds_waitset_wait(waitset_, triggered, kBatch, DDS_MSECS(timeout.count()));
  if (n > 0) {
    bool woken = false;
    dds_take_guardcondition(guard_, &woken);
  }
  // Drain every reader: cheap for a dozen topics, and nothing waits behind a busy one.
  int delivered = 0;
  for (const TopicInfo* topic : AllTopics()) {
    Endpoint* ep = nullptr;
    {
      std::lock_guard lock(mu_);
      auto it = endpoints_.find(topic);
      if (it != endpoints_.end()) ep = &it->second;  // nodes are stable in unordered_map
    }
    if (!ep) continue;
    if (ep->reader != 0) delivered += DrainTyped(*topic, *ep);
    if (ep->cdr_reader != 0) delivered += DrainCdr(*ep);
  }
  std::lock_guard lock(mu_);
  counters_.delivered += static_cast<uint64_t>(delivered);
  return delivered;
}

void CycloneBus::Wake() { dds_set_guardcondition(guard_, true); }

uint32_t CycloneBus::MatchedReaders(const TopicInfo& topic) {
  dds_publication_matched_status_t status;
  if (dds_get_publication_matched_status(EnsureWriter(topic), &status) < 0) return 0;
  return status.current_count;
}

CycloneBus::Matches CycloneBus::Matched() const {
  Matches m;
  std::lock_guard lock(mu_);
  for (const auto& [topic, ep] : endpoints_) {
    dds_publication_matched_status_t pub;
    if (ep.writer != 0 && dds_get_publication_matched_status(ep.writer, &pub) == 0) {
      m.readers += pub.current_count;
    }
    for (dds_entity_t reader : {ep.reader, ep.cdr_reader}) {
      dds_subscription_matched_status_t sub;
      if (reader != 0 && dds_get_subscription_matched_status(reader, &sub) == 0) {
        m.writers += sub.current_count;
      }
    }
  }
  return m;
}

std::string CycloneBus::ParticipantId() const {
  dds_guid_t guid;
  if (dds_get_guid(participant_, &guid) != DDS_RETCODE_OK) return "";
  return GuidHex(guid);
}

std::map<std::string, CycloneBus::Matches> CycloneBus::ExpectedMatches() {
  if (builtin_writers_ <= 0) {
    builtin_writers_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr,
                                         nullptr);
    builtin_readers_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr,
                                         nullptr);
  }
  std::map<std::string, Matches> expected;
  if (builtin_writers_ < 0 || builtin_readers_ < 0) return expected;
  const auto writers = AliveEndpoints(builtin_writers_);
  const auto readers = AliveEndpoints(builtin_readers_);
  std::map<std::string, uint32_t> writers_of, readers_of;  // by topic
  for (const auto& [pp, topic] : writers) ++writers_of[topic];
  for (const auto& [pp, topic] : readers) ++readers_of[topic];
  for (const auto& [pp, topic] : writers) expected[pp].readers += readers_of[topic];
  for (const auto& [pp, topic] : readers) expected[pp].writers += writers_of[topic];
  return expected;
}

bool CycloneBus::WaitForAcks(std::chrono::milliseconds timeout) {
  std::vector<dds_entity_t> writers;
  {
    std::lock_guard lock(mu_);
    for (const auto& [topic, ep] : endpoints_) {
      if (ep.writer != 0) writers.push_back(ep.writer);
    }
  }
  const int64_t end = dds_time() + DDS_MSECS(timeout.count());
  bool all = true;
  for (dds_entity_t w : writers) {
    all = dds_wait_for_acks(w, std::max<int64_t>(0, end - dds_time())) == DDS_RETCODE_OK && all;
  }
  return all;
}

BusCounters CycloneBus::counters() const {
  std::lock_guard lock(mu_);
  BusCounters c = counters_;
  for (const auto& [topic, ep] : endpoints_) {
    for (dds_entity_t reader : {ep.reader, ep.cdr_reader}) {
      if (reader == 0) continue;
      dds_sample_lost_status_t lost;
      dds_sample_rejected_status_t rejected;
      if (dds_get_sample_lost_status(reader, &lost) == 0) c.lost += lost.total_count;
      if (dds_get_sample_rejected_status(reader, &rejected) == 0) c.lost += rejected.total_count;
    }
  }
  return c;
}

}  // namespace h2r::bus
