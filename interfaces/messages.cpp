#include "messages.h"

#include <array>
#include <chrono>

namespace h2r {
namespace {

// One table per enum, in declaration order.
template <typename E>
struct Names;
template <> struct Names<Scenario> {
  static constexpr std::array<std::string_view, 2> k{"kitchen", "factory"};
};
template <> struct Names<Mistake> {
  static constexpr std::array<std::string_view, 5> k{
      "none", "wrong_action", "wrong_region", "wrong_pose", "wrong_spatial_relation"};
};
template <> struct Names<Phase> {
  static constexpr std::array<std::string_view, 11> k{
      "setup", "approach", "grasp", "lift", "transport", "place", "release", "retreat",
      "paused", "correcting", "done"};
};
template <> struct Names<ActionKind> {
  static constexpr std::array<std::string_view, 2> k{"grasp", "push"};
};
template <> struct Names<GraspPose> {
  static constexpr std::array<std::string_view, 3> k{"side", "top", "tilted"};
};
template <> struct Names<Relation> {
  static constexpr std::array<std::string_view, 6> k{
      "right_of", "left_of", "in_front_of", "behind", "inside", "far_from"};
};
template <> struct Names<CorrectionKind> {
  static constexpr std::array<std::string_view, 6> k{
      "none", "change_action", "retarget", "change_grasp", "change_placement", "hold"};
};
template <> struct Names<TrustPhase> {
  static constexpr std::array<std::string_view, 2> k{"before", "after"};
};
template <> struct Names<Status> {
  static constexpr std::array<std::string_view, 10> k{
      "ok", "empty", "noise", "too_long", "invalid_utf8", "foreign_language", "no_model",
      "no_image", "low_confidence", "upstream_error"};
};

template <typename E>
std::string_view NameOf(E v) {
  const auto i = static_cast<size_t>(v);
  return i < Names<E>::k.size() ? Names<E>::k[i] : std::string_view("invalid");
}

}  // namespace

std::string_view Name(Scenario v) { return NameOf(v); }
std::string_view Name(Mistake v) { return NameOf(v); }
std::string_view Name(Phase v) { return NameOf(v); }
std::string_view Name(ActionKind v) { return NameOf(v); }
std::string_view Name(GraspPose v) { return NameOf(v); }
std::string_view Name(Relation v) { return NameOf(v); }
std::string_view Name(CorrectionKind v) { return NameOf(v); }
std::string_view Name(TrustPhase v) { return NameOf(v); }
std::string_view Name(Status v) { return NameOf(v); }

template <typename E>
std::optional<E> Parse(std::string_view name) {
  for (size_t i = 0; i < Names<E>::k.size(); ++i) {
    if (Names<E>::k[i] == name) return static_cast<E>(i);
  }
  return std::nullopt;
}
template std::optional<Scenario> Parse<Scenario>(std::string_view);
template std::optional<Mistake> Parse<Mistake>(std::string_view);
template std::optional<Phase> Parse<Phase>(std::string_view);
template std::optional<ActionKind> Parse<ActionKind>(std::string_view);
template std::optional<GraspPose> Parse<GraspPose>(std::string_view);
template std::optional<Relation> Parse<Relation>(std::string_view);
template std::optional<CorrectionKind> Parse<CorrectionKind>(std::string_view);
template std::optional<TrustPhase> Parse<TrustPhase>(std::string_view);
template std::optional<Status> Parse<Status>(std::string_view);

std::string Describe(const Correction& c) {
  std::string out(Name(c.kind));
  switch (c.kind) {
    case CorrectionKind::kChangeAction: return out + "(" + std::string(Name(c.action)) + ")";
    case CorrectionKind::kRetarget: return out + "(" + c.target_object + ")";
    case CorrectionKind::kChangeGrasp: return out + "(" + std::string(Name(c.grasp)) + ")";
    case CorrectionKind::kChangePlacement:
      return out + "(" + std::string(Name(c.relation)) + " " + c.target_place + ")";
    default: return out;
  }
}

int64_t WallNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace h2r
