// Tests of the trust analysis: Mann-Whitney against SciPy's golden vectors, CSV reading and its
// refusals (with line numbers), the Table I analysis, eq. 2, the Fig. 4 PNG and the CLI body.
#include "analysis/trust_stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "tests/support/process.h"

namespace h2r::trust {
namespace {

// ---------- Mann-Whitney U vs scipy.stats.mannwhitneyu ----------

TEST(MannWhitneyTest, MatchesScipyGoldenVectors) {
  const std::string path =
      std::string(H2R_SOURCE_DIR) + "/tests/analysis/mannwhitney_golden.json";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  const nlohmann::json golden = nlohmann::json::parse(in);
  ASSERT_GE(golden["vectors"].size(), 25u);
  int exact = 0, asymptotic = 0;
  for (const auto& v : golden["vectors"]) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const auto x = v["x"].get<std::vector<double>>();
    const auto y = v["y"].get<std::vector<double>>();
    const auto r = MannWhitneyU(x, y);
    ASSERT_TRUE(r.ok()) << r.error();
    const double want_u = v["U"].get<double>(), want_p = v["p"].get<double>();
    EXPECT_NEAR(r.value().u, want_u, 1e-9 * std::max(1.0, std::abs(want_u)));
    EXPECT_NEAR(r.value().p, want_p, 1e-9 * want_p) << "p " << r.value().p << " vs " << want_p;
    EXPECT_EQ(Name(r.value().method), v["method"].get<std::string>());
    (r.value().method == MwuMethod::kExact ? exact : asymptotic)++;
  }
  // The vectors cover both computations.
  EXPECT_GE(exact, 8);
  EXPECT_GE(asymptotic, 8);
}

// The whole Table I of a small study, against numpy / scipy (make_golden.py's "analysis").
TEST(AnalyzeTest, MatchesScipyOnAGoldenStudy) {
  const std::string path =
      std::string(H2R_SOURCE_DIR) + "/tests/analysis/mannwhitney_golden.json";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  const nlohmann::json golden = nlohmann::json::parse(in)["analysis"];
  std::vector<TrustRow> rows;
  for (const auto& r : golden["rows"]) {
    rows.push_back(
        {r[0].get<std::string>(), r[1].get<std::string>(), r[2].get<int>(),
         r[3].get<std::string>() == "before" ? ReportPhase::kBefore : ReportPhase::kAfter,
         r[4].get<int>()});
  }
  const nlohmann::json got = ToJson(Analyze(rows));
  const nlohmann::json& want = golden["expected"];
  EXPECT_EQ(got["restoration_basis"], want["restoration_basis"]);
  EXPECT_NEAR(got["restoration_ratio"].get<double>(), want["restoration_ratio"].get<double>(),
              1e-12);
  auto near_all = [](const nlohmann::json& g, const nlohmann::json& w) {
    ASSERT_EQ(g.size(), w.size());
    for (size_t i = 0; i < w.size(); ++i) {
      for (const auto& [key, value] : w[i].items()) {
        SCOPED_TRACE(std::to_string(i) + "." + key);
        if (value.is_number()) {
          const double want_v = value.get<double>();
          const double tol = key == "p" ? 1e-9 * want_v : 1e-12 * std::max(1.0, std::abs(want_v));
          EXPECT_NEAR(g[i][key].get<double>(), want_v, tol);
        } else {
          EXPECT_EQ(g[i][key], value);
        }
      }
    }
  };
  near_all(got["cases"], want["cases"]);
  near_all(got["between"], want["between"]);
}

TEST(MannWhitneyTest, SwappingSamplesMirrorsU) {
  const std::vector<double> x = {1, 2, 2, 4, 5, 5, 5}, y = {3, 3, 4, 1, 2, 5, 4, 4, 4, 1};
  const auto a = MannWhitneyU(x, y), b = MannWhitneyU(y, x);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_DOUBLE_EQ(a.value().u + b.value().u, 70.0);
  EXPECT_DOUBLE_EQ(a.value().p, b.value().p);
}

TEST(MannWhitneyTest, AllEqualGivesPOne) {
  const auto r = MannWhitneyU({2, 2, 2, 2}, {2, 2});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value().p, 1.0);
  EXPECT_EQ(r.value().u, 4.0);
  EXPECT_EQ(r.value().method, MwuMethod::kAsymptotic);
}

TEST(MannWhitneyTest, RefusesEmptyOrNonFinite) {
  EXPECT_FALSE(MannWhitneyU({}, {1, 2}).ok());
  EXPECT_FALSE(MannWhitneyU({1}, {}).ok());
  EXPECT_FALSE(MannWhitneyU({1, std::numeric_limits<double>::quiet_NaN()}, {2}).ok());
  EXPECT_FALSE(MannWhitneyU({1, 2}, {std::numeric_limits<double>::infinity()}).ok());
}

TEST(MannWhitneyTest, ExactLargeUnequalSizes) {
  // 3 vs 5000 without ties: exact (one sample <= 8); the probabilities must sum to one, so the
  // p of the centre is 1 and of the extreme 2 / C(5003, 3).
  std::vector<double> y;
  for (int i = 0; i < 5000; ++i) y.push_back(i + 0.5);
  const auto low = MannWhitneyU({-3, -2, -1}, y);
  ASSERT_TRUE(low.ok());
  EXPECT_EQ(low.value().method, MwuMethod::kExact);
  EXPECT_EQ(low.value().u, 0.0);
  const double c = 5003.0 * 5002.0 * 5001.0 / 6.0;
  EXPECT_NEAR(low.value().p, 2.0 / c, 1e-12 * 2.0 / c);
}

// ---------- levels ----------

TEST(LevelTest, ParsesNumbersAndNames) {
  EXPECT_EQ(ParseLevel("1"), 1);
  EXPECT_EQ(ParseLevel(" 5 "), 5);
  EXPECT_EQ(ParseLevel("Completely Distrust"), 1);
  EXPECT_EQ(ParseLevel("completely_trust"), 5);
  EXPECT_EQ(ParseLevel("DISTRUST"), 2);
  EXPECT_EQ(ParseLevel("neutral"), 3);
  EXPECT_EQ(ParseLevel("trust"), 4);
  EXPECT_EQ(ParseLevel("completely  trust"), 5);
  EXPECT_FALSE(ParseLevel("7"));
  EXPECT_FALSE(ParseLevel("0"));
  EXPECT_FALSE(ParseLevel("4.5"));
  EXPECT_FALSE(ParseLevel("trusty"));
  EXPECT_FALSE(ParseLevel(""));
  for (int l = 1; l <= 5; ++l) EXPECT_EQ(ParseLevel(LevelName(l)), l);
}

// ---------- CSV ----------

TEST(TrustCsvTest, ReadsColumnsInAnyOrderWithExtrasNamesQuotesAndCrlf) {
  const std::string csv =
      "Level,phase,episode,case,scenario,participant\r\n"
      "1,before,ep1,1,kitchen,p01\r\n"
      "\r\n"
      "Trust,AFTER,ep1,1,kitchen,p01\r\n"
      "completely_distrust,before,ep2,3,factory,\"p,02\"\r\n"
      "\"completely trust\",after,ep2,3,factory,\"say \"\"hi\"\"\"\r\n";
  const auto r = ParseTrustCsv(csv, "mem.csv");
  ASSERT_TRUE(r.ok()) << r.error();
  const auto& rows = r.value();
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0], (TrustRow{"p01", "kitchen", 1, ReportPhase::kBefore, 1}));
  EXPECT_EQ(rows[1], (TrustRow{"p01", "kitchen", 1, ReportPhase::kAfter, 4}));
  EXPECT_EQ(rows[2], (TrustRow{"p,02", "factory", 3, ReportPhase::kBefore, 1}));
  EXPECT_EQ(rows[3], (TrustRow{"say \"hi\"", "factory", 3, ReportPhase::kAfter, 5}));
}

TEST(TrustCsvTest, WriteThenReadRoundTrips) {
  const std::vector<TrustRow> rows = {{"p 1", "kitchen", 0, ReportPhase::kBefore, 4},
                                      {"a,b", "factory", 4, ReportPhase::kAfter, 2},
                                      {"q\"uote", "kitchen", 2, ReportPhase::kAfter, 5}};
  std::ostringstream out;
  WriteTrustCsv(rows, out);
  const auto back = ParseTrustCsv(out.str(), "round.csv");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back.value(), rows);
}

struct BadCsv {
  const char* what;
  const char* text;
  const char* expect;  // substring of the message, with the line number
};

class BadCsvTest : public ::testing::TestWithParam<BadCsv> {};

TEST_P(BadCsvTest, RefusedWithFileAndLine) {
  const BadCsv& c = GetParam();
  const auto r = ParseTrustCsv(c.text, "bad.csv");
  ASSERT_FALSE(r.ok()) << c.what;
  EXPECT_NE(r.error().find(c.expect), std::string::npos) << c.what << ": " << r.error();
}

constexpr const char* kHeader = "participant,scenario,case,phase,level\n";

INSTANTIATE_TEST_SUITE_P(
    Kinds, BadCsvTest,
    ::testing::Values(
        BadCsv{"empty file", "", "bad.csv:1: empty file"},
        BadCsv{"only blank lines", "\n\n", "bad.csv:1: empty file"},
        BadCsv{"missing column", "participant,scenario,case,phase\np1,kitchen,1,before\n",
               "bad.csv:1: missing column 'level'"},
        BadCsv{"duplicate column", "participant,scenario,case,phase,level,Level\n",
               "bad.csv:1: column 'level' appears twice"},
        BadCsv{
            "level 7",
            "participant,scenario,case,phase,level\np1,kitchen,1,before,2\np1,kitchen,1,after,7\n",
            "bad.csv:3: level '7'"},
        BadCsv{"unknown level name",
               "participant,scenario,case,phase,level\np1,kitchen,1,before,meh\n",
               "bad.csv:2: level 'meh'"},
        BadCsv{"unknown phase", "participant,scenario,case,phase,level\np1,kitchen,1,during,2\n",
               "bad.csv:2: phase 'during'"},
        BadCsv{"non-numeric case",
               "participant,scenario,case,phase,level\np1,kitchen,one,before,2\n",
               "bad.csv:2: case 'one'"},
        BadCsv{"negative case", "participant,scenario,case,phase,level\np1,kitchen,-1,before,2\n",
               "bad.csv:2: case '-1'"},
        BadCsv{
            "too few fields",
            "participant,scenario,case,phase,level\np1,kitchen,1,before,2\n\np1,kitchen,1,after\n",
            "bad.csv:4: 4 fields, the header has 5"},
        BadCsv{"too many fields",
               "participant,scenario,case,phase,level\np1,kitchen,1,before,2,extra\n",
               "bad.csv:2: 6 fields, the header has 5"},
        BadCsv{"empty participant", "participant,scenario,case,phase,level\n,kitchen,1,before,2\n",
               "bad.csv:2: empty participant"},
        BadCsv{"header only", "participant,scenario,case,phase,level\n",
               "bad.csv:1: no trust reports"},
        BadCsv{"unterminated quote",
               "participant,scenario,case,phase,level\np1,kitchen,1,before,2\n\"p2,kitchen,1\n",
               "bad.csv:3: unterminated quoted field"},
        BadCsv{"stray quote", "participant,scenario,case,phase,level\np\"1,kitchen,1,before,2\n",
               "bad.csv:2: a quote inside an unquoted field"}));

TEST(TrustCsvTest, HeaderConstantIsWhatWriterWrites) {
  std::ostringstream out;
  WriteTrustCsv({}, out);
  EXPECT_EQ(out.str(), kHeader);
}

TEST(TrustCsvTest, UnreadableFileNamed) {
  const auto r = ReadTrustCsv("/nonexistent/dir/reports.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/dir/reports.csv"), std::string::npos);
}

// ---------- analysis ----------

std::vector<TrustRow> Rows(const std::string& scenario, int c, ReportPhase ph,
                           const std::vector<int>& levels, const std::string& prefix = "p") {
  std::vector<TrustRow> rows;
  for (size_t i = 0; i < levels.size(); ++i) {
    rows.push_back({prefix + std::to_string(i), scenario, c, ph, levels[i]});
  }
  return rows;
}

void Append(std::vector<TrustRow>& a, const std::vector<TrustRow>& b) {
  a.insert(a.end(), b.begin(), b.end());
}

TEST(AnalyzeTest, TablesFromHandComputedData) {
  std::vector<TrustRow> rows;
  Append(rows, Rows("kitchen", 1, ReportPhase::kBefore, {1, 1, 2, 1}));
  Append(rows, Rows("kitchen", 1, ReportPhase::kAfter, {4, 4, 5, 3}));
  Append(rows, Rows("kitchen", 2, ReportPhase::kBefore, {1, 2, 2}));
  Append(rows, Rows("kitchen", 2, ReportPhase::kAfter, {4, 5, 4}));
  Append(rows, Rows("factory", 3, ReportPhase::kBefore, {2, 2, 3, 1, 2}));
  Append(rows, Rows("factory", 3, ReportPhase::kAfter, {4, 4}));
  const TrustAnalysis a = Analyze(rows);
  EXPECT_EQ(a.n_reports, 21);
  EXPECT_EQ(a.n_participants, 5);
  ASSERT_EQ(a.cases.size(), 3u);
  const CaseStats& c1 = a.cases[0];
  EXPECT_EQ(c1.case_number, 1);
  EXPECT_EQ(c1.n_before, 4);
  EXPECT_EQ(c1.n_after, 4);
  EXPECT_DOUBLE_EQ(*c1.median_before, 1.0);
  EXPECT_DOUBLE_EQ(*c1.median_after, 4.0);
  EXPECT_DOUBLE_EQ(*c1.mean_before, 1.25);
  EXPECT_DOUBLE_EQ(*c1.mean_after, 4.0);
  ASSERT_TRUE(c1.test);
  EXPECT_DOUBLE_EQ(c1.test->u, 0.0);  // every before level is below every after level
  const auto direct = MannWhitneyU({1, 1, 2, 1}, {4, 4, 5, 3});
  EXPECT_DOUBLE_EQ(c1.test->p, direct.value().p);
  EXPECT_EQ(c1.counts_before, (std::array<int, 5>{3, 1, 0, 0, 0}));
  EXPECT_EQ(c1.counts_after, (std::array<int, 5>{0, 0, 1, 2, 1}));
  EXPECT_DOUBLE_EQ(*a.cases[2].median_before, 2.0);
  // Between: before 1v2, 3v4, 1+2v3+4, then after.
  ASSERT_EQ(a.between.size(), 6u);
  const BetweenStats& b12 = a.between[0];
  EXPECT_EQ(b12.phase, ReportPhase::kBefore);
  EXPECT_DOUBLE_EQ(*b12.mean_a, 1.25);
  EXPECT_DOUBLE_EQ(*b12.mean_b, 5.0 / 3.0);
  ASSERT_TRUE(b12.test);
  const BetweenStats& b34 = a.between[1];  // no case 4: no test, mean b absent
  EXPECT_TRUE(b34.mean_a);
  EXPECT_FALSE(b34.mean_b);
  EXPECT_FALSE(b34.test);
  const BetweenStats& pooled = a.between[2];
  EXPECT_DOUBLE_EQ(*pooled.mean_a, 10.0 / 7.0);
  EXPECT_DOUBLE_EQ(*pooled.mean_b, 2.0);
  EXPECT_DOUBLE_EQ(pooled.test->u, MannWhitneyU({1, 1, 2, 1, 1, 2, 2}, {2, 2, 3, 1, 2}).value().u);
  EXPECT_EQ(a.between[3].phase, ReportPhase::kAfter);
  // No case 0: restoration over the top of the scale.
  EXPECT_EQ(a.restoration_basis, RestorationBasis::kScaleMaximum);
  EXPECT_DOUBLE_EQ(*a.mean_after_corrected, 37.0 / 9.0);  // 16 + 13 + 8 over 9
  EXPECT_DOUBLE_EQ(*a.restoration_ratio, 37.0 / 9.0 / 5.0);
}

TEST(AnalyzeTest, RestorationOverNoMistakeEpisodes) {
  std::vector<TrustRow> rows;
  Append(rows, Rows("kitchen", 0, ReportPhase::kBefore, {5, 4}));
  Append(rows, Rows("kitchen", 0, ReportPhase::kAfter, {5, 5}));
  Append(rows, Rows("kitchen", 1, ReportPhase::kBefore, {1, 2}));
  Append(rows, Rows("kitchen", 1, ReportPhase::kAfter, {4, 3}));
  const TrustAnalysis a = Analyze(rows);
  EXPECT_EQ(a.restoration_basis, RestorationBasis::kNoMistakeMean);
  EXPECT_DOUBLE_EQ(a.restoration_basis_value, 4.75);
  EXPECT_DOUBLE_EQ(*a.restoration_ratio, 3.5 / 4.75);
  // The restoration uses after-reports of mistake cases only: case 0 is the basis.
  EXPECT_EQ(a.cases.front().case_number, 0);
}

TEST(AnalyzeTest, NoAfterReportsNoRatio) {
  const TrustAnalysis a = Analyze(Rows("kitchen", 2, ReportPhase::kBefore, {1, 2, 1}));
  EXPECT_FALSE(a.restoration_ratio);
  ASSERT_EQ(a.cases.size(), 1u);
  EXPECT_FALSE(a.cases[0].test);
  EXPECT_FALSE(a.cases[0].median_after);
  const nlohmann::json j = ToJson(a);
  EXPECT_TRUE(j["restoration_ratio"].is_null());
  EXPECT_TRUE(j["cases"][0]["U"].is_null());
  EXPECT_TRUE(j["cases"][0]["median_after"].is_null());
}

TEST(AnalyzeTest, JsonLayoutIsExact) {
  std::vector<TrustRow> rows;
  for (int c = 1; c <= 4; ++c) {
    Append(rows,
           Rows(c <= 2 ? "kitchen" : "factory", c, ReportPhase::kBefore, {1, 2, 1, c % 3 + 1}));
    Append(rows,
           Rows(c <= 2 ? "kitchen" : "factory", c, ReportPhase::kAfter, {4, 5, 4, c % 2 + 3}));
  }
  const nlohmann::json j = ToJson(Analyze(rows));
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"between", "cases", "restoration_basis",
                                            "restoration_ratio"}));
  ASSERT_EQ(j["cases"].size(), 4u);
  std::vector<std::string> case_keys;
  for (const auto& [k, v] : j["cases"][0].items()) case_keys.push_back(k);
  EXPECT_EQ(case_keys,
            (std::vector<std::string>{"U", "case", "mean_after", "mean_before", "median_after",
                                      "median_before", "n_after", "n_before", "p"}));
  ASSERT_EQ(j["between"].size(), 6u);
  std::vector<std::string> between_keys;
  for (const auto& [k, v] : j["between"][0].items()) between_keys.push_back(k);
  EXPECT_EQ(between_keys,
            (std::vector<std::string>{"U", "a", "b", "mean_a", "mean_b", "p", "phase"}));
  EXPECT_EQ(j["between"][2]["a"], "1+2");
  EXPECT_EQ(j["between"][2]["b"], "3+4");
  EXPECT_EQ(j["between"][3]["phase"], "after");
  EXPECT_EQ(j["restoration_basis"], "scale_maximum");
}

TEST(AnalyzeTest, MarkdownHasThreeTablesAndPaperFigures) {
  std::vector<TrustRow> rows;
  for (int c = 1; c <= 4; ++c) {
    Append(rows, Rows("kitchen", c, ReportPhase::kBefore, {1, 1, 2}));
    Append(rows, Rows("kitchen", c, ReportPhase::kAfter, {4, 4, 5}));
  }
  const std::string md = ToMarkdown(Analyze(rows));
  EXPECT_NE(md.find("### (a)"), std::string::npos);
  EXPECT_NE(md.find("### (b)"), std::string::npos);
  EXPECT_NE(md.find("### (c)"), std::string::npos);
  EXPECT_NE(md.find("1.336"), std::string::npos);
  EXPECT_NE(md.find("0.2451"), std::string::npos);
  EXPECT_NE(md.find("completely distrust"), std::string::npos);
  EXPECT_NE(md.find("73%"), std::string::npos);
}

// ---------- eq. 2 ----------

TEST(MixtureDensityTest, IsEquationTwo) {
  const std::array<int, 5> counts = {3, 1, 0, 0, 6};
  const double x = 2.3;
  double want = 0;
  const int ls[] = {1, 2, 5};
  const double w[] = {0.3, 0.1, 0.6};
  for (int i = 0; i < 3; ++i) {
    want += w[i] * std::exp(-(x - ls[i]) * (x - ls[i]) / 2) / std::sqrt(2 * std::numbers::pi);
  }
  EXPECT_NEAR(MixtureDensity(counts, x), want, 1e-15);
  // A mixture of unit Gaussians integrates to one.
  double integral = 0;
  for (double t = -10; t <= 16; t += 0.001) integral += MixtureDensity(counts, t) * 0.001;
  EXPECT_NEAR(integral, 1.0, 1e-6);
  EXPECT_EQ(MixtureDensity({0, 0, 0, 0, 0}, 3.0), 0.0);
}

// ---------- Fig. 4 and the CLI body ----------

std::filesystem::path TempDir() { return h2r::testing::FreshTempDir("trust-stats", "curves"); }

TEST(CurvesPngTest, WritesOnePanelPerCase) {
  std::vector<TrustRow> rows;
  for (int c = 1; c <= 4; ++c) {
    Append(rows, Rows("kitchen", c, ReportPhase::kBefore, {1, 1, 2, 2, 3}));
    Append(rows, Rows("kitchen", c, ReportPhase::kAfter, {4, 4, 5, 3, 4}));
  }
  const auto path = (TempDir() / "fig4.png").string();
  std::string error;
  ASSERT_TRUE(WriteCurvesPng(Analyze(rows), path, &error)) << error;
  const cv::Mat img = cv::imread(path);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 2 * 620);
  EXPECT_EQ(img.rows, 60 + 2 * 440);
  // Red and green curve pixels are present.
  int red = 0, green = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p[2] > 180 && p[1] < 60 && p[0] < 60) ++red;
      if (p[1] > 120 && p[2] < 60 && p[0] < 60) ++green;
    }
  }
  EXPECT_GT(red, 1000);
  EXPECT_GT(green, 1000);
  EXPECT_FALSE(WriteCurvesPng(TrustAnalysis{}, path, &error));
  EXPECT_FALSE(WriteCurvesPng(Analyze(rows), "/nonexistent/dir/fig.png", &error));
  EXPECT_NE(error.find("/nonexistent/dir/fig.png"), std::string::npos);
}

TEST(TrustStatsMainTest, ExitCodesAndOutputs) {
  const auto dir = TempDir();
  const auto good = (dir / "good.csv").string();
  {
    std::ofstream f(good);
    f << "participant,scenario,case,phase,level\n"
         "p1,kitchen,1,before,1\np1,kitchen,1,after,4\np2,kitchen,1,before,2\n"
         "p2,kitchen,1,after,5\n";
  }
  std::ostringstream out, err;
  EXPECT_EQ(TrustStatsMain(good, true, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_EQ(j["cases"][0]["n_before"], 2);
  EXPECT_DOUBLE_EQ(j["cases"][0]["mean_after"].get<double>(), 4.5);
  out.str("");
  EXPECT_EQ(TrustStatsMain(good, false, out, err), 0);
  EXPECT_NE(out.str().find("### (a)"), std::string::npos);

  const auto bad = (dir / "bad.csv").string();
  {
    std::ofstream f(bad);
    f << "participant,scenario,case,phase,level\np1,kitchen,1,before,7\n";
  }
  out.str("");
  err.str("");
  EXPECT_EQ(TrustStatsMain(bad, true, out, err), 2);
  EXPECT_NE(err.str().find(bad + ":2:"), std::string::npos) << err.str();
  EXPECT_TRUE(out.str().empty());
  err.str("");
  EXPECT_EQ(TrustStatsMain((dir / "missing.csv").string(), false, out, err), 2);
  EXPECT_NE(err.str().find("missing.csv"), std::string::npos);

  TrustStatsOptions opts{good, false, (dir / "curves.png").string()};
  EXPECT_EQ(TrustStatsMain(opts, out, err), 0);
  EXPECT_TRUE(std::filesystem::exists(opts.curves_png));
  opts.curves_png = "/nonexistent/dir/c.png";
  EXPECT_EQ(TrustStatsMain(opts, out, err), 1);
}

}  // namespace
}  // namespace h2r::trust
