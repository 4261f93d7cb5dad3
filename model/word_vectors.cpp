#include "model/word_vectors.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unordered_map>

#include "model/checkpoint.h"  // Fnv1a64

#ifndef H2R_WORD_VECTORS_PATH
#define H2R_WORD_VECTORS_PATH ""
#endif

namespace h2r::model {
namespace {

constexpr char kMagic[8] = {'H', '2', 'R', 'W', 'O', 'R', 'D', 'V'};

bool IsLowerAsciiWord(std::string_view w) {
  return !w.empty() && std::all_of(w.begin(), w.end(), [](char c) { return c >= 'a' && c <= 'z'; });
}

template <typename T>
void Put(std::string* out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out->append(b, sizeof(T));
}

// Bounds-checked little-endian reads from a byte string.
class Reader {
 public:
  Reader(const std::string& b, size_t end) : b_(b), end_(end) {}
  template <typename T>
  bool Get(T* v) {
    return GetBytes(v, sizeof(T));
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
  size_t at_ = 0, end_;
};

// SAX reader of wink's JSON: keeps the first `max_words` plain words of "words" and their
// vectors from "vectors", without building the 300 MB document.
class WinkSax final : public nlohmann::json_sax<nlohmann::json> {
 public:
  WinkSax(int max_words, WordTable* out) : max_words_(max_words), out_(out) {}

  bool null() override { return Value(std::nan("")); }
  bool boolean(bool) override { return Fail("a boolean where a number or word was expected"); }
  bool number_integer(number_integer_t v) override { return Value(static_cast<double>(v)); }
  bool number_unsigned(number_unsigned_t v) override { return Value(static_cast<double>(v)); }
  bool number_float(number_float_t v, const string_t&) override { return Value(v); }
  bool binary(binary_t&) override { return Fail("binary data"); }
  bool string(string_t& s) override {
    if (depth_ == 2 && key_ == "words" && in_array_) {
      const int index = words_seen_++;
      if (static_cast<int>(kept_.size()) < max_words_ && IsLowerAsciiWord(s) &&
          kept_.count(s) == 0) {
        kept_.emplace(s, Kept{static_cast<int>(kept_.size()), index});
        out_->words.push_back(s);
      }
    }
    return true;
  }
  bool start_object(std::size_t) override {
    ++depth_;
    if (depth_ == 2 && key_ == "vectors") {
      if (out_->words.empty()) return Fail("\"vectors\" comes before \"words\"");
      if (dim_ <= 0) return Fail("no \"dimensions\" before \"vectors\"");
      out_->dim = dim_;
      out_->values.assign(out_->words.size() * static_cast<size_t>(dim_), 0.0f);
      filled_.assign(out_->words.size(), false);
    }
    return true;
  }
  bool key(string_t& k) override {
    if (depth_ == 1) key_ = k;
    if (depth_ == 2 && key_ == "vectors") word_ = k;
    return true;
  }
  bool end_object() override {
    --depth_;
    return true;
  }
  bool start_array(std::size_t) override {
    ++depth_;
    in_array_ = true;
    if (depth_ == 3 && key_ == "vectors") {
      numbers_.clear();
      collecting_ = kept_.count(word_) != 0;
    }
    return true;
  }
  bool end_array() override {
    if (depth_ == 3 && key_ == "vectors" && collecting_ && !FinishVector()) return false;
    collecting_ = false;
    --depth_;
    in_array_ = depth_ >= 2;
    return true;
  }
  bool parse_error(std::size_t position, const std::string&,
                   const nlohmann::detail::exception& ex) override {
    error_ = "JSON syntax error near byte " + std::to_string(position) + ": " + ex.what();
    return false;
  }

  // After parsing: every kept word must have had a vector.
  bool Check() {
    if (!error_.empty()) return false;
    if (out_->words.empty()) return Fail("no words");
    if (filled_.empty()) return Fail("no \"vectors\" object");
    for (size_t i = 0; i < filled_.size(); ++i) {
      if (!filled_[i]) return Fail("no vector for \"" + out_->words[i] + "\"");
    }
    return true;
  }
  const std::string& error() const { return error_; }

 private:
  struct Kept {
    int row;    // position in out_->words
    int index;  // position in the file's "words"
  };

  bool Fail(std::string what) {
    if (error_.empty()) error_ = std::move(what);
    return false;
  }
  bool Value(double v) {
    if (depth_ == 1) {
      if (key_ == "dimensions") dim_ = static_cast<int>(v);
      if (key_ == "l2NormIndex") norm_at_ = static_cast<int>(v);
      if (key_ == "wordIndex") index_at_ = static_cast<int>(v);
      if (dim_ > 4096) return Fail("\"dimensions\" is " + std::to_string(dim_));
    }
    if (collecting_) numbers_.push_back(v);
    return true;
  }
  // numbers_ is [D values, l2 norm, index] (positions from l2NormIndex, wordIndex).
  bool FinishVector() {
    const Kept& k = kept_.at(word_);
    const int norm_at = norm_at_ >= 0 ? norm_at_ : dim_;
    const int index_at = index_at_ >= 0 ? index_at_ : dim_ + 1;
    const size_t want = static_cast<size_t>(std::max({dim_, norm_at + 1, index_at + 1}));
    if (numbers_.size() != want) {
      return Fail("vector of \"" + word_ + "\" has " + std::to_string(numbers_.size()) +
                  " numbers; expected " + std::to_string(want));
    }
    if (static_cast<int>(numbers_[static_cast<size_t>(index_at)]) != k.index) {
      return Fail("vector of \"" + word_ + "\" says index " +
                  std::to_string(static_cast<long long>(numbers_[static_cast<size_t>(index_at)])) +
                  "; the word is at " + std::to_string(k.index));
    }
    double norm2 = 0.0;
    float* row = &out_->values[static_cast<size_t>(k.row) * dim_];
    for (int d = 0; d < dim_; ++d) {
      const double x = numbers_[static_cast<size_t>(d)];
      if (!std::isfinite(x)) return Fail("vector of \"" + word_ + "\" has a non-finite value");
      row[d] = static_cast<float>(x);
      norm2 += x * x;
    }
    const double stored = numbers_[static_cast<size_t>(norm_at)];
    if (std::abs(std::sqrt(norm2) - stored) > 1e-3 * std::max(1.0, stored)) {
      return Fail("vector of \"" + word_ + "\" has norm " + std::to_string(std::sqrt(norm2)) +
                  "; the file says " + std::to_string(stored));
    }
    if (filled_[static_cast<size_t>(k.row)]) return Fail("two vectors for \"" + word_ + "\"");
    filled_[static_cast<size_t>(k.row)] = true;
    return true;
  }

  int max_words_;
  WordTable* out_;
  int depth_ = 0;
  bool in_array_ = false, collecting_ = false;
  std::string key_, word_, error_;
  int dim_ = 0, norm_at_ = -1, index_at_ = -1, words_seen_ = 0;
  std::unordered_map<std::string, Kept> kept_;
  std::vector<double> numbers_;
  std::vector<bool> filled_;
};

}  // namespace

// ---- Converter ------------------------------------------------------------------------------

bool ReadWinkJson(const std::string& path, int max_words, WordTable* out, std::string* error) {
  *out = WordTable{};
  if (max_words < 1) {
    *error = "max_words must be at least 1 (got " + std::to_string(max_words) + ")";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  WinkSax sax(max_words, out);
  const bool parsed = nlohmann::json::sax_parse(text, &sax);
  if (!parsed || !sax.Check()) {
    *error = path + ": " + (sax.error().empty() ? "not a wink embeddings file" : sax.error());
    return false;
  }
  return true;
}

bool WriteWordVectors(const std::string& path, const WordTable& table, std::string* error) {
  const size_t n = table.words.size();
  const int dim = table.dim;
  if (dim < 1 || table.values.size() != n * static_cast<size_t>(dim) || n == 0 || n > 0x7fffffffu) {
    *error = "word table: " + std::to_string(n) + " words, dim " + std::to_string(dim) + ", " +
             std::to_string(table.values.size()) + " values";
    return false;
  }
  std::string b(kMagic, sizeof kMagic);
  Put<uint32_t>(&b, kWordVectorsVersion);
  Put<uint32_t>(&b, static_cast<uint32_t>(n));
  Put<uint32_t>(&b, static_cast<uint32_t>(dim));
  Put<uint32_t>(&b, static_cast<uint32_t>(table.source.size()));
  b += table.source;
  // Words: offsets into one blob.
  std::string blob;
  std::vector<uint32_t> offsets = {0};
  for (const std::string& w : table.words) {
    if (w.empty() || w.size() > 255) {
      *error = "word table: word " + std::to_string(offsets.size() - 1) + " is empty or too long";
      return false;
    }
    blob += w;
    offsets.push_back(static_cast<uint32_t>(blob.size()));
  }
  Put<uint32_t>(&b, static_cast<uint32_t>(blob.size()));
  for (uint32_t o : offsets) Put<uint32_t>(&b, o);
  b += blob;
  std::vector<uint32_t> sorted(n);
  for (size_t i = 0; i < n; ++i) sorted[i] = static_cast<uint32_t>(i);
  std::sort(sorted.begin(), sorted.end(),
            [&](uint32_t a, uint32_t c) { return table.words[a] < table.words[c]; });
  for (size_t i = 1; i < n; ++i) {
    if (table.words[sorted[i]] == table.words[sorted[i - 1]]) {
      *error = "word table: \"" + table.words[sorted[i]] + "\" twice";
      return false;
    }
  }
  for (uint32_t s : sorted) Put<uint32_t>(&b, s);
  // Symmetric int8 per row.
  std::vector<int8_t> q(n * static_cast<size_t>(dim));
  for (size_t i = 0; i < n; ++i) {
    const float* v = &table.values[i * dim];
    float max_abs = 0.0f;
    for (int d = 0; d < dim; ++d) max_abs = std::max(max_abs, std::abs(v[d]));
    const float scale = max_abs / 127.0f;
    Put<float>(&b, scale);
    for (int d = 0; d < dim; ++d) {
      const float x = scale > 0.0f ? std::round(v[d] / scale) : 0.0f;
      q[i * dim + d] = static_cast<int8_t>(std::clamp(x, -127.0f, 127.0f));
    }
  }
  b.append(reinterpret_cast<const char*>(q.data()), q.size());
  Put<uint64_t>(&b, Fnv1a64(b.data(), b.size()));
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out || !out.write(b.data(), static_cast<std::streamsize>(b.size())) || !out.flush()) {
      *error = tmp + ": cannot write";
      return false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    *error = path + ": cannot rename " + tmp + " onto it";
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

// ---- WordVectors ------------------------------------------------------------------------------

std::unique_ptr<WordVectors> WordVectors::Load(const std::string& path, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return nullptr;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string b = ss.str();
  const auto fail = [&](const std::string& what) {
    *error = path + ": " + what;
    return nullptr;
  };
  if (b.size() < sizeof kMagic + 8 || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0) {
    return fail("not a word vector file (magic is not H2RWORDV)");
  }
  uint64_t stored_sum = 0;
  std::memcpy(&stored_sum, b.data() + b.size() - 8, 8);
  if (const uint64_t sum = Fnv1a64(b.data(), b.size() - 8); sum != stored_sum) {
    return fail("checksum mismatch (file damaged or truncated)");
  }
  Reader r(b, b.size() - 8);
  char magic[8];
  uint32_t version = 0, count = 0, dim = 0, source_len = 0, blob_len = 0;
  r.GetBytes(magic, sizeof magic);
  if (!r.Get(&version) || version != kWordVectorsVersion) {
    return fail("version " + std::to_string(version) + "; this build reads " +
                std::to_string(kWordVectorsVersion));
  }
  if (!r.Get(&count) || !r.Get(&dim) || count == 0 || dim == 0 || dim > 4096 ||
      count > 0x7fffffffu) {
    return fail("bad header: " + std::to_string(count) + " words of dimension " +
                std::to_string(dim));
  }
  std::unique_ptr<WordVectors> v(new WordVectors());
  v->count_ = static_cast<int>(count);
  v->dim_ = static_cast<int>(dim);
  if (!r.Get(&source_len) || b.size() - r.Offset() < source_len) return fail("truncated source");
  v->source_.resize(source_len);
  r.GetBytes(v->source_.data(), source_len);
  if (!r.Get(&blob_len)) return fail("truncated word blob length");
  // Sizes of what follows, checked before any allocation.
  const uint64_t rest = uint64_t(count + 1) * 4 + blob_len + uint64_t(count) * 4 +
                        uint64_t(count) * 4 + uint64_t(count) * dim;
  if (b.size() - 8 - r.Offset() != rest) {
    return fail("size mismatch: " + std::to_string(b.size() - 8 - r.Offset()) +
                " bytes after the header, " + std::to_string(rest) + " expected");
  }
  v->offsets_.resize(count + 1);
  r.GetBytes(v->offsets_.data(), v->offsets_.size() * 4);
  v->blob_.resize(blob_len);
  r.GetBytes(v->blob_.data(), blob_len);
  for (uint32_t i = 0; i < count; ++i) {
    if (v->offsets_[i] >= v->offsets_[i + 1] || v->offsets_[i + 1] > blob_len) {
      return fail("word offsets not increasing at word " + std::to_string(i));
    }
  }
  v->sorted_.resize(count);
  r.GetBytes(v->sorted_.data(), v->sorted_.size() * 4);
  for (uint32_t i = 0; i < count; ++i) {
    if (v->sorted_[i] >= count || (i > 0 && !(v->Word(static_cast<int>(v->sorted_[i - 1])) <
                                              v->Word(static_cast<int>(v->sorted_[i]))))) {
      return fail("sorted index out of order at entry " + std::to_string(i));
    }
  }
  v->scales_.resize(count);
  r.GetBytes(v->scales_.data(), v->scales_.size() * 4);
  v->values_.resize(size_t(count) * dim);
  r.GetBytes(v->values_.data(), v->values_.size());
  return v;
}

std::string_view WordVectors::Word(int row) const {
  const size_t i = static_cast<size_t>(row);
  return std::string_view(blob_).substr(offsets_[i], offsets_[i + 1] - offsets_[i]);
}

int WordVectors::Find(std::string_view word) const {
  const auto it = std::lower_bound(
      sorted_.begin(), sorted_.end(), word,
      [&](uint32_t row, std::string_view key) { return Word(static_cast<int>(row)) < key; });
  if (it == sorted_.end() || Word(static_cast<int>(*it)) != word) return -1;
  return static_cast<int>(*it);
}

std::vector<float> WordVectors::Vector(int row) const {
  std::vector<float> out(static_cast<size_t>(dim_));
  const int8_t* q = Quantized(row);
  const float s = scales_[static_cast<size_t>(row)];
  for (int d = 0; d < dim_; ++d) out[static_cast<size_t>(d)] = s * static_cast<float>(q[d]);
  return out;
}

float WordVectors::Cosine(int a, int b) const {
  const int8_t* x = Quantized(a);
  const int8_t* y = Quantized(b);
  int64_t xy = 0, xx = 0, yy = 0;
  for (int d = 0; d < dim_; ++d) {
    xy += int64_t(x[d]) * y[d];
    xx += int64_t(x[d]) * x[d];
    yy += int64_t(y[d]) * y[d];
  }
  if (xx == 0 || yy == 0) return 0.0f;
  return static_cast<float>(double(xy) / std::sqrt(double(xx) * double(yy)));
}

std::string DefaultWordVectorsPath() {
  if (const char* env = std::getenv("H2R_WORD_VECTORS")) {
    const std::string p(env);
    return p == "none" ? std::string() : p;
  }
  return H2R_WORD_VECTORS_PATH;
}

// ---- VocabularyNeighbours -------------------------------------------------------------------

VocabularyNeighbours::VocabularyNeighbours(const WordVectors* vectors, const Vocabulary& vocab,
                                           Options options, const Lexicon* lexicon)
    : vectors_(vectors), options_(options) {
  row_of_id_.assign(static_cast<size_t>(vocab.Size()), -1);
  known_end_ = std::min(options_.known_end, vocab.Size());
  if (vectors_ == nullptr) return;
  const int dim = vectors_->Dim();
  for (int id = 2; id < known_end_; ++id) {
    const int row = vectors_->Find(vocab.Words()[static_cast<size_t>(id)]);
    if (row < 0) continue;
    const int8_t* q = vectors_->Quantized(row);
    double norm2 = 0.0;
    for (int d = 0; d < dim; ++d) norm2 += double(q[d]) * q[d];
    if (norm2 == 0.0) continue;
    const float inv = static_cast<float>(1.0 / std::sqrt(norm2));
    row_of_id_[static_cast<size_t>(id)] = static_cast<int>(ids_.size());
    ids_.push_back(id);
    for (int d = 0; d < dim; ++d) unit_.push_back(static_cast<float>(q[d]) * inv);
  }
  // Synonym groups among the candidates, both ways ("big" <-> "large").
  synonyms_.assign(ids_.size(), {});
  if (lexicon == nullptr) return;
  for (size_t i = 0; i < ids_.size(); ++i) {
    for (const std::string& w : lexicon->Synonyms(vocab.Words()[static_cast<size_t>(ids_[i])])) {
      const int id = vocab.Find(w);
      if (id < 0 || id >= known_end_ || row_of_id_[static_cast<size_t>(id)] < 0) continue;
      const int j = row_of_id_[static_cast<size_t>(id)];
      for (auto [a, b] : {std::pair<size_t, int>{i, j}, {static_cast<size_t>(j), int(i)}}) {
        auto& g = synonyms_[a];
        if (std::find(g.begin(), g.end(), b) == g.end()) g.push_back(b);
      }
    }
  }
}

VocabularyNeighbours::VocabularyNeighbours(const WordVectors* vectors, const Vocabulary& vocab)
    : VocabularyNeighbours(vectors, vocab, Options{}, nullptr) {}

bool VocabularyNeighbours::Unit(std::string_view word, std::vector<float>* u) const {
  if (vectors_ == nullptr || ids_.empty()) return false;
  const int row = vectors_->Find(word);
  if (row < 0) return false;
  const int dim = vectors_->Dim();
  const int8_t* q = vectors_->Quantized(row);
  double norm2 = 0.0;
  for (int d = 0; d < dim; ++d) norm2 += double(q[d]) * q[d];
  if (norm2 == 0.0) return false;
  const float inv = static_cast<float>(1.0 / std::sqrt(norm2));
  u->resize(static_cast<size_t>(dim));
  for (int d = 0; d < dim; ++d) (*u)[static_cast<size_t>(d)] = static_cast<float>(q[d]) * inv;
  return true;
}

bool VocabularyNeighbours::Cosines(std::string_view word, std::vector<float>* out) const {
  out->clear();
  std::vector<float> u;
  if (!Unit(word, &u)) return false;
  // u is (D); unit_ is (Covered(), D); out is (Covered()).
  const size_t dim = u.size();
  out->resize(ids_.size());
  for (size_t i = 0; i < ids_.size(); ++i) {
    const float* w = &unit_[i * dim];
    float s = 0.0f;
    for (size_t d = 0; d < dim; ++d) s += u[d] * w[d];
    (*out)[i] = s;
  }
  return true;
}

VocabularyNeighbours::Match VocabularyNeighbours::Nearest(std::string_view word) const {
  std::vector<float> cos;
  if (!Cosines(word, &cos)) return {};
  int best = -1;
  for (size_t i = 0; i < cos.size(); ++i) {
    if (best < 0 || cos[i] > cos[static_cast<size_t>(best)]) best = static_cast<int>(i);
  }
  if (best < 0 || cos[static_cast<size_t>(best)] < options_.min_similarity) return {};
  // The runner-up among other meanings.
  const std::vector<int>& same = synonyms_[static_cast<size_t>(best)];
  for (size_t i = 0; i < cos.size(); ++i) {
    if (static_cast<int>(i) == best ||
        std::find(same.begin(), same.end(), static_cast<int>(i)) != same.end()) {
      continue;
    }
    if (cos[static_cast<size_t>(best)] - cos[i] < options_.min_margin) return {};
  }
  return {ids_[static_cast<size_t>(best)], cos[static_cast<size_t>(best)]};
}

std::vector<VocabularyNeighbours::Match> VocabularyNeighbours::Best(std::string_view word,
                                                                    int k) const {
  std::vector<float> cos;
  std::vector<Match> out;
  if (!Cosines(word, &cos)) return out;
  for (size_t i = 0; i < cos.size(); ++i) out.push_back({ids_[i], cos[i]});
  const size_t keep = std::min(out.size(), static_cast<size_t>(std::max(k, 0)));
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(keep), out.end(),
                    [](const Match& a, const Match& b) {
                      return a.similarity != b.similarity ? a.similarity > b.similarity
                                                          : a.id < b.id;
                    });
  out.resize(keep);
  return out;
}

float VocabularyNeighbours::Similarity(std::string_view word, int id) const {
  if (id < 0 || id >= static_cast<int>(row_of_id_.size()) ||
      row_of_id_[static_cast<size_t>(id)] < 0) {
    return kNoVector;
  }
  std::vector<float> u;
  if (!Unit(word, &u)) return kNoVector;
  const float* w = &unit_[static_cast<size_t>(row_of_id_[static_cast<size_t>(id)]) * u.size()];
  float s = 0.0f;
  for (size_t d = 0; d < u.size(); ++d) s += u[d] * w[d];
  return s;
}

}  // namespace h2r::model
