// Text side of the model: input checks, tokenisation, the vocabulary, and unknown-word handling
// (morphology, WordNet synonyms and hypernyms, spelling correction against the vocabulary,
// helped by Debian's hunspell word list, and GloVe word vectors: model/word_vectors.h).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "interfaces/messages.h"

namespace h2r::model {

// Texts longer than this many bytes are refused (kTooLong) before any other work.
inline constexpr size_t kMaxInputBytes = 4096;

// Lower-cases ASCII, splits on whitespace and punctuation (hyphens too), expands English
// contractions ("you're" -> "you are", "don't" -> "do not", "it's" -> "it is"; a possessive
// "'s" is dropped), and keeps non-ASCII letters inside words. U+2019 counts as an apostrophe.
std::vector<std::string> Tokenize(std::string_view text);

// Byte offset of the first invalid UTF-8 sequence (overlong forms, surrogates and code points
// above U+10FFFF are invalid), or -1 when `text` is valid.
int64_t FirstInvalidUtf8(std::string_view text);

class WordVectors;
class VocabularyNeighbours;

// Where the build put the word vector file: $H2R_WORD_VECTORS when set ("" or "none": no
// vectors), else the path CMake compiled in (build/share/h2r/...).
std::string DefaultWordVectorsPath();

// Word-to-index table built from training text. Index 0 is "<pad>", 1 is "<unk>".
class Vocabulary final {
 public:
  static constexpr int kPad = 0;
  static constexpr int kUnk = 1;

  Vocabulary();
  // Every token seen at least `min_count` times in `texts`, most frequent first (ties by
  // spelling), after the two special entries.
  static Vocabulary Build(const std::vector<std::string>& texts, int min_count = 1);
  // From an explicit word list (as stored in a checkpoint); words[0..1] must be the specials.
  static Vocabulary FromWords(std::vector<std::string> words);

  // Index of `word`, or -1.
  int Find(std::string_view word) const;
  int Size() const { return static_cast<int>(words_.size()); }
  const std::vector<std::string>& Words() const { return words_; }

 private:
  std::vector<std::string> words_;
  std::unordered_map<std::string, int> index_;
};

// English word knowledge from system dictionaries. Missing files leave the matching part
// empty (Describe() says what was loaded); no lookup ever fails hard.
class Lexicon final {
 public:
  struct Paths {
    std::string hunspell_dic = "/usr/share/hunspell/en_US.dic";
    std::string wordnet_dir = "/usr/share/wordnet";  // Debian package wordnet-base
    std::string word_vectors = DefaultWordVectorsPath();  // "" for none
  };
  // An empty lexicon: nothing is known.
  Lexicon();
  explicit Lexicon(const Paths& paths);
  Lexicon(const Lexicon&) = delete;
  Lexicon& operator=(const Lexicon&) = delete;
  Lexicon(Lexicon&&) noexcept;
  Lexicon& operator=(Lexicon&&) noexcept;
  ~Lexicon();

  // True when the word (or a regular inflection of it) is in hunspell's list or WordNet.
  bool IsEnglish(std::string_view word) const;
  // WordNet "morphy" base forms of an inflected word (exception lists, then suffix rules),
  // keeping only forms WordNet knows; "cups" -> {"cup"}, "grabbed" -> {"grab"}.
  std::vector<std::string> BaseForms(std::string_view word) const;
  // Members of the word's WordNet synsets, most frequent sense first, single words only.
  std::vector<std::string> Synonyms(std::string_view word) const;
  // Members of the direct hypernym synsets of the word's senses ("tumbler" -> "glass").
  std::vector<std::string> Hypernyms(std::string_view word) const;
  // True when the most frequent noun sense of the word (or of a base form) lies under
  // WordNet's "artifact": a man-made thing ("teapot" -> pot -> vessel -> ... -> artifact).
  bool NamesAnArtifact(std::string_view word) const;
  // True when WordNet has the exact lemma (content words; not "and", "the").
  bool InWordNet(std::string_view word) const;
  bool HasDictionary() const { return !dictionary_.empty(); }
  bool HasWordNet() const;
  // The word vectors, or null when none were loaded (no path, or a file that would not load:
  // Describe() says why).
  const WordVectors* vectors() const { return vectors_.get(); }
  // "hunspell: 49k words; wordnet: 4 parts of speech; word vectors: ..." or what is missing.
  std::string Describe() const;

 private:
  struct Part;  // one part of speech: sorted index lines and the data file
  std::vector<uint64_t> SynsetOffsets(const Part& part, std::string_view lemma) const;
  std::string SynsetLine(const Part& part, uint64_t offset) const;

  std::unordered_set<std::string> dictionary_;
  std::vector<Part> parts_;  // noun, verb, adj, adv (those that loaded)
  std::unordered_map<std::string, std::vector<std::string>> exceptions_;  // inflected -> bases
  std::unique_ptr<WordVectors> vectors_;
  std::string describe_;
};

// How an out-of-vocabulary token was replaced.
struct Replacement {
  // "base form", "spelling", "synonym", "hypernym", "vector" or "unknown"
  std::string via;
  float similarity = 0.0f;  // the vectors' cosine, for "vector" (and ranked WordNet candidates)
};

// Where the vocabulary's typo tail begins. A vocabulary is sorted by training count, and the
// generator's typos ("thhe", "cupp", and real words such as "hot" for "not" or "bear" for
// "gear") are rarer than every word it spells right: the tail starts at the first word of the
// first 20-word window in which at least half the words are neither in hunspell nor WordNet.
// Words before it are known in their own sense (the default model: 185 of 2909); a replacement
// chosen by meaning (base form, synonym, hypernym, vector) should be one of them. Without a
// dictionary, vocab.Size().
int KnownWordsEnd(const Vocabulary& vocab, const Lexicon& lexicon);

// Result of mapping tokens onto the vocabulary.
struct MappedText {
  std::vector<std::string> tokens;   // after Tokenize
  std::vector<int> ids;              // one vocabulary index per token
  std::vector<TokenMapping> unknown; // each out-of-vocabulary token and what it became
  std::vector<Replacement> how;      // parallel to `unknown`
};

// Maps every token to a vocabulary index. An unknown token is replaced, in this order, by a
// base form ("holding" -> "hold"); if it is not an English word, by the closest vocabulary
// word by edit distance (<= 1 for words up to 4 letters, <= 2 beyond: "bleu" -> "blue"); by a
// WordNet synonym ("clutch" -> "grasp"); by a hypernym; else by "<unk>". Real English words
// are spelling-corrected only at distance 1, with 4+ letters, and only when WordNet lacks
// them, so "stop" never becomes "top" nor "and" "hand". Ties go to the
// more frequent (lower index) vocabulary word.
// With `neighbours` (word vectors over this vocabulary) a word with a vector is also replaced by
// its nearest vocabulary word when the cosine reaches the threshold, at the point of the chain
// that neighbours->options().order names (VectorOrder: by default only where everything above
// failed, so every word the chain mapped before maps the same; options().restrict_wordnet also
// keeps the chain's replacements by meaning off the vocabulary's typo tail). A vocabulary word
// is always itself. `lexicon` and `neighbours` may be null (edit distance only).
MappedText MapToVocabulary(std::string_view text, const Vocabulary& vocab, const Lexicon* lexicon,
                           const VocabularyNeighbours* neighbours = nullptr);

// Optimal-string-alignment (Damerau-Levenshtein) distance, or max_distance + 1 once it is
// certain to exceed max_distance.
int EditDistance(std::string_view a, std::string_view b, int max_distance);

// Verdict of the input checks the encoder runs before the network.
struct InputCheck {
  Status status = Status::kOk;  // kOk, kEmpty, kNoise, kTooLong, kInvalidUtf8, kForeignLanguage
  std::string detail;           // what and where, e.g. "invalid UTF-8 at byte offset 17"
};

// Classifies a reminder text, in this order:
//   kTooLong          more than kMaxInputBytes bytes (checked first, constant time);
//   kInvalidUtf8      not valid UTF-8 (one linear scan);
//   kEmpty            nothing but whitespace and control characters;
//   kNoise            no token contains a letter, or most words are neither in the vocabulary
//                     nor English and look like key-mashing (no vowel, a run of 5 consonants
//                     or a letter repeated 3 times);
//   kForeignLanguage  more than 30% of the letters are non-ASCII, or fewer than 60% of the words
//                     are in the vocabulary or English (misspellings of vocabulary words
//                     count half; only with a dictionary loaded);
//   kOk               otherwise.
InputCheck CheckInput(std::string_view text, const Vocabulary& vocab, const Lexicon* lexicon);

}  // namespace h2r::model
