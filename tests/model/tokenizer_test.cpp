#include "model/tokenizer.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace h2r::model {
namespace {

using Tokens = std::vector<std::string>;

TEST(Tokenize, LowerCasesSplitsPunctuationAndExpandsContractions) {
  EXPECT_EQ(Tokenize("No, you're holding the BLUE one!"),
            (Tokens{"no", "you", "are", "holding", "the", "blue", "one"}));
  EXPECT_EQ(Tokenize("don't push it; it's the left-hand cup"),
            (Tokens{"do", "not", "push", "it", "it", "is", "the", "left", "hand", "cup"}));
  EXPECT_EQ(Tokenize("I can't, we won't, they'll"),
            (Tokens{"i", "can", "not", "we", "will", "not", "they", "will"}));
  EXPECT_EQ(Tokenize("the robot's gripper"), (Tokens{"the", "robot", "gripper"}));
  EXPECT_EQ(Tokenize("you\xE2\x80\x99re wrong"), (Tokens{"you", "are", "wrong"}));  // U+2019
  EXPECT_EQ(Tokenize("  ...  "), Tokens{});
  EXPECT_EQ(Tokenize("gr\xC3\xB6\xC3\x9F" "er cup"), (Tokens{"gr\xC3\xB6\xC3\x9F" "er", "cup"}));
}

TEST(Utf8, FindsFirstInvalidByte) {
  EXPECT_EQ(FirstInvalidUtf8("plain"), -1);
  EXPECT_EQ(FirstInvalidUtf8("caf\xC3\xA9"), -1);
  EXPECT_EQ(FirstInvalidUtf8("ab\xFF" "cd"), 2);
  EXPECT_EQ(FirstInvalidUtf8("ab\xC0\xAF"), 2);          // overlong '/'
  EXPECT_EQ(FirstInvalidUtf8("x\xED\xA0\x80"), 1);       // surrogate
  EXPECT_EQ(FirstInvalidUtf8("x\xE2\x82"), 1);           // truncated
}

TEST(EditDistance, CountsTranspositionsAndBounds) {
  EXPECT_EQ(EditDistance("blue", "blue", 2), 0);
  EXPECT_EQ(EditDistance("bleu", "blue", 2), 1);  // transposition
  EXPECT_EQ(EditDistance("gren", "green", 2), 1);
  EXPECT_EQ(EditDistance("kitten", "sitting", 5), 3);
  EXPECT_EQ(EditDistance("kitten", "sitting", 1), 2);  // max + 1 once beyond the bound
}

TEST(Vocabulary, BuildsByFrequencyWithSpecials) {
  const Vocabulary v = Vocabulary::Build({"the blue cup", "the red cup", "the cup"});
  EXPECT_EQ(v.Words()[0], "<pad>");
  EXPECT_EQ(v.Words()[1], "<unk>");
  EXPECT_EQ(v.Find("cup"), 2);  // ties by spelling: "cup" < "the", both 3 times
  EXPECT_EQ(v.Find("the"), 3);
  EXPECT_EQ(v.Find("green"), -1);
  EXPECT_EQ(v.Size(), 6);
}

TEST(MapToVocabulary, SpellingCorrectionWithoutLexicon) {
  const Vocabulary v = Vocabulary::Build({"no the blue cup on the left", "grasp the green box"});
  const MappedText m = MapToVocabulary("no, the bleu cupp on the lfet", v, nullptr);
  ASSERT_EQ(m.ids.size(), 7u);
  EXPECT_EQ(m.ids[2], v.Find("blue"));
  EXPECT_EQ(m.ids[3], v.Find("cup"));
  EXPECT_EQ(m.ids[6], v.Find("left"));
  ASSERT_EQ(m.unknown.size(), 3u);
  EXPECT_EQ(m.unknown[0].word, "bleu");
  EXPECT_EQ(m.unknown[0].mapped_to, "blue");
  const MappedText z = MapToVocabulary("zebra", v, nullptr);
  EXPECT_EQ(z.ids[0], Vocabulary::kUnk);
  EXPECT_EQ(z.unknown[0].mapped_to, "<unk>");
}

bool HaveSystemDictionaries() {
  const Lexicon::Paths p;
  return std::filesystem::exists(p.hunspell_dic) &&
         std::filesystem::exists(p.wordnet_dir + "/index.noun");
}

TEST(Lexicon, WordNetSynonymsBaseFormsAndDictionary) {
  if (!HaveSystemDictionaries()) GTEST_SKIP() << "hunspell en_US or wordnet-base not installed";
  const Lexicon lex{Lexicon::Paths{}};
  EXPECT_TRUE(lex.HasDictionary());
  EXPECT_TRUE(lex.HasWordNet());
  EXPECT_TRUE(lex.IsEnglish("gripper"));
  EXPECT_TRUE(lex.IsEnglish("grabbed"));
  EXPECT_FALSE(lex.IsEnglish("qzxvbn"));
  const auto bases = lex.BaseForms("cups");
  EXPECT_NE(std::find(bases.begin(), bases.end(), "cup"), bases.end());
  const auto syn = lex.Synonyms("grab");
  EXPECT_NE(std::find(syn.begin(), syn.end(), "snatch"), syn.end());
  const auto hyper = lex.Hypernyms("tumbler");
  EXPECT_NE(std::find(hyper.begin(), hyper.end(), "glass"), hyper.end());
}

TEST(MapToVocabulary, UsesBaseFormsAndSynonymsFromLexicon) {
  if (!HaveSystemDictionaries()) GTEST_SKIP() << "hunspell en_US or wordnet-base not installed";
  const Lexicon lex{Lexicon::Paths{}};
  const Vocabulary v = Vocabulary::Build({"grasp the blue cup", "put it in the box"});
  // "cups" -> base form "cup"; "grab" -> WordNet synonym "grasp"? (grab's synsets hold "catch",
  // "snatch", "snap"; "grasp" shares the sense "get hold of") -> checked through the mapping.
  const MappedText m = MapToVocabulary("take hold of the cups", v, &lex);
  EXPECT_EQ(m.ids.back(), v.Find("cup"));
  const MappedText c = MapToVocabulary("clutch the container", v, &lex);
  EXPECT_EQ(c.ids[0], v.Find("grasp"));    // clutch ~ grasp (WordNet synset)
  EXPECT_EQ(c.ids[2], Vocabulary::kUnk);   // container: no synonym, no close spelling here
  EXPECT_EQ(c.unknown.size(), 2u);
}

TEST(CheckInput, ClassifiesTexts) {
  const Vocabulary v = Vocabulary::Build({"no the blue cup on the left"});
  const Lexicon empty;
  EXPECT_EQ(CheckInput("no, the blue cup", v, &empty).status, Status::kOk);
  EXPECT_EQ(CheckInput("", v, &empty).status, Status::kEmpty);
  EXPECT_EQ(CheckInput(" \t\n ", v, &empty).status, Status::kEmpty);
  EXPECT_EQ(CheckInput("!!! ??? 123", v, &empty).status, Status::kNoise);
  EXPECT_EQ(CheckInput("sdfghj qwrtzp", v, &empty).status, Status::kNoise);
  const InputCheck bad = CheckInput("the \xFF cup", v, &empty);
  EXPECT_EQ(bad.status, Status::kInvalidUtf8);
  EXPECT_NE(bad.detail.find("offset 4"), std::string::npos);
  EXPECT_EQ(CheckInput("\xD0\xBD\xD0\xB5\xD1\x82, \xD1\x81\xD0\xB8\xD0\xBD\xD1\x8F\xD1\x8F", v,
                       &empty).status,
            Status::kForeignLanguage);  // Russian
  // A megabyte is refused by its size alone.
  const std::string huge(1 << 20, 'a');
  const InputCheck big = CheckInput(huge, v, &empty);
  EXPECT_EQ(big.status, Status::kTooLong);
  EXPECT_NE(big.detail.find("4096"), std::string::npos);
  EXPECT_EQ(CheckInput(std::string(kMaxInputBytes, 'a'), v, &empty).status, Status::kNoise);
}

TEST(CheckInput, ForeignWordsNeedTheDictionary) {
  if (!HaveSystemDictionaries()) GTEST_SKIP() << "hunspell en_US or wordnet-base not installed";
  const Lexicon lex{Lexicon::Paths{}};
  const Vocabulary v = Vocabulary::Build({"no the blue cup on the left"});
  EXPECT_EQ(CheckInput("nein, nimm die blaue Tasse links", v, &lex).status,
            Status::kForeignLanguage);
  EXPECT_EQ(CheckInput("grab the mug from the top please", v, &lex).status, Status::kOk);
}

TEST(MapToVocabulary, RealWordsAreNotBentIntoVocabularyWords) {
  if (!HaveSystemDictionaries()) GTEST_SKIP() << "hunspell en_US or wordnet-base not installed";
  const Lexicon lex{Lexicon::Paths{}};
  const Vocabulary v = Vocabulary::Build({"grasp the blue cup from the top", "hand it over"});
  const MappedText m = MapToVocabulary("blie and stop", v, &lex);
  ASSERT_EQ(m.ids.size(), 3u);
  EXPECT_EQ(m.ids[0], v.Find("blue"));  // not a word: a typo
  EXPECT_NE(m.ids[1], v.Find("hand"));  // a function word stays itself (<unk> here)
  EXPECT_NE(m.ids[2], v.Find("top"));   // a WordNet word is never spelling-corrected
}

TEST(KnownWordsEnd, FindsWhereTheTypoTailStarts) {
  if (!HaveSystemDictionaries()) GTEST_SKIP() << "hunspell en_US or wordnet-base not installed";
  const Lexicon lex{Lexicon::Paths{}};
  std::vector<std::string> words = {"<pad>", "<unk>"};
  for (const char* w : {"the", "cup", "gear", "left", "right", "grab", "push", "blue", "red",
                        "green", "plate", "bin", "stop", "wait", "handle", "top", "side",
                        "small", "large", "dark", "silver", "broken"}) {
    words.push_back(w);
  }
  // Shorter than a window, or all English: no tail.
  EXPECT_EQ(KnownWordsEnd(Vocabulary::FromWords({"<pad>", "<unk>", "cup", "thhe"}), lex), 4);
  EXPECT_EQ(KnownWordsEnd(Vocabulary::FromWords(words), lex), static_cast<int>(words.size()));
  // Then the typos: the tail starts at the first of them.
  const int typos_at = static_cast<int>(words.size());
  for (const char* w : {"thhe", "cupp", "gaer", "lfet", "rgiht", "grabb", "pussh", "bleu", "rde",
                        "gren", "plaet", "binn", "stpo", "wiat", "hnadle", "tpo", "sdie"}) {
    words.push_back(w);
  }
  EXPECT_EQ(KnownWordsEnd(Vocabulary::FromWords(words), lex), typos_at);
  EXPECT_EQ(KnownWordsEnd(Vocabulary::FromWords(words), Lexicon{}), static_cast<int>(words.size()));
}

}  // namespace
}  // namespace h2r::model
