// The Cyclone DDS implementation of the bus: one participant on one domain, a topic, writer
// and reader per message type as needed, one waitset. Subscribe and Spin belong to the one
// thread that spins; Publish and Wake may be called from any thread.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "bus/bus.h"

namespace h2r::bus {

class CycloneBus final : public Bus {
 public:
  // What a writer keeps for readers that are behind: the topic's history (keep-last for
  // sensors, so a live system sheds stale frames), or every sample until it is acknowledged
  // (replay: a recording is re-published whole, the writer blocks instead of dropping).
  enum class Writers { kTopicHistory, kKeepAll };
  // Joins `domain`. The Cyclone configuration comes from CYCLONEDDS_URI, as for any Cyclone
  // program (deploy/cyclonedds/ holds the project's). Returns nullptr with *error on failure.
  //
  // Samples of the `batched` topics are held by their writer until Flush(), which sends them
  // packed: a DDS message of many samples to each reader, one send and one wake-up of each
  // reader's receive thread instead of one per sample (Cyclone's WriteBatch, turned on for
  // this process only). Every other topic is still sent as it is written. The batching is the
  // domain's: a batching bus must be its process's first on the domain (else nullptr), and
  // its last (deleting it deletes the domain, with any other bus of the process on it).
  static std::unique_ptr<CycloneBus> Create(uint32_t domain, std::string* error,
                                            Writers writers = Writers::kTopicHistory,
                                            std::vector<const TopicInfo*> batched = {});
  ~CycloneBus() override;
  CycloneBus(const CycloneBus&) = delete;
  CycloneBus& operator=(const CycloneBus&) = delete;

  bool PublishCdr(const TopicInfo& topic, std::span<const uint8_t> cdr) override;
  void Flush() override;
  void SubscribeCdr(const TopicInfo& topic, CdrHandler handler) override;
  void SubscribeCdr(const TopicInfo& topic, CdrHandler handler, CdrFilter accept) override;
  int Spin(std::chrono::milliseconds timeout) override;
  void Wake() override;
  BusCounters counters() const override;

  uint32_t domain() const { return domain_; }
  // Number of remote readers matched by this process's writer of `topic` (0 if none yet).
  uint32_t MatchedReaders(const TopicInfo& topic);
  // Discovery. Matched(): how many readers this process's writers have matched, and how many
  // writers its readers have matched (this process's own included). ParticipantId(): this
  // process's DDS participant GUID (32 hex digits). ExpectedMatches(): by participant GUID,
  // what each participant's writers and readers should have matched, counted from the DDS
  // built-in topics as far as this process has discovered them (every writer matches every
  // reader of its topic: the topics' QoS are the same on both sides). Not thread-safe with
  // itself: one thread asks.
  struct Matches {
    uint32_t readers = 0;
    uint32_t writers = 0;
  };
  Matches Matched() const;
  std::string ParticipantId() const;
  std::map<std::string, Matches> ExpectedMatches();
  // Waits until every matched reader has acknowledged everything written so far, at most
  // `timeout` in all. Returns false if some writer still had unacknowledged samples.
  bool WaitForAcks(std::chrono::milliseconds timeout);

 protected:
  void PublishErased(const TopicInfo& topic, const void* msg) override;
  void SubscribeErased(const TopicInfo& topic, std::function<void(const void*)> h) override;
  void SubscribeOwnedErased(const TopicInfo& topic, std::function<void(void*)> h) override;
  void AdvertiseErased(const TopicInfo& topic) override;

 private:
  struct Endpoint {
    int32_t topic = 0;
    int32_t writer = 0;
    int32_t reader = 0;
    int32_t cdr_reader = 0;
    std::vector<std::function<void(const void*)>> handlers;
    std::vector<std::function<void(void*)>> owning_handlers;  // SubscribeOwned: run last
    std::vector<CdrHandler> cdr_handlers;
    // A raw sample taken by the DDS thread that received it, stamped there, waiting for Spin,
    // with the handlers whose filters took it (bit i: cdr_handlers[i]; past 64, every one).
    struct Arrived {
      CdrSample sample;
      uint64_t handlers = ~0ull;
    };
    // Its own lock, never held across a DDS call, so the listener cannot deadlock with a
    // thread that creates an entity. It also guards cdr_filters (read by the DDS thread).
    std::mutex arrived_mu;
    std::deque<Arrived> arrived;
    std::vector<CdrFilter> cdr_filters;  // one per cdr_handlers entry; empty: takes everything
    const TopicInfo* info = nullptr;
    CycloneBus* bus = nullptr;
  };
  CycloneBus(uint32_t domain, int32_t participant, int32_t waitset, int32_t guard,
             Writers writers, std::vector<const TopicInfo*> batched);
  Endpoint& Ensure(const TopicInfo& topic);
  int32_t EnsureWriter(const TopicInfo& topic);
  void WriteC(const TopicInfo& topic, const void* c_sample);
  int32_t MakeReader(const TopicInfo& topic, Endpoint& ep);
  // Raw bytes are taken to be kept (the recorder): this reader holds every sample until it is
  // taken, whatever the topic's history depth, so a burst that a live consumer may skip
  // (keep-last camera frames) is recorded whole. A listener takes each sample on the DDS
  // thread that received it, so its reception time is the arrival, not the next Spin.
  int32_t MakeCdrReader(const TopicInfo& topic, Endpoint& ep);
  static void OnCdrArrival(int32_t reader, void* endpoint);
  int DrainTyped(const TopicInfo& topic, Endpoint& ep);
  int DrainCdr(Endpoint& ep);

  uint32_t domain_;
  int32_t participant_;
  int32_t waitset_;
  int32_t guard_;
  Writers writers_;
  std::vector<const TopicInfo*> batched_;  // topics whose samples wait for Flush()
  std::vector<int32_t> unflushed_;         // their writers written since, in order of writing
  int32_t configured_domain_ = 0;          // the domain Create made for batching, if any
  bool domain_batches_ = false;            // this process's writers on the domain batch
  int32_t builtin_writers_ = 0;  // readers of the built-in topics, made by ExpectedMatches
  int32_t builtin_readers_ = 0;
  mutable std::mutex mu_;  // guards endpoints_ (the map, not the handlers) and counters_
  std::unordered_map<const TopicInfo*, Endpoint> endpoints_;
  BusCounters counters_;
};

}  // namespace h2r::bus
