#include "model/tokenizer.h"

#include "model/word_vectors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <cstring>
#include <map>
#include <sstream>

namespace h2r::model {
namespace {

bool IsAsciiLetter(unsigned char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
bool IsAsciiDigit(unsigned char c) { return c >= '0' && c <= '9'; }

// Decodes one UTF-8 code point at text[i]; returns its length, or 0 when invalid.
int DecodeUtf8(std::string_view text, size_t i, uint32_t* cp) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = b(i);
  int len = 0;
  uint32_t min = 0;
  if (c < 0x80) { *cp = c; return 1; }
  if ((c & 0xE0) == 0xC0) { len = 2; *cp = c & 0x1F; min = 0x80; }
  else if ((c & 0xF0) == 0xE0) { len = 3; *cp = c & 0x0F; min = 0x800; }
  else if ((c & 0xF8) == 0xF0) { len = 4; *cp = c & 0x07; min = 0x10000; }
  else return 0;
  if (i + len > text.size()) return 0;
  for (int k = 1; k < len; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    *cp = (*cp << 6) | (b(i + k) & 0x3F);
  }
  if (*cp < min || *cp > 0x10FFFF || (*cp >= 0xD800 && *cp <= 0xDFFF)) return 0;
  return len;
}

// Non-ASCII code points that are punctuation or spacing rather than letters.
bool IsUnicodePunctuation(uint32_t cp) {
  return (cp >= 0x2000 && cp <= 0x206F) || cp == 0x00A0 || cp == 0x00AB || cp == 0x00BB ||
         cp == 0x00BF || cp == 0x00A1 || cp == 0x00B7 || (cp >= 0x3000 && cp <= 0x303F) ||
         (cp >= 0xFF01 && cp <= 0xFF0F) || cp == 0xFEFF;
}

// Splits one raw word carrying apostrophes into tokens with contractions expanded.
void ExpandWord(const std::string& w, std::vector<std::string>* out) {
  static const std::map<std::string, std::vector<std::string>> kWhole = {
      {"can't", {"can", "not"}},     {"cannot", {"can", "not"}},  {"won't", {"will", "not"}},
      {"shan't", {"shall", "not"}},  {"ain't", {"is", "not"}},    {"let's", {"let", "us"}},
      {"it's", {"it", "is"}},        {"that's", {"that", "is"}},  {"there's", {"there", "is"}},
      {"here's", {"here", "is"}},    {"what's", {"what", "is"}},  {"he's", {"he", "is"}},
      {"she's", {"she", "is"}},      {"where's", {"where", "is"}}, {"who's", {"who", "is"}},
      {"how's", {"how", "is"}},      {"y'all", {"you", "all"}}};
  if (auto it = kWhole.find(w); it != kWhole.end()) {
    out->insert(out->end(), it->second.begin(), it->second.end());
    return;
  }
  static const std::pair<const char*, const char*> kSuffix[] = {
      {"n't", "not"}, {"'re", "are"}, {"'ll", "will"}, {"'ve", "have"},
      {"'m", "am"},   {"'d", "would"}, {"'s", ""},     {"s'", ""}};
  for (const auto& [suffix, expansion] : kSuffix) {
    const std::string s(suffix);
    if (w.size() > s.size() && w.compare(w.size() - s.size(), s.size(), s) == 0) {
      std::string stem = w.substr(0, w.size() - s.size());
      if (s == "s'") stem += 's';  // plural possessive: "cups'" -> "cups"
      ExpandWord(stem, out);
      if (*expansion != '\0') out->push_back(expansion);
      return;
    }
  }
  // Stray apostrophes: split on them.
  std::string part;
  for (char c : w) {
    if (c == '\'') {
      if (!part.empty()) out->push_back(part);
      part.clear();
    } else {
      part += c;
    }
  }
  if (!part.empty()) out->push_back(part);
}

bool HasVowel(std::string_view w) {
  return w.find_first_of("aeiouy") != std::string_view::npos;
}

bool LooksLikeKeyMashing(std::string_view w) {
  if (!HasVowel(w)) return true;
  int consonant_run = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    const char c = w[i];
    if (i >= 2 && w[i - 1] == c && w[i - 2] == c) return true;
    if (IsAsciiLetter(static_cast<unsigned char>(c)) && std::string_view("aeiouy").find(c) ==
                                                            std::string_view::npos) {
      if (++consonant_run >= 5) return true;
    } else {
      consonant_run = 0;
    }
  }
  return false;
}

bool HasLetter(std::string_view w) {
  for (unsigned char c : w) {
    if (IsAsciiLetter(c) || c >= 0x80) return true;
  }
  return false;
}

}  // namespace

// ---- Tokenize -----------------------------------------------------------------------------------

std::vector<std::string> Tokenize(std::string_view text) {
  std::vector<std::string> tokens;
  std::string word;
  auto flush = [&] {
    // Trim apostrophes at the ends ('quoted' words), then expand contractions.
    size_t b = 0, e = word.size();
    while (b < e && word[b] == '\'') ++b;
    while (e > b && word[e - 1] == '\'' && !(e - b > 1 && word[e - 2] == 's')) --e;
    if (e > b) ExpandWord(word.substr(b, e - b), &tokens);
    word.clear();
  };
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      if (IsAsciiLetter(c)) {
        word += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
      } else if (IsAsciiDigit(c)) {
        word += static_cast<char>(c);
      } else if (c == '\'' && !word.empty()) {
        word += '\'';
      } else {
        flush();
      }
      ++i;
      continue;
    }
    uint32_t cp = 0;
    const int len = DecodeUtf8(text, i, &cp);
    if (len == 0) {  // invalid byte: a separator
      flush();
      ++i;
      continue;
    }
    if (cp == 0x2019 || cp == 0x2018) {
      if (!word.empty()) word += '\'';
    } else if (IsUnicodePunctuation(cp)) {
      flush();
    } else {
      word.append(text.substr(i, static_cast<size_t>(len)));
    }
    i += static_cast<size_t>(len);
  }
  flush();
  return tokens;
}

int64_t FirstInvalidUtf8(std::string_view text) {
  for (size_t i = 0; i < text.size();) {
    uint32_t cp = 0;
    const int len = DecodeUtf8(text, i, &cp);
    if (len == 0) return static_cast<int64_t>(i);
    i += static_cast<size_t>(len);
  }
  return -1;
}

// ---- Vocabulary -------------------------------------------------------------------------------------

Vocabulary::Vocabulary() : words_{"<pad>", "<unk>"}, index_{{"<pad>", 0}, {"<unk>", 1}} {}

Vocabulary Vocabulary::FromWords(std::vector<std::string> words) {
  Vocabulary v;
  v.words_.clear();
  v.index_.clear();
  if (words.size() < 2 || words[0] != "<pad>" || words[1] != "<unk>") {
    words.insert(words.begin(), {"<pad>", "<unk>"});
  }
  for (auto& w : words) {
    if (v.index_.count(w) != 0) continue;
    v.index_.emplace(w, static_cast<int>(v.words_.size()));
    v.words_.push_back(std::move(w));
  }
  return v;
}

Vocabulary Vocabulary::Build(const std::vector<std::string>& texts, int min_count) {
  std::unordered_map<std::string, int> counts;
  for (const auto& t : texts) {
    for (auto& tok : Tokenize(t)) ++counts[tok];
  }
  std::vector<std::pair<std::string, int>> sorted(counts.begin(), counts.end());
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first < b.first;
  });
  std::vector<std::string> words = {"<pad>", "<unk>"};
  for (auto& [w, n] : sorted) {
    if (n >= min_count && w != "<pad>" && w != "<unk>") words.push_back(w);
  }
  return FromWords(std::move(words));
}

int Vocabulary::Find(std::string_view word) const {
  const auto it = index_.find(std::string(word));
  return it == index_.end() ? -1 : it->second;
}

// ---- Lexicon ------------------------------------------------------------------------------------

struct Lexicon::Part {
  char pos = 'n';
  std::string index;                 // whole index.<pos> file
  std::vector<uint32_t> line_starts; // offsets of non-header lines, sorted by lemma
  int data_fd = -1;                  // data.<pos>, read with pread (thread-safe)
  Part() = default;
  Part(const Part&) = delete;
  Part(Part&& o) noexcept
      : pos(o.pos), index(std::move(o.index)), line_starts(std::move(o.line_starts)),
        data_fd(o.data_fd) {
    o.data_fd = -1;
  }
  ~Part() {
    if (data_fd >= 0) close(data_fd);
  }
  std::string_view Lemma(uint32_t start) const {
    const size_t end = index.find(' ', start);
    return std::string_view(index).substr(start, end - start);
  }
};

namespace {
bool ReadWhole(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return true;
}
}  // namespace

Lexicon::Lexicon() = default;
Lexicon::Lexicon(Lexicon&&) noexcept = default;
Lexicon& Lexicon::operator=(Lexicon&&) noexcept = default;
Lexicon::~Lexicon() = default;

Lexicon::Lexicon(const Paths& paths) {
  // Hunspell word list: first line is a count, then "word/FLAGS".
  std::string dic;
  std::ostringstream desc;
  if (ReadWhole(paths.hunspell_dic, &dic)) {
    std::istringstream in(dic);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::string w = line.substr(0, line.find('/'));
      // Capitalised entries are names ("Tasse", "Nimes"): not evidence of English words.
      if (w.empty() || std::isupper(static_cast<unsigned char>(w[0]))) continue;
      while (!w.empty() && (w.back() == '\r' || w.back() == ' ')) w.pop_back();
      std::transform(w.begin(), w.end(), w.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (!w.empty()) dictionary_.insert(w);
    }
    desc << "hunspell: " << dictionary_.size() << " words";
  } else {
    desc << "hunspell: missing " << paths.hunspell_dic;
  }
  // WordNet: index files in memory, data files read on demand at synset byte offsets.
  const std::pair<char, const char*> kParts[] = {
      {'n', "noun"}, {'v', "verb"}, {'a', "adj"}, {'r', "adv"}};
  int loaded = 0;
  for (const auto& [pos, name] : kParts) {
    Part part;
    part.pos = pos;
    const std::string index_path = paths.wordnet_dir + "/index." + name;
    const std::string data_path = paths.wordnet_dir + "/data." + name;
    if (!ReadWhole(index_path, &part.index)) continue;
    part.data_fd = open(data_path.c_str(), O_RDONLY | O_CLOEXEC);
    if (part.data_fd < 0) continue;
    for (size_t p = 0; p < part.index.size();) {
      const size_t end = part.index.find('\n', p);
      if (part.index[p] != ' ') part.line_starts.push_back(static_cast<uint32_t>(p));
      p = end == std::string::npos ? part.index.size() : end + 1;
    }
    std::sort(part.line_starts.begin(), part.line_starts.end(),
              [&](uint32_t a, uint32_t b) { return part.Lemma(a) < part.Lemma(b); });
    parts_.push_back(std::move(part));
    ++loaded;
    std::string exc;
    if (ReadWhole(paths.wordnet_dir + "/" + name + ".exc", &exc)) {
      std::istringstream in(exc);
      std::string line;
      while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string inflected, base;
        ls >> inflected;
        while (ls >> base) exceptions_[inflected].push_back(base);
      }
    }
  }
  desc << "; wordnet: " << loaded << " of 4 parts of speech";
  if (loaded < 4) desc << " (missing under " << paths.wordnet_dir << ")";
  // Word vectors (model/word_vectors.h), made at build time.
  if (paths.word_vectors.empty()) {
    desc << "; word vectors: none";
  } else {
    std::string error;
    vectors_ = WordVectors::Load(paths.word_vectors, &error);
    if (vectors_ != nullptr) {
      desc << "; word vectors: " << vectors_->Size() << " words x " << vectors_->Dim();
    } else {
      desc << "; word vectors: " << error;
    }
  }
  describe_ = desc.str();
}

bool Lexicon::HasWordNet() const { return !parts_.empty(); }
std::string Lexicon::Describe() const { return describe_.empty() ? "empty lexicon" : describe_; }

std::vector<uint64_t> Lexicon::SynsetOffsets(const Part& part, std::string_view lemma) const {
  const auto it = std::lower_bound(
      part.line_starts.begin(), part.line_starts.end(), lemma,
      [&](uint32_t start, std::string_view key) { return part.Lemma(start) < key; });
  if (it == part.line_starts.end() || part.Lemma(*it) != lemma) return {};
  // lemma pos synset_cnt p_cnt [ptr_symbol...] sense_cnt tagsense_cnt synset_offset...
  const size_t end = part.index.find('\n', *it);
  std::istringstream in(part.index.substr(*it, end - *it));
  std::string tok;
  int synset_cnt = 0, p_cnt = 0;
  in >> tok >> tok >> synset_cnt >> p_cnt;
  for (int i = 0; i < p_cnt; ++i) in >> tok;
  in >> tok >> tok;
  std::vector<uint64_t> offsets;
  uint64_t off = 0;
  for (int i = 0; i < synset_cnt && (in >> off); ++i) offsets.push_back(off);
  return offsets;
}

std::string Lexicon::SynsetLine(const Part& part, uint64_t offset) const {
  std::string line;
  char buf[1024];
  for (uint64_t at = offset;;) {
    const ssize_t n = pread(part.data_fd, buf, sizeof buf, static_cast<off_t>(at));
    if (n <= 0) break;
    const char* nl = static_cast<const char*>(std::memchr(buf, '\n', static_cast<size_t>(n)));
    line.append(buf, nl ? static_cast<size_t>(nl - buf) : static_cast<size_t>(n));
    if (nl || line.size() > 65536) break;
    at += static_cast<uint64_t>(n);
  }
  return line;
}

namespace {
// Words of a data line: offset lex_filenum ss_type w_cnt(hex) word lex_id ... p_cnt ptrs...
struct SynsetRecord {
  std::vector<std::string> words;
  std::vector<std::pair<char, uint64_t>> hypernyms;  // (pos, offset)
};
SynsetRecord ParseSynset(const std::string& line) {
  SynsetRecord r;
  std::istringstream in(line);
  std::string tok, hex;
  in >> tok >> tok >> tok >> hex;
  const int w_cnt = static_cast<int>(std::strtol(hex.c_str(), nullptr, 16));
  for (int i = 0; i < w_cnt; ++i) {
    std::string w, lex_id;
    in >> w >> lex_id;
    w = w.substr(0, w.find('('));  // adjective markers "(a)", "(p)"
    std::transform(w.begin(), w.end(), w.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    r.words.push_back(w);
  }
  int p_cnt = 0;
  in >> p_cnt;
  for (int i = 0; i < p_cnt; ++i) {
    std::string sym, pos, st;
    uint64_t off = 0;
    in >> sym >> off >> pos >> st;
    if (sym == "@" || sym == "@i") r.hypernyms.emplace_back(pos.empty() ? 'n' : pos[0], off);
  }
  return r;
}
}  // namespace

std::vector<std::string> Lexicon::BaseForms(std::string_view word) const {
  std::vector<std::string> out;
  auto add = [&](const std::string& w) {
    if (w.empty() || w == word || std::find(out.begin(), out.end(), w) != out.end()) return;
    for (const Part& p : parts_) {
      if (!SynsetOffsets(p, w).empty()) {
        out.push_back(w);
        return;
      }
    }
  };
  const std::string w(word);
  if (auto it = exceptions_.find(w); it != exceptions_.end()) {
    for (const auto& b : it->second) add(b);
  }
  // WordNet morphy detachment rules (noun, verb, adjective).
  static const std::pair<const char*, const char*> kRules[] = {
      {"ses", "s"}, {"xes", "x"}, {"zes", "z"}, {"ches", "ch"}, {"shes", "sh"}, {"men", "man"},
      {"ies", "y"}, {"es", "e"},  {"es", ""},   {"ed", "e"},    {"ed", ""},     {"ing", "e"},
      {"ing", ""},  {"er", ""},   {"est", ""},  {"er", "e"},    {"est", "e"},   {"s", ""}};
  for (const auto& [suffix, repl] : kRules) {
    const std::string s(suffix);
    if (w.size() > s.size() + 1 && w.compare(w.size() - s.size(), s.size(), s) == 0) {
      const std::string base = w.substr(0, w.size() - s.size()) + repl;
      add(base);
      // Doubled final consonant: "grabbed" -> "grabb" -> "grab".
      if (base.size() > 2 && base[base.size() - 1] == base[base.size() - 2]) {
        add(base.substr(0, base.size() - 1));
      }
    }
  }
  return out;
}

std::vector<std::string> Lexicon::Synonyms(std::string_view word) const {
  std::vector<std::string> out;
  for (const Part& p : parts_) {
    for (uint64_t off : SynsetOffsets(p, word)) {
      for (auto& w : ParseSynset(SynsetLine(p, off)).words) {
        if (w != word && w.find('_') == std::string::npos && w.find('-') == std::string::npos &&
            std::find(out.begin(), out.end(), w) == out.end()) {
          out.push_back(w);
        }
      }
    }
  }
  return out;
}

std::vector<std::string> Lexicon::Hypernyms(std::string_view word) const {
  std::vector<std::string> out;
  for (const Part& p : parts_) {
    for (uint64_t off : SynsetOffsets(p, word)) {
      for (const auto& [pos, hoff] : ParseSynset(SynsetLine(p, off)).hypernyms) {
        const char want = pos == 's' ? 'a' : pos;
        for (const Part& hp : parts_) {
          if (hp.pos != want) continue;
          for (auto& w : ParseSynset(SynsetLine(hp, hoff)).words) {
            if (w.find('_') == std::string::npos &&
                std::find(out.begin(), out.end(), w) == out.end()) {
              out.push_back(w);
            }
          }
        }
      }
    }
  }
  return out;
}

bool Lexicon::NamesAnArtifact(std::string_view word) const {
  const Part* nouns = nullptr;
  for (const Part& p : parts_) {
    if (p.pos == 'n') nouns = &p;
  }
  if (nouns == nullptr) return false;
  // The most frequent noun sense of the word or of its first base form ("teapots" -> teapot),
  // then up its hypernym synsets, breadth first.
  std::vector<std::string> forms = {std::string(word)};
  for (auto& b : BaseForms(word)) forms.push_back(std::move(b));
  std::vector<uint64_t> level;
  for (const std::string& f : forms) {
    const auto senses = SynsetOffsets(*nouns, f);
    if (!senses.empty()) {
      level.push_back(senses.front());
      break;
    }
  }
  std::unordered_set<uint64_t> seen(level.begin(), level.end());
  for (int depth = 0; depth < 16 && !level.empty(); ++depth) {
    std::vector<uint64_t> next;
    for (uint64_t off : level) {
      const SynsetRecord r = ParseSynset(SynsetLine(*nouns, off));
      for (const std::string& w : r.words) {
        if (w == "artifact" || w == "artefact") return true;
      }
      for (const auto& [pos, hoff] : r.hypernyms) {
        if (pos == 'n' && seen.insert(hoff).second) next.push_back(hoff);
      }
    }
    level = std::move(next);
  }
  return false;
}

bool Lexicon::InWordNet(std::string_view word) const {
  for (const Part& p : parts_) {
    if (!SynsetOffsets(p, word).empty()) return true;
  }
  return false;
}

bool Lexicon::IsEnglish(std::string_view word) const {
  if (word.empty()) return false;
  const std::string w(word);
  if (dictionary_.count(w) != 0) return true;
  for (const Part& p : parts_) {
    if (!SynsetOffsets(p, w).empty()) return true;
  }
  // Regular inflections hunspell stores only as affix flags.
  static const std::pair<const char*, const char*> kStrip[] = {
      {"ies", "y"}, {"es", ""}, {"s", ""}, {"ed", ""}, {"ed", "e"}, {"ing", ""}, {"ing", "e"},
      {"ly", ""}, {"er", ""}, {"est", ""}};
  for (const auto& [suffix, repl] : kStrip) {
    const std::string s(suffix);
    if (w.size() > s.size() + 2 && w.compare(w.size() - s.size(), s.size(), s) == 0) {
      const std::string base = w.substr(0, w.size() - s.size()) + repl;
      if (dictionary_.count(base) != 0) return true;
      if (base.size() > 2 && base.back() == base[base.size() - 2] &&
          dictionary_.count(base.substr(0, base.size() - 1)) != 0) {
        return true;
      }
    }
  }
  return false;
}

// ---- Mapping onto the vocabulary ---------------------------------------------------------

int EditDistance(std::string_view a, std::string_view b, int max_distance) {
  const int n = static_cast<int>(a.size()), m = static_cast<int>(b.size());
  if (std::abs(n - m) > max_distance) return max_distance + 1;
  std::vector<int> prev2(m + 1), prev(m + 1), cur(m + 1);
  for (int j = 0; j <= m; ++j) prev[j] = j;
  for (int i = 1; i <= n; ++i) {
    cur[0] = i;
    int row_min = cur[0];
    for (int j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        cur[j] = std::min(cur[j], prev2[j - 2] + 1);
      }
      row_min = std::min(row_min, cur[j]);
    }
    if (row_min > max_distance) return max_distance + 1;
    prev2.swap(prev);
    prev.swap(cur);
  }
  return std::min(prev[m], max_distance + 1);
}

namespace {
int ClosestBySpelling(const std::string& word, const Vocabulary& vocab, int max_distance) {
  int best = -1, best_d = max_distance + 1;
  for (int i = 2; i < vocab.Size(); ++i) {
    const std::string& v = vocab.Words()[static_cast<size_t>(i)];
    if (v.size() < 2) continue;
    // Only a strictly closer word can win, so the bound shrinks as we go.
    const int d = EditDistance(word, v, best_d - 1);
    if (d <= best_d - 1) {
      best_d = d;
      best = i;
      if (d == 0) break;
    }
  }
  return best_d <= max_distance ? best : -1;
}

// The first of `words` in the vocabulary below index `end`.
int FirstInVocabulary(const std::vector<std::string>& words, const Vocabulary& vocab, int end) {
  for (const auto& w : words) {
    if (const int id = vocab.Find(w); id >= 2 && id < end) return id;
  }
  return -1;
}
}  // namespace

int KnownWordsEnd(const Vocabulary& vocab, const Lexicon& lexicon) {
  if (!lexicon.HasDictionary() && !lexicon.HasWordNet()) return vocab.Size();
  constexpr int kWindow = 20;
  const auto english = [&](int id) {
    return lexicon.IsEnglish(vocab.Words()[static_cast<size_t>(id)]);
  };
  // not_english over the window [i, i + kWindow), slid one word at a time.
  const int n = vocab.Size();
  if (n - 2 < kWindow) return n;
  int not_english = 0;
  for (int j = 2; j < 2 + kWindow; ++j) not_english += english(j) ? 0 : 1;
  for (int i = 2;; ++i) {
    if (2 * not_english >= kWindow) {
      while (english(i)) ++i;  // the window's first typo starts the tail
      return i;
    }
    if (i + kWindow >= n) return n;
    not_english += (english(i + kWindow) ? 0 : 1) - (english(i) ? 0 : 1);
  }
}

MappedText MapToVocabulary(std::string_view text, const Vocabulary& vocab, const Lexicon* lexicon,
                           const VocabularyNeighbours* neighbours) {
  MappedText out;
  out.tokens = Tokenize(text);
  const VectorOrder order =
      neighbours != nullptr ? neighbours->options().order : VectorOrder::kLast;
  // Where WordNet's replacements may come from (VocabularyNeighbours::Options::restrict_wordnet).
  const int known = neighbours != nullptr && neighbours->options().restrict_wordnet
                        ? neighbours->KnownEnd()
                        : vocab.Size();
  for (const std::string& tok : out.tokens) {
    int id = vocab.Find(tok);
    if (id >= 0) {
      out.ids.push_back(id);
      continue;
    }
    Replacement how;
    const auto found = [&](int candidate, const char* via, float similarity = 0.0f) {
      if (id >= 0 || candidate < 0) return;
      id = candidate;
      how = {via, similarity};
    };
    const auto nearest = [&] {
      if (neighbours == nullptr || id >= 0) return;
      const VocabularyNeighbours::Match m = neighbours->Nearest(tok);
      found(m.id, "vector", m.similarity);
    };
    const bool ascii_word = std::all_of(tok.begin(), tok.end(), [](unsigned char c) {
      return c < 0x80;
    });
    const bool english = lexicon != nullptr && lexicon->IsEnglish(tok);
    const int max_d = tok.size() <= 4 ? 1 : 2;
    // 1. Base forms (plural, past tense, ...).
    if (lexicon != nullptr) {
      found(FirstInVocabulary(lexicon->BaseForms(tok), vocab, known), "base form");
    }
    // 2. Misspellings first for non-words; synonyms first for real English words.
    if (id < 0 && !english && ascii_word) found(ClosestBySpelling(tok, vocab, max_d), "spelling");
    if (order == VectorOrder::kBeforeWordNet) nearest();
    if (id < 0 && lexicon != nullptr && order == VectorOrder::kRankWordNet) {
      // WordNet's candidates in the vocabulary, the most similar by the vectors first.
      std::vector<std::string> words = lexicon->Synonyms(tok);
      for (const auto& base : lexicon->BaseForms(tok)) {
        for (auto& w : lexicon->Synonyms(base)) words.push_back(std::move(w));
      }
      for (auto& w : lexicon->Hypernyms(tok)) words.push_back(std::move(w));
      int best = -1;
      float best_s = VocabularyNeighbours::kNoVector;
      for (const std::string& w : words) {
        const int c = vocab.Find(w);
        if (c < 2 || c >= neighbours->KnownEnd()) continue;
        const float sim = neighbours->Similarity(tok, c);
        if (best < 0 || sim > best_s) {
          best = c;
          best_s = sim;
        }
      }
      found(best, "synonym", std::max(best_s, 0.0f));
      nearest();
    }
    if (id < 0 && lexicon != nullptr) {
      found(FirstInVocabulary(lexicon->Synonyms(tok), vocab, known), "synonym");
      for (const auto& base : lexicon->BaseForms(tok)) {
        found(FirstInVocabulary(lexicon->Synonyms(base), vocab, known), "synonym");
      }
    }
    if (id < 0 && english && ascii_word && tok.size() >= 4 && !lexicon->InWordNet(tok)) {
      found(ClosestBySpelling(tok, vocab, 1), "spelling");
    }
    if (id < 0 && lexicon != nullptr) {
      found(FirstInVocabulary(lexicon->Hypernyms(tok), vocab, known), "hypernym");
    }
    nearest();
    found(Vocabulary::kUnk, "unknown");
    out.ids.push_back(id);
    out.unknown.push_back({tok, vocab.Words()[static_cast<size_t>(id)]});
    out.how.push_back(how);
  }
  return out;
}

// ---- Input checks ------------------------------------------------------------------------

InputCheck CheckInput(std::string_view text, const Vocabulary& vocab, const Lexicon* lexicon) {
  if (text.size() > kMaxInputBytes) {
    return {Status::kTooLong, "text is " + std::to_string(text.size()) + " bytes; the limit is " +
                                  std::to_string(kMaxInputBytes)};
  }
  if (const int64_t bad = FirstInvalidUtf8(text); bad >= 0) {
    return {Status::kInvalidUtf8, "invalid UTF-8 at byte offset " + std::to_string(bad)};
  }
  // Letters: ASCII vs other non-punctuation code points.
  int ascii_letters = 0, other_letters = 0;
  bool visible = false;
  for (size_t i = 0; i < text.size();) {
    uint32_t cp = 0;
    const int len = DecodeUtf8(text, i, &cp);
    i += static_cast<size_t>(len);
    if (cp > 0x20 && cp != 0x7F && cp != 0xA0 && cp != 0xFEFF && !(cp >= 0x2000 && cp <= 0x200F)) {
      visible = true;
    }
    if (cp < 0x80) {
      ascii_letters += IsAsciiLetter(static_cast<unsigned char>(cp)) ? 1 : 0;
    } else if (!IsUnicodePunctuation(cp) && !(cp >= 0x1F000 && cp <= 0x1FAFF) &&
               !(cp >= 0x2190 && cp <= 0x2BFF)) {  // emoji and symbols are not letters
      ++other_letters;
    }
  }
  if (!visible) return {Status::kEmpty, "the text holds no visible characters"};
  const std::vector<std::string> tokens = Tokenize(text);
  std::vector<std::string> words;
  for (const auto& t : tokens) {
    if (HasLetter(t)) words.push_back(t);
  }
  if (words.empty() || ascii_letters + other_letters == 0) {
    return {Status::kNoise, "no words: only punctuation, digits or symbols"};
  }
  const double foreign_letters = double(other_letters) / double(ascii_letters + other_letters);
  if (foreign_letters > 0.3) {
    return {Status::kForeignLanguage,
            std::to_string(int(foreign_letters * 100 + 0.5)) + "% of the letters are non-ASCII"};
  }
  // A word in the vocabulary or English scores 1, a likely misspelling of a vocabulary word
  // scores 1/2; below 60% of the words the text is not (usable) English.
  int known = 0, misspelt = 0, mashed = 0;
  std::string first_unknown;
  for (const auto& w : words) {
    if (vocab.Find(w) >= 2 || (lexicon != nullptr && lexicon->IsEnglish(w))) {
      ++known;
      continue;
    }
    if (first_unknown.empty()) first_unknown = w;
    if (LooksLikeKeyMashing(w)) {
      ++mashed;
    } else if (const int near = ClosestBySpelling(w, vocab, w.size() <= 4 ? 1 : 2);
               near >= 0 && (lexicon == nullptr || !lexicon->HasDictionary() ||
                             lexicon->IsEnglish(vocab.Words()[static_cast<size_t>(near)]))) {
      // Near a vocabulary word that is English itself: the vocabulary also holds the typos
      // of its training text, and being near a typo says nothing about the language.
      ++misspelt;
    }
  }
  const int unknown = static_cast<int>(words.size()) - known;
  if (2.0 * known + misspelt < 1.2 * static_cast<double>(words.size())) {
    if (2 * mashed >= unknown) {
      return {Status::kNoise, std::to_string(unknown) + " of " + std::to_string(words.size()) +
                                  " words look like random keys (e.g. \"" + first_unknown + "\")"};
    }
    if (lexicon != nullptr && lexicon->HasDictionary()) {
      return {Status::kForeignLanguage,
              std::to_string(unknown) + " of " + std::to_string(words.size()) +
                  " words are not English (e.g. \"" + first_unknown + "\")"};
    }
  }
  return {Status::kOk, ""};
}

}  // namespace h2r::model
