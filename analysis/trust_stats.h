// The study's trust analysis (paper Table I, eq. 2 and Fig. 4) over any set of trust reports:
// CSV reading, the Mann-Whitney U test (agreeing with scipy.stats.mannwhitneyu's defaults), the
// three tables, the restoration ratio, the mixed-Gaussian curves, and JSON / Markdown / PNG output.
//
// Pure library: no DDS, no clock. Bad input comes back as an error that names the file and line;
// nothing here throws out of the library.
#pragma once

#include <array>
#include <iosfwd>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace h2r::trust {

/// A value, or the message that says why there is none ("reports.csv:7: level 7 is not 1..5").
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  static Result Error(std::string message) {
    Result r;
    r.error_ = std::move(message);
    return r;
  }
  bool ok() const { return value_.has_value(); }
  /// Empty when ok().
  const std::string& error() const { return error_; }
  /// The value; only valid when ok().
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }

 private:
  Result() = default;
  std::optional<T> value_;
  std::string error_;
};

/// The five-level scale of the paper's modified VAS: 1 = completely distrust ... 5 = completely
/// trust.
inline constexpr int kMinLevel = 1;
inline constexpr int kMaxLevel = 5;
inline constexpr int kNumLevels = 5;

/// "completely distrust", "distrust", "neutral", "trust", "completely trust"; "" outside 1..5.
std::string_view LevelName(int level);
/// Parses "1".."5" or a level name (case-insensitive; '_' and runs of blanks count as one
/// space). nullopt for anything else.
std::optional<int> ParseLevel(std::string_view text);

/// When the level was reported: having just seen the mistake, or after the robot's correction.
enum class ReportPhase { kBefore, kAfter };
std::string_view Name(ReportPhase phase);  // "before" / "after"

/// One trust report, one CSV row. `case_number` 0 is an episode without a mistake; the paper's
/// cases are 1 wrong action, 2 wrong region (kitchen), 3 wrong pose, 4 wrong spatial relation
/// (factory).
struct TrustRow {
  std::string participant;
  std::string scenario;
  int case_number = 0;
  ReportPhase phase = ReportPhase::kBefore;
  int level = 3;
  bool operator==(const TrustRow&) const = default;
};

/// Parses a CSV of trust reports. A header row is required and must hold the columns
/// `participant,scenario,case,phase,level` (any order; names case-insensitive; extra columns are
/// ignored). Fields may be double-quoted (RFC 4180, "" for a quote); blank lines are skipped;
/// CRLF is accepted. `phase` is `before` or `after`; `level` is 1..5 or a level name; `case` is a
/// non-negative integer; `participant` is not empty. `source` names the input in messages
/// ("FILE:LINE: ..."). An input without data rows is refused.
Result<std::vector<TrustRow>> ParseTrustCsv(std::string_view text, std::string_view source);
/// Reads and parses a file; an unreadable file is an error naming it.
Result<std::vector<TrustRow>> ReadTrustCsv(const std::string& path);
/// Writes rows with the header `participant,scenario,case,phase,level` (levels as numbers),
/// quoting fields that need it. ParseTrustCsv reads it back unchanged.
void WriteTrustCsv(const std::vector<TrustRow>& rows, std::ostream& out);

/// Which p-value computation the Mann-Whitney test used.
enum class MwuMethod { kExact, kAsymptotic };
std::string_view Name(MwuMethod method);  // "exact" / "asymptotic"

/// A two-sided Mann-Whitney U test result.
struct MannWhitneyResult {
  double u = 0;  ///< U1, the statistic of the first sample (scipy's `statistic`)
  double p = 1;  ///< two-sided p-value, in [0, 1]
  MwuMethod method = MwuMethod::kAsymptotic;
};

/// The two-sided Mann-Whitney U test of x against y, computed as scipy 1.10's
/// `scipy.stats.mannwhitneyu(x, y)` with its defaults (use_continuity=True,
/// alternative='two-sided', method='auto'):
///  - 'auto' picks the exact null distribution when min(n1, n2) <= 8 and there are no ties in the
///    pooled sample, else the normal approximation;
///  - U1 = R1 - n1 (n1 + 1) / 2 with average ranks for ties; U = max(U1, n1 n2 - U1);
///  - exact: p = 2 P(U' >= U), the count of arrangements from the recurrence
///    f(m, n, k) = f(m - 1, n, k - n) + f(m, n - 1, k) (Di Bucchianico 1999, Thm 2.5), over
///    C(m + n, m);
///  - asymptotic: z = (U - n1 n2 / 2 - 0.5) / s with
///    s = sqrt(n1 n2 / 12 ((n + 1) - sum(t^3 - t) / (n (n - 1)))), p = 2 (1 - Phi(z));
///  - p is clipped to [0, 1].
/// When every pooled value is equal, s = 0, z = -inf and p = 1 (scipy gives 1.0 too, after
/// clipping 2.0). An empty sample or a non-finite value is an error (scipy raises).
/// The exact counts are exact 128-bit integers; when C(n1 + n2, n1) exceeds 1e36 (e.g. 8 vs
/// 150000, which scipy cannot tabulate in practice) the normal approximation is used instead and
/// `method` says so.
Result<MannWhitneyResult> MannWhitneyU(const std::vector<double>& x, const std::vector<double>& y);

/// Per case: Table I(a) and the data behind Fig. 4.
struct CaseStats {
  int case_number = 0;
  int n_before = 0, n_after = 0;
  /// Medians and means of the levels (numpy.median / mean); nullopt when the phase has no rows.
  std::optional<double> median_before, median_after, mean_before, mean_after;
  /// Mann-Whitney of before (first sample) vs after; nullopt unless both phases have rows.
  std::optional<MannWhitneyResult> test;
  /// Number of reports at each level 1..5 (index level - 1), per phase.
  std::array<int, kNumLevels> counts_before{}, counts_after{};
};

/// One row of Table I(b) (phase before) or I(c) (phase after): cases `a` vs cases `b`.
struct BetweenStats {
  ReportPhase phase = ReportPhase::kBefore;
  std::vector<int> a, b;  ///< case numbers pooled on each side, e.g. {1, 2} vs {3, 4}
  std::optional<double> mean_a, mean_b;
  std::optional<MannWhitneyResult> test;  ///< nullopt unless both sides have rows
};

/// How the restoration ratio was normalised.
enum class RestorationBasis {
  /// Mean level of all reports of case 0 (episodes without a mistake), both phases: the trust the
  /// participants hold in a robot that makes no mistake.
  kNoMistakeMean,
  /// No case-0 reports: the top of the scale, 5 = completely trust, which the paper defines as
  /// "both the success of the execution and the absence of abnormal executions". (A participant's
  /// first reported level is not used: in this protocol it is reported after the mistake was
  /// seen, so it is the damaged level, not the initial one.)
  kScaleMaximum,
};
std::string_view Name(RestorationBasis basis);  // "no_mistake_mean" / "scale_maximum"

/// The whole analysis of a set of reports.
struct TrustAnalysis {
  std::vector<CaseStats> cases;       ///< every case present, ascending
  std::vector<BetweenStats> between;  ///< before: 1v2, 3v4, 1+2v3+4; then the same after
  /// Mean after-level over cases != 0, divided by the basis value; nullopt when there is no
  /// after-report of a mistake case (or no basis).
  std::optional<double> restoration_ratio;
  RestorationBasis restoration_basis = RestorationBasis::kScaleMaximum;
  double restoration_basis_value = kMaxLevel;
  std::optional<double> mean_after_corrected;
  int n_reports = 0;  ///< rows used
  int n_participants = 0;
};

/// Runs the analysis. Never fails: a comparison without data has nullopt fields. Rows whose level
/// is outside 1..5 (possible only for hand-built rows; ParseTrustCsv refuses them) are skipped.
TrustAnalysis Analyze(const std::vector<TrustRow>& rows);

/// Eq. 2: N(x) = sum_i N_i / N * exp(-(x - i)^2 / 2) / sqrt(2 pi), i = 1..5. 0 when N = 0.
double MixtureDensity(const std::array<int, kNumLevels>& counts, double x);

/// JSON with exactly the keys
/// {cases: [{case, n_before, n_after, median_before, median_after, mean_before, mean_after, U, p}],
///  between: [{phase, a, b, mean_a, mean_b, U, p}], restoration_ratio, restoration_basis};
/// `a`/`b` are strings like "1", "1+2"; a value that cannot be computed is null.
nlohmann::json ToJson(const TrustAnalysis& analysis);

/// The three tables of Table I as Markdown, with the paper's figures beside ours where the paper
/// gives them, then the restoration ratio.
std::string ToMarkdown(const TrustAnalysis& analysis);

/// Draws Fig. 4: one panel per case, N(x) before (red) and after (green) on x in [0.5, 5.5] with
/// the levels 1..5 named on the axis, a legend and a title. Writes a PNG; false (with `error`
/// set) when there is nothing to draw or the file cannot be written.
bool WriteCurvesPng(const TrustAnalysis& analysis, const std::string& path, std::string* error);

/// What `h2r trust-stats` was asked to do.
struct TrustStatsOptions {
  std::string csv_path;
  bool json = false;       ///< JSON on `out` instead of Markdown
  std::string curves_png;  ///< when not empty, also write Fig. 4 here
};

/// The body of `h2r trust-stats --csv FILE [--json] [--curves PNG]`: reads, analyses, prints.
/// Returns 0 on success, 2 on bad input (the message, with file and line, goes to `err`), 1 when
/// the PNG cannot be written.
int TrustStatsMain(const TrustStatsOptions& options, std::ostream& out, std::ostream& err);
int TrustStatsMain(const std::string& csv_path, bool json, std::ostream& out, std::ostream& err);

}  // namespace h2r::trust
