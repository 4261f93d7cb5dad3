#include "cyclone_cdr.h"

#include <dds/ddsi/ddsi_serdata.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

namespace h2r::recorder::testing {
namespace {

[[noreturn]] void Die(const char* what, dds_return_t rc) {
  std::fprintf(stderr, "CycloneCdr: %s failed: %s\n", what, dds_strretcode(rc));
  std::abort();
}

// Loopback only, no multicast: the test domain never leaves the machine.
constexpr const char* kConfig =
    "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/>"
    "</Peers></Discovery>";

}  // namespace

CycloneCdr::CycloneCdr(dds_domainid_t domain) {
  domain_ = dds_create_domain(domain, kConfig);
  if (domain_ < 0) Die("dds_create_domain", domain_);
  participant_ = dds_create_participant(domain, nullptr, nullptr);
  if (participant_ < 0) Die("dds_create_participant", participant_);
}

CycloneCdr::~CycloneCdr() {
  dds_delete(participant_);
  dds_delete(domain_);
}

std::vector<uint8_t> CycloneCdr::ToCdr(const dds_topic_descriptor_t* descriptor,
                                       const std::string& topic, const void* sample) {
  auto it = endpoints_.find(topic);
  if (it == endpoints_.end()) {
    // Reliable, keep-all: the one written sample is always there to take.
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
    Endpoints e{};
    e.topic = dds_create_topic(participant_, descriptor, topic.c_str(), qos, nullptr);
    if (e.topic < 0) Die("dds_create_topic", e.topic);
    e.reader = dds_create_reader(participant_, e.topic, qos, nullptr);
    if (e.reader < 0) Die("dds_create_reader", e.reader);
    e.writer = dds_create_writer(participant_, e.topic, qos, nullptr);
    if (e.writer < 0) Die("dds_create_writer", e.writer);
    dds_delete_qos(qos);
    it = endpoints_.emplace(topic, e).first;
  }
  const Endpoints& e = it->second;
  const dds_return_t rc = dds_write(e.writer, sample);
  if (rc < 0) Die("dds_write", rc);
  // Local delivery is immediate in Cyclone, but allow for a short delay.
  for (int attempt = 0; attempt < 2000; ++attempt) {
    ddsi_serdata* serdata = nullptr;
    dds_sample_info_t info;
    const dds_return_t n = dds_takecdr(e.reader, &serdata, 1, &info, DDS_ANY_STATE);
    if (n < 0) Die("dds_takecdr", n);
    if (n == 1) {
      std::vector<uint8_t> bytes(ddsi_serdata_size(serdata));
      ddsi_serdata_to_ser(serdata, 0, bytes.size(), bytes.data());
      ddsi_serdata_unref(serdata);
      if (info.valid_data) return bytes;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::fprintf(stderr, "CycloneCdr: no sample on %s after 2 s\n", topic.c_str());
  std::abort();
}

}  // namespace h2r::recorder::testing
