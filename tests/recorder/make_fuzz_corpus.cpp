// Writes the seed corpus of the reader fuzz target (tests/recorder/fuzz_corpus/): small valid
// files made by h2r::mcap::Writer (each compression, chunked and not) and corrupt variants of
// them. Deterministic: rerunning it rewrites the same bytes.
//   h2r-make-mcap-fuzz-corpus tests/recorder/fuzz_corpus
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "mcap/writer.h"

namespace {

namespace fs = std::filesystem;
using namespace h2r::mcap;

std::vector<uint8_t> Make(const fs::path& tmp, WriterOptions options, int messages) {
  auto opened = Writer::Open(tmp.string(), options);
  if (!opened.ok()) {
    std::cerr << opened.status().ToString() << "\n";
    std::exit(1);
  }
  Writer& w = *opened.value();
  auto schema = w.AddSchema("h2r::Reminder", "omgidl",
                            std::string_view("module h2r { @appendable struct Reminder { string "
                                             "text; }; };"));
  const ChannelId a = w.AddChannel(schema.value(), "h2r/Reminder", "cdr", {{"k", "v"}}).value();
  const ChannelId b = w.AddChannel(0, "raw", "x-bytes", {}).value();
  for (int i = 0; i < messages; ++i) {
    std::vector<uint8_t> data(static_cast<size_t>(8 + (i * 37) % 60), static_cast<uint8_t>(i));
    const uint64_t t = 1000 + 10 * static_cast<uint64_t>(i) - (i % 3 == 2 ? 15 : 0);
    (void)w.Write({i % 2 == 0 ? a : b, static_cast<uint32_t>(i), t, t, data});
  }
  (void)w.WriteMetadata("h2r.drops", {{"h2r/Reminder", "1"}});
  const std::vector<uint8_t> blob = {9, 8, 7};
  (void)w.WriteAttachment("a.bin", "application/octet-stream", 1, 2, blob);
  (void)w.Close();
  std::ifstream in(tmp, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Offset and total length of the first record with `opcode` after the Header.
std::pair<size_t, size_t> FirstRecord(const std::vector<uint8_t>& b, uint8_t opcode) {
  for (size_t i = 8; i + 9 < b.size();) {
    uint64_t length;
    std::memcpy(&length, b.data() + i + 1, 8);
    if (b[i] == opcode) return {i, 9 + length};
    i += 9 + length;
  }
  std::cerr << "no record with opcode " << int(opcode) << "\n";
  std::exit(1);
}

void Save(const fs::path& dir, const std::string& name, const std::vector<uint8_t>& bytes) {
  std::ofstream(dir / name, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " CORPUS_DIR\n";
    return 2;
  }
  const fs::path dir = argv[1];
  fs::create_directories(dir);
  const fs::path tmp = dir / ".tmp.mcap";

  WriterOptions zstd;
  zstd.chunk_size = 300;
  WriterOptions lz4 = zstd;
  lz4.compression = Compression::kLz4;
  WriterOptions none = zstd;
  none.compression = Compression::kNone;
  WriterOptions loose;
  loose.chunked = false;

  const auto v_zstd = Make(tmp, zstd, 12);
  const auto v_lz4 = Make(tmp, lz4, 12);
  const auto v_none = Make(tmp, none, 12);
  const auto v_loose = Make(tmp, loose, 8);
  const auto v_empty = Make(tmp, WriterOptions{}, 0);
  Save(dir, "valid_zstd.bin", v_zstd);
  Save(dir, "valid_lz4.bin", v_lz4);
  Save(dir, "valid_none.bin", v_none);
  Save(dir, "valid_unchunked.bin", v_loose);
  Save(dir, "valid_empty.bin", v_empty);

  // Corrupt variants.
  auto cut = [](std::vector<uint8_t> b, size_t n) {
    b.resize(n);
    return b;
  };
  auto flip = [](std::vector<uint8_t> b, size_t at) {
    b[at] ^= 0x5A;
    return b;
  };
  Save(dir, "corrupt_truncated_mid_chunk_zstd.bin", cut(v_zstd, v_zstd.size() / 2));
  Save(dir, "corrupt_truncated_mid_chunk_lz4.bin", cut(v_lz4, v_lz4.size() / 3));
  Save(dir, "corrupt_truncated_prefix.bin", cut(v_none, 20));
  Save(dir, "corrupt_no_footer.bin", cut(v_loose, v_loose.size() - 8));
  Save(dir, "corrupt_bad_magic.bin", flip(v_zstd, 1));
  const auto [none_chunk, none_chunk_length] = FirstRecord(v_none, 0x06);
  const auto [zstd_chunk, zstd_chunk_length] = FirstRecord(v_zstd, 0x06);
  const auto [loose_message, loose_message_length] = FirstRecord(v_loose, 0x05);
  // A payload byte of the first (uncompressed) chunk, and a byte of zstd-compressed records.
  Save(dir, "corrupt_chunk_crc.bin", flip(v_none, none_chunk + none_chunk_length - 4));
  Save(dir, "corrupt_zstd_bytes.bin", flip(v_zstd, zstd_chunk + zstd_chunk_length - 6));
  Save(dir, "corrupt_summary_crc.bin", flip(v_zstd, v_zstd.size() - 60));
  Save(dir, "corrupt_data_crc.bin", flip(v_loose, loose_message + loose_message_length - 2));
  // A chunk claiming an enormous uncompressed size (bounded allocation) and a record length
  // larger than the file.
  auto huge = v_zstd;
  const uint64_t big = 1ull << 60;
  std::memcpy(huge.data() + zstd_chunk + 9 + 16, &big, 8);  // Chunk.uncompressed_size
  Save(dir, "corrupt_huge_uncompressed_size.bin", huge);
  auto long_record = v_loose;
  const uint64_t too_long = 0xFFFFFFFFFFFFull;
  std::memcpy(long_record.data() + 8 + 1, &too_long, 8);  // the Header's length
  Save(dir, "corrupt_header_length.bin", long_record);
  fs::remove(tmp);
  std::cout << "corpus written to " << dir << "\n";
  return 0;
}
