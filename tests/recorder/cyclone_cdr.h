// Test helper: the exact CDR bytes Cyclone DDS puts on the wire for a sample of an idlc type.
//
// One participant on a private domain (no multicast, loopback only): for each type a topic, a
// writer and a reader; ToCdr() writes the sample and takes it back as serialized data
// (dds_takecdr), so the bytes are what a recorder subscribed to the topic would store:
// a 4-byte encapsulation header, then the (XCDR2 for @appendable types) payload.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace h2r::recorder::testing {

class CycloneCdr final {
 public:
  /// Aborts the test program (with a message) if DDS cannot be started: tests need it.
  explicit CycloneCdr(dds_domainid_t domain);
  ~CycloneCdr();
  CycloneCdr(const CycloneCdr&) = delete;
  CycloneCdr& operator=(const CycloneCdr&) = delete;

  /// The serialized sample (encapsulation header included). `topic` is the DDS topic name.
  std::vector<uint8_t> ToCdr(const dds_topic_descriptor_t* descriptor, const std::string& topic,
                             const void* sample);

 private:
  struct Endpoints {
    dds_entity_t topic;
    dds_entity_t writer;
    dds_entity_t reader;
  };
  dds_entity_t domain_ = 0;
  dds_entity_t participant_ = 0;
  std::map<std::string, Endpoints> endpoints_;
};

}  // namespace h2r::recorder::testing
