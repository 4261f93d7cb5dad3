// libFuzzer target: any byte string, read as an MCAP file, yields a Status, never a crash.
// Built with -fsanitize=fuzzer,address when H2R_FUZZ=ON (clang); always built into the
// corpus-replay test (fuzz_corpus_main.cpp).
#include "fuzz_reader.h"

#include <span>
#include <vector>

#include "mcap/reader.h"

namespace h2r::mcap::fuzz {

Status ReadEverything(const uint8_t* data, size_t size) {
  ReaderOptions options;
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

}  // namespace h2r::mcap::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  h2r::mcap::fuzz::ReadEverything(data, size).IgnoreError();
  return 0;
}
