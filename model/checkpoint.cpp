#include "model/checkpoint.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>
#include <vector>

namespace h2r::model {
namespace {

constexpr char kMagic[8] = {'H', '2', 'R', 'A', 'T', 'M', 'D', 'L'};

// Architecture fields in file order.
std::vector<std::pair<const char*, int Architecture::*>> ArchFields() {
  return {{"vocab_size", &Architecture::vocab_size},
          {"embed_dim", &Architecture::embed_dim},
          {"hidden_dim", &Architecture::hidden_dim},
          {"attention_dim", &Architecture::attention_dim},
          {"input_height", &Architecture::input_height},
          {"input_width", &Architecture::input_width},
          {"conv1_channels", &Architecture::conv1_channels},
          {"conv2_channels", &Architecture::conv2_channels},
          {"conv1_stride", &Architecture::conv1_stride},
          {"target_layer", &Architecture::target_layer}};
}

class Writer {
 public:
  template <typename T>
  void Put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<uint16_t>(static_cast<uint16_t>(s.size()));
    out_.append(s);
  }
  void PutBytes(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string& Bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& b, size_t begin, size_t end) : b_(b), at_(begin), end_(end) {}
  template <typename T>
  bool Get(T* v) {
    if (end_ - at_ < sizeof(T)) return false;
    std::memcpy(v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  bool GetString(std::string* s) {
    uint16_t n = 0;
    if (!Get(&n) || end_ - at_ < n) return false;
    s->assign(b_.data() + at_, n);
    at_ += n;
    return true;
  }
  bool GetBytes(void* p, size_t n) {
    if (end_ - at_ < n) return false;
    std::memcpy(p, b_.data() + at_, n);
    at_ += n;
    return true;
  }
  size_t Offset() const { return at_; }

 private:
  const std::string& b_;
  size_t at_, end_;
};

std::string Hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

std::string SerializeCheckpoint(const Checkpoint& c, uint64_t* checksum) {
  Writer payload;
  const auto fields = ArchFields();
  payload.Put<uint32_t>(static_cast<uint32_t>(fields.size()));
  for (const auto& [name, member] : fields) {
    payload.PutString(name);
    payload.Put<int32_t>(c.arch.*member);
  }
  payload.Put<uint32_t>(static_cast<uint32_t>(c.vocab.Size()));
  for (const auto& w : c.vocab.Words()) payload.PutString(w);
  uint32_t tensors = 0;
  c.params.ForEach([&](const char*, const Mat<float>&) { ++tensors; });
  payload.Put<uint32_t>(tensors);
  c.params.ForEach([&](const char* name, const Mat<float>& m) {
    payload.PutString(name);
    payload.Put<uint32_t>(static_cast<uint32_t>(m.rows()));
    payload.Put<uint32_t>(static_cast<uint32_t>(m.cols()));
    payload.PutBytes(m.data(), sizeof(float) * static_cast<size_t>(m.size()));
  });
  payload.Put<uint32_t>(static_cast<uint32_t>(c.notes.size()));
  payload.PutBytes(c.notes.data(), c.notes.size());
  const uint64_t sum = Fnv1a64(payload.Bytes().data(), payload.Bytes().size());
  if (checksum) *checksum = sum;
  Writer file;
  file.PutBytes(kMagic, sizeof kMagic);
  file.Put<uint32_t>(kCheckpointVersion);
  file.Put<uint64_t>(payload.Bytes().size());
  file.PutBytes(payload.Bytes().data(), payload.Bytes().size());
  file.Put<uint64_t>(sum);
  return std::move(file.Bytes());
}

bool ParseCheckpoint(const std::string& b, const std::string& source, Checkpoint* out,
                     uint64_t* checksum, std::string* error) {
  auto fail = [&](const std::string& what) {
    *error = source + ": " + what;
    return false;
  };
  // Header: magic, version, payload size, then the checksum over the payload.
  if (b.size() >= sizeof kMagic && std::memcmp(b.data(), kMagic, sizeof kMagic) == 0 &&
      b.size() < 28) {
    return fail("truncated header: " + std::to_string(b.size()) + " bytes, at least 28 expected");
  }
  if (b.size() < 28 || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0) {
    return fail("not an H2R-AT model: field \"magic\": expected \"H2RATMDL\", found \"" +
                b.substr(0, std::min<size_t>(8, b.size())) + "\"");
  }
  Reader head(b, 8, b.size());
  uint32_t version = 0;
  uint64_t payload_size = 0;
  head.Get(&version);
  head.Get(&payload_size);
  if (version < 1 || version > kCheckpointVersion) {
    return fail("field \"format_version\": expected 1 to " + std::to_string(kCheckpointVersion) +
                ", found " + std::to_string(version));
  }
  if (payload_size != b.size() - 28) {
    return fail("field \"payload_size\": header says " + std::to_string(payload_size) +
                " bytes, file holds " + std::to_string(b.size() - 28) +
                " (truncated or extended file)");
  }
  const size_t begin = 20, end = 20 + payload_size;
  uint64_t stored = 0;
  std::memcpy(&stored, b.data() + end, sizeof stored);
  const uint64_t sum = Fnv1a64(b.data() + begin, payload_size);
  if (sum != stored) {
    return fail("field \"checksum\": expected " + Hex(stored) + " (stored), found " + Hex(sum) +
                " (computed): the file is corrupted");
  }
  Reader r(b, begin, end);
  auto truncated = [&](const std::string& what) {
    return fail("payload offset " + std::to_string(r.Offset()) + ": truncated in " + what);
  };
  // Hyper-parameters, by name and in order.
  Checkpoint c;
  uint32_t n = 0;
  if (!r.Get(&n)) return truncated("hyper-parameters");
  auto fields = ArchFields();
  // Before version 3 no target_layer (none), before version 2 no conv1_stride (always 1).
  if (version < 3) {
    fields.pop_back();
    c.arch.target_layer = 0;
  }
  if (version < 2) fields.pop_back();
  if (n != fields.size()) {
    return fail("field \"hyper_parameter_count\": expected " + std::to_string(fields.size()) +
                ", found " + std::to_string(n));
  }
  for (const auto& [name, member] : fields) {
    std::string got;
    int32_t v = 0;
    if (!r.GetString(&got) || !r.Get(&v)) return truncated("hyper-parameters");
    if (got != name) {
      return fail(std::string("hyper-parameter: expected \"") + name + "\", found \"" + got + "\"");
    }
    c.arch.*member = v;
  }
  if (const std::string why = c.arch.Validate(); !why.empty()) {
    return fail("architecture: " + why);
  }
  // Vocabulary.
  if (!r.Get(&n)) return truncated("vocabulary");
  if (n != static_cast<uint32_t>(c.arch.vocab_size)) {
    return fail("field \"vocabulary\": expected " + std::to_string(c.arch.vocab_size) +
                " words (vocab_size), found " + std::to_string(n));
  }
  std::vector<std::string> words(n);
  for (auto& w : words) {
    if (!r.GetString(&w)) return truncated("vocabulary");
  }
  if (n < 2 || words[0] != "<pad>" || words[1] != "<unk>") {
    return fail("field \"vocabulary\": expected \"<pad>\", \"<unk>\" first");
  }
  c.vocab = Vocabulary::FromWords(std::move(words));
  if (c.vocab.Size() != c.arch.vocab_size) return fail("field \"vocabulary\": duplicate words");
  // Tensors: names and shapes must be exactly those of the architecture.
  c.params.Zeros(c.arch);
  uint32_t expected_tensors = 0;
  // Files before version 3 list no target-layer tensors, before version 4 no a3_wb (their
  // shapes are 0x0 then).
  const auto listed = [&](const char* name) {
    const std::string_view n(name);
    if (version < 3 && n.substr(0, 3) == "a3_") return false;
    return version >= 4 || n != "a3_wb";
  };
  c.params.ForEach([&](const char* name, const Mat<float>&) { expected_tensors += listed(name); });
  if (!r.Get(&n)) return truncated("tensors");
  if (n != expected_tensors) {
    return fail("field \"tensor_count\": expected " + std::to_string(expected_tensors) +
                ", found " + std::to_string(n));
  }
  bool ok = true;
  c.params.ForEach([&](const char* name, Mat<float>& m) {
    if (!ok || !listed(name)) return;
    std::string got;
    uint32_t rows = 0, cols = 0;
    if (!r.GetString(&got) || !r.Get(&rows) || !r.Get(&cols)) {
      ok = truncated("tensor headers");
      return;
    }
    if (got != name) {
      ok = fail(std::string("tensor: expected \"") + name + "\", found \"" + got + "\"");
      return;
    }
    if (rows != m.rows() || cols != m.cols()) {
      ok = fail(std::string("tensor \"") + name + "\": expected shape " +
                std::to_string(m.rows()) + "x" + std::to_string(m.cols()) + ", found " +
                std::to_string(rows) + "x" + std::to_string(cols));
      return;
    }
    if (!r.GetBytes(m.data(), sizeof(float) * static_cast<size_t>(m.size()))) {
      ok = truncated(std::string("tensor \"") + name + "\"");
      return;
    }
    if (!m.allFinite()) ok = fail(std::string("tensor \"") + name + "\": non-finite values");
  });
  if (!ok) return false;
  uint32_t notes = 0;
  if (!r.Get(&notes)) return truncated("notes");
  c.notes.resize(notes);
  if (!r.GetBytes(c.notes.data(), notes)) return truncated("notes");
  if (r.Offset() != end) {
    return fail("payload offset " + std::to_string(r.Offset()) + ": " +
                std::to_string(end - r.Offset()) + " unexpected trailing bytes");
  }
  c.format_version = version;
  *out = std::move(c);
  if (checksum) *checksum = sum;
  return true;
}

bool SaveCheckpoint(const std::string& path, const Checkpoint& c, std::string* error) {
  const std::string bytes = SerializeCheckpoint(c);
  // Write to a temporary file, then rename: a crash never leaves a half-written model.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) {
      *error = tmp + ": cannot write";
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    *error = path + ": cannot rename from " + tmp + ": " + ec.message();
    return false;
  }
  return true;
}

bool LoadCheckpoint(const std::string& path, Checkpoint* out, uint64_t* checksum,
                    std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseCheckpoint(ss.str(), path, out, checksum, error);
}

}  // namespace h2r::model
