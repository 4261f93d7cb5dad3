#include "analysis/trust_stats.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <ostream>
#include <set>
#include <sstream>

namespace h2r::trust {
namespace {

constexpr std::array<std::string_view, kNumLevels> kLevelNames = {
    "completely distrust", "distrust", "neutral", "trust", "completely trust"};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// One CSV record: its fields and the (1-based) line it starts on.
struct Record {
  std::vector<std::string> fields;
  int line = 0;
  bool blank = false;  // a line with nothing on it
};

// Splits CSV text into records (RFC 4180 quoting; unquoted fields are trimmed).
Result<std::vector<Record>> SplitRecords(std::string_view text, std::string_view source) {
  std::vector<Record> records;
  size_t i = 0;
  int line = 1;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 byte order mark
  while (i < text.size()) {
    Record rec;
    rec.line = line;
    bool any_quoted = false;
    // Read fields until the end of the record.
    while (true) {
      std::string field;
      // Skip leading blanks of the field.
      size_t j = i;
      while (j < text.size() && (text[j] == ' ' || text[j] == '\t')) ++j;
      if (j < text.size() && text[j] == '"') {
        any_quoted = true;
        i = j + 1;
        const int open_line = line;
        while (true) {
          if (i >= text.size()) {
            return Result<std::vector<Record>>::Error(std::string(source) + ":" +
                                                      std::to_string(open_line) +
                                                      ": unterminated quoted field");
          }
          char c = text[i];
          if (c == '"') {
            if (i + 1 < text.size() && text[i + 1] == '"') {
              field.push_back('"');
              i += 2;
              continue;
            }
            ++i;
            break;
          }
          if (c == '\n') ++line;
          field.push_back(c);
          ++i;
        }
        // Only blanks may follow the closing quote.
        while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
        if (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          return Result<std::vector<Record>>::Error(
              std::string(source) + ":" + std::to_string(line) + ": text after a closing quote");
        }
      } else {
        size_t start = i;
        while (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          if (text[i] == '"') {
            return Result<std::vector<Record>>::Error(
                std::string(source) + ":" + std::to_string(line) +
                ": a quote inside an unquoted field (quote the whole field)");
          }
          ++i;
        }
        field = std::string(Trim(text.substr(start, i - start)));
      }
      rec.fields.push_back(std::move(field));
      if (i < text.size() && text[i] == ',') {
        ++i;
        continue;
      }
      break;
    }
    // End of record: CRLF, LF, lone CR, or end of text.
    if (i < text.size() && text[i] == '\r') ++i;
    if (i < text.size() && text[i] == '\n') ++i;
    ++line;
    rec.blank = !any_quoted && rec.fields.size() == 1 && rec.fields[0].empty();
    records.push_back(std::move(rec));
  }
  return records;
}

std::string Loc(std::string_view source, int line) {
  return std::string(source) + ":" + std::to_string(line) + ": ";
}

std::optional<int> ParseCase(std::string_view s) {
  int v = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || v < 0) return std::nullopt;
  return v;
}

double Mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Average ranks (1-based), as scipy.stats.rankdata(method='average').
std::vector<double> AverageRanks(const std::vector<double>& xy) {
  const size_t n = xy.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return xy[a] < xy[b]; });
  std::vector<double> ranks(n);
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j + 1 < n && xy[order[j + 1]] == xy[order[i]]) ++j;
    const double r = 0.5 * static_cast<double>(i + j) + 1.0;  // mean of ranks i+1 .. j+1
    for (size_t k = i; k <= j; ++k) ranks[order[k]] = r;
    i = j + 1;
  }
  return ranks;
}

__extension__ typedef __int128 Int128;

// Exact two-sided p = 2 P(U' >= u) for sample sizes (m, n), from the counts of the Gaussian
// binomial [m + n choose m]_q = prod_{r=1..a} (1 - q^(b + r)) / (1 - q^r), a = min(m, n), in exact
// 128-bit integers (every partial product is itself a Gaussian binomial, so the divisions are
// exact). nullopt when C(m + n, m) is too large for 128 bits.
std::optional<double> ExactTwoSidedP(int m, int n, int64_t u) {
  const int a = std::min(m, n), b = std::max(m, n);
  // C(a + b, a) < 2^120 leaves headroom for the intermediate (1 - q^k) products (at most 2x).
  long double binom = 1;
  for (int r = 1; r <= a; ++r) binom = binom * static_cast<long double>(b + r) / r;
  if (binom > 1e36L) return std::nullopt;
  const int64_t mn = static_cast<int64_t>(a) * b;
  // The products reach degree a b + a before the last division.
  std::vector<Int128> c(static_cast<size_t>(mn + a) + 1, 0);
  c[0] = 1;
  int64_t deg = 0;
  for (int r = 1; r <= a; ++r) {
    // Multiply by (1 - q^(b + r)): coefficients from the top down.
    const int64_t s = b + r;
    for (int64_t k = deg + s; k >= s; --k) c[k] -= c[k - s];
    deg += s;
    // Divide by (1 - q^r): running sum with stride r (exact division).
    for (int64_t k = r; k <= deg; ++k) c[k] += c[k - r];
    deg -= r;
  }
  // P(U' >= u) = P(U' <= mn - u) by symmetry; as scipy: sf(u) = cdf(mn - u).
  Int128 total = 0, tail = 0;
  for (int64_t k = 0; k <= mn; ++k) {
    total += c[k];
    if (k <= mn - u) tail += c[k];
  }
  const double p =
      2.0 * static_cast<double>(static_cast<long double>(tail) / static_cast<long double>(total));
  return std::clamp(p, 0.0, 1.0);
}

std::string CasesLabel(const std::vector<int>& cases) {
  std::string s;
  for (size_t i = 0; i < cases.size(); ++i) {
    if (i) s += "+";
    s += std::to_string(cases[i]);
  }
  return s;
}

nlohmann::json OptJson(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return nullptr;
  return *v;
}

std::string CaseName(int case_number) {
  switch (case_number) {
    case 0:
      return "no mistake";
    case 1:
      return "wrong action";
    case 2:
      return "wrong region";
    case 3:
      return "wrong pose";
    case 4:
      return "wrong spatial relation";
    default:
      return "case " + std::to_string(case_number);
  }
}

}  // namespace

std::string_view LevelName(int level) {
  if (level < kMinLevel || level > kMaxLevel) return "";
  return kLevelNames[static_cast<size_t>(level - 1)];
}

std::optional<int> ParseLevel(std::string_view text) {
  std::string_view t = Trim(text);
  if (t.size() == 1 && t[0] >= '1' && t[0] <= '5') return t[0] - '0';
  // Normalise: lower case, '_' / '-' / blanks collapse to one space.
  std::string norm;
  for (char ch : t) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (c == '_' || c == ' ' || c == '\t' || c == '-') {
      if (!norm.empty() && norm.back() != ' ') norm.push_back(' ');
    } else {
      norm.push_back(c);
    }
  }
  while (!norm.empty() && norm.back() == ' ') norm.pop_back();
  for (size_t i = 0; i < kLevelNames.size(); ++i) {
    if (norm == kLevelNames[i]) return static_cast<int>(i) + 1;
  }
  return std::nullopt;
}

std::string_view Name(ReportPhase phase) {
  return phase == ReportPhase::kBefore ? "before" : "after";
}

std::string_view Name(MwuMethod method) {
  return method == MwuMethod::kExact ? "exact" : "asymptotic";
}

std::string_view Name(RestorationBasis basis) {
  return basis == RestorationBasis::kNoMistakeMean ? "no_mistake_mean" : "scale_maximum";
}

Result<std::vector<TrustRow>> ParseTrustCsv(std::string_view text, std::string_view source) {
  using R = Result<std::vector<TrustRow>>;
  auto split = SplitRecords(text, source);
  if (!split.ok()) return R::Error(split.error());
  std::vector<Record>& records = split.value();
  // The header is the first non-blank record.
  size_t first = 0;
  while (first < records.size() && records[first].blank) ++first;
  if (first == records.size()) {
    return R::Error(std::string(source) +
                    ":1: empty file: expected a header participant,scenario,case,phase,level");
  }
  const Record& header = records[first];
  constexpr std::array<std::string_view, 5> kColumns = {"participant", "scenario", "case", "phase",
                                                        "level"};
  std::array<int, 5> col{-1, -1, -1, -1, -1};
  for (size_t i = 0; i < header.fields.size(); ++i) {
    const std::string name = Lower(Trim(header.fields[i]));
    for (size_t c = 0; c < kColumns.size(); ++c) {
      if (name != kColumns[c]) continue;
      if (col[c] >= 0) {
        return R::Error(Loc(source, header.line) + "column '" + std::string(kColumns[c]) +
                        "' appears twice in the header");
      }
      col[c] = static_cast<int>(i);
    }
  }
  for (size_t c = 0; c < kColumns.size(); ++c) {
    if (col[c] < 0) {
      std::string have;
      for (size_t i = 0; i < header.fields.size(); ++i) have += (i ? "," : "") + header.fields[i];
      return R::Error(Loc(source, header.line) + "missing column '" + std::string(kColumns[c]) +
                      "' in the header (header is '" + have +
                      "'; required: participant,scenario,case,phase,level)");
    }
  }
  std::vector<TrustRow> rows;
  for (size_t r = first + 1; r < records.size(); ++r) {
    const Record& rec = records[r];
    if (rec.blank) continue;
    const std::string at = Loc(source, rec.line);
    if (rec.fields.size() != header.fields.size()) {
      return R::Error(at + std::to_string(rec.fields.size()) + " fields, the header has " +
                      std::to_string(header.fields.size()));
    }
    auto field = [&](size_t c) -> const std::string& {
      return rec.fields[static_cast<size_t>(col[c])];
    };
    TrustRow row;
    row.participant = field(0);
    if (row.participant.empty()) return R::Error(at + "empty participant");
    row.scenario = field(1);
    const auto case_number = ParseCase(field(2));
    if (!case_number) {
      return R::Error(at + "case '" + field(2) + "' is not a non-negative integer");
    }
    row.case_number = *case_number;
    const std::string phase = Lower(field(3));
    if (phase == "before") {
      row.phase = ReportPhase::kBefore;
    } else if (phase == "after") {
      row.phase = ReportPhase::kAfter;
    } else {
      return R::Error(at + "phase '" + field(3) + "' is not 'before' or 'after'");
    }
    const auto level = ParseLevel(field(4));
    if (!level) {
      return R::Error(at + "level '" + field(4) +
                      "' is not 1..5 or one of completely distrust, distrust, neutral, trust, "
                      "completely trust");
    }
    row.level = *level;
    rows.push_back(std::move(row));
  }
  if (rows.empty()) {
    return R::Error(Loc(source, header.line) + "no trust reports after the header");
  }
  return rows;
}

Result<std::vector<TrustRow>> ReadTrustCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Result<std::vector<TrustRow>>::Error(path + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Result<std::vector<TrustRow>>::Error(path + ": read error");
  return ParseTrustCsv(ss.str(), path);
}

void WriteTrustCsv(const std::vector<TrustRow>& rows, std::ostream& out) {
  auto quote = [](const std::string& s) {
    const bool needs = s.find_first_of(",\"\r\n") != std::string::npos ||
                       (!s.empty() && (s.front() == ' ' || s.back() == ' ' || s.front() == '\t' ||
                                       s.back() == '\t'));
    if (!needs) return s;
    std::string q = "\"";
    for (char c : s) {
      if (c == '"') q += '"';
      q += c;
    }
    return q + "\"";
  };
  out << "participant,scenario,case,phase,level\n";
  for (const TrustRow& r : rows) {
    out << quote(r.participant) << ',' << quote(r.scenario) << ',' << r.case_number << ','
        << Name(r.phase) << ',' << r.level << '\n';
  }
}

Result<MannWhitneyResult> MannWhitneyU(const std::vector<double>& x, const std::vector<double>& y) {
  using R = Result<MannWhitneyResult>;
  if (x.empty() || y.empty()) return R::Error("Mann-Whitney U: both samples must be non-empty");
  for (const auto* v : {&x, &y}) {
    for (double d : *v) {
      if (!std::isfinite(d)) return R::Error("Mann-Whitney U: a value is not finite");
    }
  }
  const int n1 = static_cast<int>(x.size()), n2 = static_cast<int>(y.size());
  std::vector<double> xy = x;
  xy.insert(xy.end(), y.begin(), y.end());
  const std::vector<double> ranks = AverageRanks(xy);
  // Tie groups: sum over groups of t^3 - t.
  std::vector<double> sorted = xy;
  std::sort(sorted.begin(), sorted.end());
  double tie_term = 0;
  bool ties = false;
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    while (j < sorted.size() && sorted[j] == sorted[i]) ++j;
    const double t = static_cast<double>(j - i);
    if (j - i > 1) ties = true;
    tie_term += t * t * t - t;
    i = j;
  }
  double r1 = 0;
  for (int i = 0; i < n1; ++i) r1 += ranks[static_cast<size_t>(i)];
  MannWhitneyResult res;
  res.u = r1 - n1 * (n1 + 1) / 2.0;
  const double u2 = static_cast<double>(n1) * n2 - res.u;
  const double u = std::max(res.u, u2);
  // scipy 1.10 'auto': exact unless both samples exceed 8 or there are ties.
  if ((n1 <= 8 || n2 <= 8) && !ties) {
    const auto p = ExactTwoSidedP(n1, n2, static_cast<int64_t>(std::llround(u)));
    if (p) {
      res.method = MwuMethod::kExact;
      res.p = *p;
      return res;
    }
    // C(n1 + n2, n1) beyond 128 bits (e.g. 8 vs 150000): scipy cannot tabulate that either in
    // practice; the normal approximation is then indistinguishable from the exact value.
  }
  res.method = MwuMethod::kAsymptotic;
  const double n = n1 + n2;
  const double mu = static_cast<double>(n1) * n2 / 2.0;
  const double s =
      std::sqrt(static_cast<double>(n1) * n2 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0))));
  const double numerator = u - mu - 0.5;
  double p;
  if (s > 0) {
    const double z = numerator / s;
    p = 2.0 * 0.5 * std::erfc(z / std::sqrt(2.0));  // 2 * norm.sf(z)
  } else {
    // All values equal: numerator = -0.5, z = -inf, sf = 1, p = 2 clipped to 1 (as scipy).
    p = numerator > 0 ? 0.0 : (numerator < 0 ? 2.0 : std::numeric_limits<double>::quiet_NaN());
  }
  res.p = std::isnan(p) ? p : std::clamp(p, 0.0, 1.0);
  return res;
}

TrustAnalysis Analyze(const std::vector<TrustRow>& rows) {
  TrustAnalysis a;
  // Group levels by case and phase.
  std::map<int, std::array<std::vector<double>, 2>> by_case;
  std::set<std::string> participants;
  for (const TrustRow& r : rows) {
    if (r.level < kMinLevel || r.level > kMaxLevel) continue;  // not a report on the scale
    by_case[r.case_number][r.phase == ReportPhase::kBefore ? 0 : 1].push_back(r.level);
    participants.insert(r.participant);
    ++a.n_reports;
  }
  a.n_participants = static_cast<int>(participants.size());
  // (a) Per case: medians, means, counts, before vs after.
  for (const auto& [c, phases] : by_case) {
    CaseStats cs;
    cs.case_number = c;
    const auto& before = phases[0];
    const auto& after = phases[1];
    cs.n_before = static_cast<int>(before.size());
    cs.n_after = static_cast<int>(after.size());
    if (!before.empty()) {
      cs.median_before = Median(before);
      cs.mean_before = Mean(before);
    }
    if (!after.empty()) {
      cs.median_after = Median(after);
      cs.mean_after = Mean(after);
    }
    for (double l : before) ++cs.counts_before[static_cast<size_t>(l) - 1];
    for (double l : after) ++cs.counts_after[static_cast<size_t>(l) - 1];
    if (!before.empty() && !after.empty()) {
      auto t = MannWhitneyU(before, after);
      if (t.ok()) cs.test = t.value();
    }
    a.cases.push_back(cs);
  }
  // (b), (c) Between cases, per phase: 1 vs 2 (kitchen), 3 vs 4 (factory), 1+2 vs 3+4.
  const std::vector<std::pair<std::vector<int>, std::vector<int>>> pairs = {
      {{1}, {2}}, {{3}, {4}}, {{1, 2}, {3, 4}}};
  for (ReportPhase phase : {ReportPhase::kBefore, ReportPhase::kAfter}) {
    const size_t pi = phase == ReportPhase::kBefore ? 0 : 1;
    for (const auto& [ca, cb] : pairs) {
      BetweenStats bs;
      bs.phase = phase;
      bs.a = ca;
      bs.b = cb;
      auto pool = [&](const std::vector<int>& cases) {
        std::vector<double> v;
        for (int c : cases) {
          auto it = by_case.find(c);
          if (it != by_case.end()) v.insert(v.end(), it->second[pi].begin(), it->second[pi].end());
        }
        return v;
      };
      const auto va = pool(ca), vb = pool(cb);
      if (!va.empty()) bs.mean_a = Mean(va);
      if (!vb.empty()) bs.mean_b = Mean(vb);
      if (!va.empty() && !vb.empty()) {
        auto t = MannWhitneyU(va, vb);
        if (t.ok()) bs.test = t.value();
      }
      a.between.push_back(bs);
    }
  }
  // Restoration: mean after-level of the mistake cases over the no-mistake level (or the top of
  // the scale when there are no case-0 reports).
  std::vector<double> after_corrected, no_mistake;
  for (const TrustRow& r : rows) {
    if (r.level < kMinLevel || r.level > kMaxLevel) continue;
    if (r.case_number == 0) {
      no_mistake.push_back(r.level);
    } else if (r.phase == ReportPhase::kAfter) {
      after_corrected.push_back(r.level);
    }
  }
  if (!no_mistake.empty()) {
    a.restoration_basis = RestorationBasis::kNoMistakeMean;
    a.restoration_basis_value = Mean(no_mistake);
  } else {
    a.restoration_basis = RestorationBasis::kScaleMaximum;
    a.restoration_basis_value = kMaxLevel;
  }
  if (!after_corrected.empty()) {
    a.mean_after_corrected = Mean(after_corrected);
    a.restoration_ratio = *a.mean_after_corrected / a.restoration_basis_value;
  }
  return a;
}

double MixtureDensity(const std::array<int, kNumLevels>& counts, double x) {
  const int total = std::accumulate(counts.begin(), counts.end(), 0);
  if (total == 0) return 0;
  const double k = 1.0 / std::sqrt(2.0 * std::numbers::pi);
  double sum = 0;
  for (int i = 0; i < kNumLevels; ++i) {
    const double d = x - (i + 1);
    sum += static_cast<double>(counts[static_cast<size_t>(i)]) / total * k * std::exp(-d * d / 2);
  }
  return sum;
}

nlohmann::json ToJson(const TrustAnalysis& analysis) {
  nlohmann::json j;
  j["cases"] = nlohmann::json::array();
  for (const CaseStats& c : analysis.cases) {
    j["cases"].push_back({{"case", c.case_number},
                          {"n_before", c.n_before},
                          {"n_after", c.n_after},
                          {"median_before", OptJson(c.median_before)},
                          {"median_after", OptJson(c.median_after)},
                          {"mean_before", OptJson(c.mean_before)},
                          {"mean_after", OptJson(c.mean_after)},
                          {"U", c.test ? nlohmann::json(c.test->u) : nlohmann::json(nullptr)},
                          {"p", c.test ? OptJson(c.test->p) : nlohmann::json(nullptr)}});
  }
  j["between"] = nlohmann::json::array();
  for (const BetweenStats& b : analysis.between) {
    j["between"].push_back({{"phase", std::string(Name(b.phase))},
                            {"a", CasesLabel(b.a)},
                            {"b", CasesLabel(b.b)},
                            {"mean_a", OptJson(b.mean_a)},
                            {"mean_b", OptJson(b.mean_b)},
                            {"U", b.test ? nlohmann::json(b.test->u) : nlohmann::json(nullptr)},
                            {"p", b.test ? OptJson(b.test->p) : nlohmann::json(nullptr)}});
  }
  j["restoration_ratio"] = OptJson(analysis.restoration_ratio);
  j["restoration_basis"] = std::string(Name(analysis.restoration_basis));
  return j;
}

namespace {

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string FormatP(const std::optional<MannWhitneyResult>& t) {
  if (!t) return "–";
  if (std::isnan(t->p)) return "nan";
  if (t->p < 0.001) return "<.001";
  return Fixed(t->p, 4);
}

std::string FormatU(const std::optional<MannWhitneyResult>& t) { return t ? Fixed(t->u, 1) : "–"; }

std::string FormatOpt(const std::optional<double>& v, int digits = 3) {
  return v ? Fixed(*v, digits) : "–";
}

// "trust" for 4, "distrust–neutral (2.5)" for 2.5.
std::string MedianName(const std::optional<double>& m) {
  if (!m) return "–";
  const double lo = std::floor(*m), hi = std::ceil(*m);
  if (lo == hi) return std::string(LevelName(static_cast<int>(lo)));
  return std::string(LevelName(static_cast<int>(lo))) + "–" +
         std::string(LevelName(static_cast<int>(hi))) + " (" + Fixed(*m, 1) + ")";
}

struct PaperCase {
  const char* median_before;
  const char* median_after;
  const char* p;
};
const std::map<int, PaperCase>& PaperCases() {
  static const std::map<int, PaperCase> k = {{1, {"completely distrust", "trust", "<.001"}},
                                             {2, {"completely distrust", "trust", "<.001"}},
                                             {3, {"distrust", "trust", "<.001"}},
                                             {4, {"distrust", "trust", "<.001"}}};
  return k;
}

struct PaperBetween {
  const char* mean_a;
  const char* mean_b;
  const char* p;
};
// Keyed by phase ("before"/"after") + " " + a + " " + b.
const std::map<std::string, PaperBetween>& PaperBetweens() {
  static const std::map<std::string, PaperBetween> k = {
      {"before 1 2", {"1.336", "1.252", "0.0936"}},
      {"before 3 4", {"1.510", "1.600", "0.1824"}},
      {"before 1+2 3+4", {"1.294", "1.555", "<.001"}},
      {"after 1 2", {"4.174", "4.148", "0.4614"}},
      {"after 3 4", {"4.187", "4.194", "0.3550"}},
      {"after 1+2 3+4", {"4.161", "4.191", "0.2451"}}};
  return k;
}

}  // namespace

std::string ToMarkdown(const TrustAnalysis& analysis) {
  std::ostringstream md;
  md << "## Mann-Whitney U test for trust levels (paper Table I)\n\n";
  md << analysis.n_reports << " reports from " << analysis.n_participants
     << " participants. Two-sided tests as scipy.stats.mannwhitneyu; \"paper\" columns are the "
        "figures of the paper (252 MTurk participants).\n\n";
  md << "### (a) Trust levels before and after correction\n\n";
  md << "| Case | n before | n after | Median before | paper | Median after | paper | U | p | "
        "paper p |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const CaseStats& c : analysis.cases) {
    const auto it = PaperCases().find(c.case_number);
    const bool has = it != PaperCases().end();
    md << "| " << c.case_number << " (" << CaseName(c.case_number) << ") | " << c.n_before << " | "
       << c.n_after << " | " << MedianName(c.median_before) << " | "
       << (has ? it->second.median_before : "–") << " | " << MedianName(c.median_after) << " | "
       << (has ? it->second.median_after : "–") << " | " << FormatU(c.test) << " | "
       << FormatP(c.test) << " | " << (has ? it->second.p : "–") << " |\n";
  }
  for (ReportPhase phase : {ReportPhase::kBefore, ReportPhase::kAfter}) {
    md << "\n### (" << (phase == ReportPhase::kBefore ? "b" : "c") << ") Average trust levels "
       << (phase == ReportPhase::kBefore ? "before" : "after") << " correction\n\n";
    md << "| Cases a | Cases b | mean a | paper | mean b | paper | U | p | paper p |\n";
    md << "|---|---|---|---|---|---|---|---|---|\n";
    for (const BetweenStats& b : analysis.between) {
      if (b.phase != phase) continue;
      const std::string la = CasesLabel(b.a), lb = CasesLabel(b.b);
      const auto it = PaperBetweens().find(std::string(Name(phase)) + " " + la + " " + lb);
      const bool has = it != PaperBetweens().end();
      md << "| " << la << " | " << lb << " | " << FormatOpt(b.mean_a) << " | "
         << (has ? it->second.mean_a : "–") << " | " << FormatOpt(b.mean_b) << " | "
         << (has ? it->second.mean_b : "–") << " | " << FormatU(b.test) << " | " << FormatP(b.test)
         << " | " << (has ? it->second.p : "–") << " |\n";
    }
  }
  md << "\n### Restoration\n\n";
  if (analysis.restoration_ratio) {
    md << "Mean trust after correction " << Fixed(*analysis.mean_after_corrected, 3) << " over "
       << (analysis.restoration_basis == RestorationBasis::kNoMistakeMean
               ? "the mean level of episodes without a mistake "
               : "the top of the scale (completely trust) ")
       << Fixed(analysis.restoration_basis_value, 3) << ": restored to "
       << Fixed(100.0 * *analysis.restoration_ratio, 1) << "% (paper: 73% of the initial level).\n";
  } else {
    md << "No after-correction reports of a mistake case: no restoration ratio (paper: 73%).\n";
  }
  return md.str();
}

bool WriteCurvesPng(const TrustAnalysis& analysis, const std::string& path, std::string* error) {
  auto fail = [&](std::string msg) {
    if (error) *error = std::move(msg);
    return false;
  };
  if (analysis.cases.empty()) return fail(path + ": no cases to draw");
  try {
    const int n = static_cast<int>(analysis.cases.size());
    const int cols = n == 1 ? 1 : 2;
    const int rows = (n + cols - 1) / cols;
    const int pw = 620, ph = 440, title_h = 60;
    cv::Mat img(title_h + rows * ph, cols * pw, CV_8UC3, cv::Scalar(255, 255, 255));
    const cv::Scalar kBlack(0, 0, 0), kGrey(200, 200, 200), kRed(0, 0, 220), kGreen(0, 150, 0);
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    cv::putText(img, "Trust levels before (red) and after (green) correction: N(x), eq. 2",
                cv::Point(20, 38), font, 0.75, kBlack, 2, cv::LINE_AA);
    const double x_lo = 0.5, x_hi = 5.5, y_hi = 0.45;
    for (int idx = 0; idx < n; ++idx) {
      const CaseStats& cs = analysis.cases[static_cast<size_t>(idx)];
      const int ox = (idx % cols) * pw, oy = title_h + (idx / cols) * ph;
      // Plot area inside the panel.
      const int left = ox + 70, right = ox + pw - 25, top = oy + 45, bottom = oy + ph - 70;
      auto px = [&](double x) {
        return left + static_cast<int>(std::lround((x - x_lo) / (x_hi - x_lo) * (right - left)));
      };
      auto py = [&](double y) {
        return bottom - static_cast<int>(std::lround(y / y_hi * (bottom - top)));
      };
      // Panel title.
      const std::string title = "Case " + std::to_string(cs.case_number) + ": " +
                                CaseName(cs.case_number) + "  (n=" + std::to_string(cs.n_before) +
                                " before, " + std::to_string(cs.n_after) + " after)";
      cv::putText(img, title, cv::Point(left, oy + 28), font, 0.55, kBlack, 1, cv::LINE_AA);
      // Grid and y axis ticks.
      for (int t = 0; t <= 4; ++t) {
        const double y = 0.1 * t;
        cv::line(img, cv::Point(left, py(y)), cv::Point(right, py(y)), kGrey, 1);
        cv::putText(img, Fixed(y, 1), cv::Point(left - 38, py(y) + 5), font, 0.45, kBlack, 1,
                    cv::LINE_AA);
      }
      cv::putText(img, "N(x)", cv::Point(ox + 8, top - 8), font, 0.45, kBlack, 1, cv::LINE_AA);
      // x axis: levels 1..5 with their names (two lines for the long ones).
      for (int level = 1; level <= kMaxLevel; ++level) {
        const int x = px(level);
        cv::line(img, cv::Point(x, bottom), cv::Point(x, bottom + 6), kBlack, 1);
        cv::putText(img, std::to_string(level), cv::Point(x - 5, bottom + 22), font, 0.45, kBlack,
                    1, cv::LINE_AA);
        std::string name(LevelName(level));
        std::vector<std::string> lines;
        if (name.rfind("completely ", 0) == 0) {
          lines = {"completely", name.substr(11)};
        } else {
          lines = {name};
        }
        for (size_t li = 0; li < lines.size(); ++li) {
          int base = 0;
          const cv::Size sz = cv::getTextSize(lines[li], font, 0.4, 1, &base);
          cv::putText(img, lines[li],
                      cv::Point(x - sz.width / 2, bottom + 40 + static_cast<int>(li) * 16), font,
                      0.4, kBlack, 1, cv::LINE_AA);
        }
      }
      cv::rectangle(img, cv::Point(left, top), cv::Point(right, bottom), kBlack, 1);
      // The two curves.
      auto curve = [&](const std::array<int, kNumLevels>& counts, const cv::Scalar& color) {
        if (std::accumulate(counts.begin(), counts.end(), 0) == 0) return;
        std::vector<cv::Point> pts;
        const int steps = 400;
        for (int s = 0; s <= steps; ++s) {
          const double x = x_lo + (x_hi - x_lo) * s / steps;
          pts.emplace_back(px(x), py(std::min(MixtureDensity(counts, x), y_hi)));
        }
        cv::polylines(img, pts, false, color, 2, cv::LINE_AA);
      };
      curve(cs.counts_before, kRed);
      curve(cs.counts_after, kGreen);
      // Legend, top right of the plot area.
      const int lx = right - 120, ly = top + 18;
      cv::line(img, cv::Point(lx, ly), cv::Point(lx + 30, ly), kRed, 2, cv::LINE_AA);
      cv::putText(img, "before", cv::Point(lx + 38, ly + 5), font, 0.45, kBlack, 1, cv::LINE_AA);
      cv::line(img, cv::Point(lx, ly + 20), cv::Point(lx + 30, ly + 20), kGreen, 2, cv::LINE_AA);
      cv::putText(img, "after", cv::Point(lx + 38, ly + 25), font, 0.45, kBlack, 1, cv::LINE_AA);
    }
    if (!cv::imwrite(path, img)) return fail(path + ": cannot write PNG");
  } catch (const cv::Exception& e) {
    return fail(path + ": cannot write PNG: " + e.what());
  }
  return true;
}

int TrustStatsMain(const TrustStatsOptions& options, std::ostream& out, std::ostream& err) {
  auto rows = ReadTrustCsv(options.csv_path);
  if (!rows.ok()) {
    err << "h2r trust-stats: " << rows.error() << "\n";
    return 2;
  }
  const TrustAnalysis analysis = Analyze(rows.value());
  if (options.json) {
    out << ToJson(analysis).dump(2) << "\n";
  } else {
    out << ToMarkdown(analysis);
  }
  if (!options.curves_png.empty()) {
    std::string error;
    if (!WriteCurvesPng(analysis, options.curves_png, &error)) {
      err << "h2r trust-stats: " << error << "\n";
      return 1;
    }
  }
  return 0;
}

int TrustStatsMain(const std::string& csv_path, bool json, std::ostream& out, std::ostream& err) {
  return TrustStatsMain(TrustStatsOptions{csv_path, json, {}}, out, err);
}

}  // namespace h2r::trust
