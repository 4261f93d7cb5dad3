#include "fuzz_targets.h"

#include <unistd.h>

#include <cstdio>
#include <span>
#include <vector>

#include "mcap/reader.h"
#include "recover.h"

namespace h2r::mcap::fuzz {
namespace {

Status ReadAll(const uint8_t* data, size_t size, bool verify_crcs) {
  ReaderOptions options;
  options.verify_crcs = verify_crcs;
  options.max_chunk_size = 64u << 20;  // a corrupt length must not exhaust the fuzzer's memory
  auto opened = Reader::OpenBuffer(std::span<const uint8_t>(data, size), options);
  if (!opened.ok()) return opened.status();
  Reader& reader = *opened.value();
  Status first = reader.summary_status();
  auto keep_first = [&](const Status& s) {
    if (first.ok() && !s.ok()) first = s;
  };
  keep_first(reader.scan_status());

  // Touch every field a caller would.
  volatile uint64_t sink = 0;
  for (const auto& [id, schema] : reader.schemas()) sink = sink + id + schema.data.size();
  for (const auto& [id, channel] : reader.channels()) sink = sink + channel.topic.size();
  for (const auto& m : reader.metadata()) sink = sink + m.metadata.size();
  if (reader.statistics()) sink = sink + reader.statistics()->message_count;

  for (ReadOrder order : {ReadOrder::kLogTime, ReadOrder::kFile}) {
    keep_first(reader.ForEachMessage(
        [&](const MessageView& v) {
          uint64_t sum = v.channel.id;
          for (uint8_t b : v.message.data) sum += b;
          if (v.schema != nullptr) sum += v.schema->id;
          sink = sink + sum;
        },
        order));
  }
  std::vector<uint8_t> records;
  for (const ChunkIndex& ci : reader.chunk_indexes()) keep_first(reader.ReadChunk(ci, &records));
  return first;
}

}  // namespace

Status ReadEverything(const uint8_t* data, size_t size) {
  // Without CRC checks, damaged chunk contents reach the record parsers too.
  ReadAll(data, size, /*verify_crcs=*/false).IgnoreError();
  return ReadAll(data, size, /*verify_crcs=*/true);
}

bool RecoverRoundTrip(const uint8_t* data, size_t size, const std::string& scratch_dir,
                      std::string* violation) {
  const std::string base = scratch_dir + "/h2r_fuzz_recover_" + std::to_string(::getpid());
  const std::string in = base + "_in";
  const std::string out = base + "_out";
  if (FILE* f = std::fopen(in.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  const recorder::RecoverResult r = recorder::Recover(in, out);
  bool ok = true;
  if (r.status.ok()) {
    auto opened = Reader::Open(out);
    uint64_t count[2] = {0, 0};
    if (!opened.ok()) {
      *violation = "output does not open: " + opened.status().ToString();
      ok = false;
    } else if (!opened.value()->has_summary() || !opened.value()->scan_status().ok()) {
      *violation = "output is incomplete: " + opened.value()->summary_status().ToString() + " / " +
                   opened.value()->scan_status().ToString();
      ok = false;
    } else {
      int i = 0;
      for (ReadOrder order : {ReadOrder::kFile, ReadOrder::kLogTime}) {
        Status s = opened.value()->ForEachMessage([&](const MessageView&) { ++count[i]; }, order);
        if (!s.ok()) {
          *violation = "output does not read clean: " + s.ToString();
          ok = false;
        } else if (count[i] != r.messages_kept) {
          *violation = "output holds " + std::to_string(count[i]) + " messages, Recover kept " +
                       std::to_string(r.messages_kept);
          ok = false;
        }
        ++i;
      }
    }
  }
  std::remove(in.c_str());
  std::remove(out.c_str());
  return ok;
}

}  // namespace h2r::mcap::fuzz
