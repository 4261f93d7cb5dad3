#include "participant/simulated_panel.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/render/camera.h"

namespace h2r::participant {

struct SimulatedPanel::Watch {
  EpisodeRequest request;
  sim::Layout layout;
  WritingStyle style;
  ParticipantTrust* trust;  // the participant's, carried across their episodes
  std::mt19937_64 rng;
  double reaction_time_s = 0;
  int64_t reaction_ns = 0;
  int64_t noticed_ns = -1;   // sim time the mistake first showed
  bool alerted = false;
  double alert_sim_s = 0;
  int64_t seen_ns = -1;      // the newest state taken in
  int64_t promised_ns = std::numeric_limits<int64_t>::min();  // the last quiet_until sent
  uint32_t reminders_sent = 0;
  uint32_t promised_reminders = 0;  // reminders_sent of the last promise
  WorldState last_world = {};       // the newest state taken in (its plan, for an answer)
};

WordSource GeneratedWords(Split split) {
  return [split](const ReminderContext& context, const WritingStyle& style,
                 std::mt19937_64& rng) { return GenerateReminder(context, style, split, rng).text; };
}

SimulatedPanel::SimulatedPanel(Config config, WordSource words)
    : config_(std::move(config)),
      words_(words ? std::move(words) : GeneratedWords(config_.reminder_split)) {}

SimulatedPanel::~SimulatedPanel() = default;

uint64_t ParticipantIndex(const std::string& participant) {
  if (participant.size() > 1 && participant[0] == 'p' &&
      std::all_of(participant.begin() + 1, participant.end(), ::isdigit)) {
    return std::stoull(participant.substr(1));
  }
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : participant) h = (h ^ c) * 1099511628211ull;
  return h;
}

void SimulatedPanel::OnRequest(const EpisodeRequest& request, Outputs& out) {
  if (episodes_.contains(request.episode_id)) return;
  const uint64_t index = ParticipantIndex(request.participant);
  // The participant is the same person in every episode; their moment-to-moment noise
  // depends on the episode too.
  const uint64_t person_seed = config_.panel_seed * 1000003ull + index;
  auto person = participants_.find(request.participant);
  if (person == participants_.end()) {
    person = participants_
                 .emplace(request.participant,
                          ParticipantTrust::FromSeed(index, config_.panel_seed, config_.trust))
                 .first;
  }
  auto w = std::make_unique<Watch>(Watch{
      request, sim::MakeLayout(request.scenario, request.seed),
      WritingStyle::FromSeed(person_seed), &person->second,
      std::mt19937_64(person_seed ^ (request.seed * 0x9E3779B97F4A7C15ull)), 0});
  std::normal_distribution<double> rt(config_.reaction_time_mean_s, config_.reaction_time_sd_s);
  w->reaction_time_s = std::max(config_.reaction_time_min_s, rt(w->rng));
  w->reaction_ns = std::llround(w->reaction_time_s * 1e9);
  episodes_[request.episode_id] = std::move(w);
  if (auto early = early_.find(request.episode_id); early != early_.end()) {
    const WorldState first = std::move(early->second);
    early_.erase(early);
    std::erase(early_order_, request.episode_id);
    OnWorld(first, out);
  }
}

void SimulatedPanel::Promise(Watch& w, Outputs& out) {
  int64_t quiet = -1;  // not again: no mistake to notice, or spoken
  if (!w.alerted && w.request.mistake != Mistake::kNone) {
    quiet = w.noticed_ns >= 0
                ? w.noticed_ns + w.reaction_ns
                : std::max<int64_t>(w.seen_ns, 0) +
                      std::llround(config_.reaction_time_min_s * 1e9);
  }
  const bool changed = (quiet < 0) != (w.promised_ns < 0) || w.noticed_ns >= 0;
  const bool spoke = w.reminders_sent != w.promised_reminders;
  if (quiet == w.promised_ns && !spoke) return;
  if (!changed && !spoke && quiet - w.promised_ns < kProgressStepNs) return;
  w.promised_ns = quiet;
  w.promised_reminders = w.reminders_sent;
  WatchProgress p;
  p.episode_id = w.request.episode_id;
  p.sim_time_ns = w.seen_ns;
  p.quiet_until_sim_ns = quiet;
  p.reminders_sent = w.reminders_sent;
  out.progress.push_back(std::move(p));
}

void SimulatedPanel::OnWorld(const WorldState& world, Outputs& out) {
  auto it = episodes_.find(world.episode_id);
  if (it == episodes_.end()) {
    auto [kept, fresh] = early_.insert_or_assign(world.episode_id, world);
    if (fresh) early_order_.push_back(world.episode_id);
    while (early_order_.size() > kEarlyKept) {
      early_.erase(early_order_.front());
      early_order_.erase(early_order_.begin());
    }
    return;
  }
  Watch& w = *it->second;
  if (world.sim_time_ns >= w.seen_ns) w.last_world = world;
  w.seen_ns = std::max(w.seen_ns, world.sim_time_ns);
  if (!w.alerted && w.request.mistake != Mistake::kNone) {
    if (w.noticed_ns < 0 && sim::MistakeVisible(w.layout, world)) w.noticed_ns = world.sim_time_ns;
    if (w.noticed_ns >= 0 && world.sim_time_ns >= w.noticed_ns + w.reaction_ns) {
      Alert(w, world, out);
    }
  }
  // The first promise comes with the episode's first world state (the simulator publishes it
  // before its first step), not with the request: a request no simulator takes gets none.
  Promise(w, out);
}

std::vector<uint32_t> FocusCells(Scenario scenario, uint64_t seed, const Pose& pose,
                                 const Vec3& extents, uint32_t cols, uint32_t rows) {
  const render::Camera cam = render::RobotCamera(scenario, seed);
  const double width = cam.intrinsics.width, height = cam.intrinsics.height;
  std::vector<uint32_t> cells;
  const auto box = render::ProjectedBox(cam, pose, extents);
  if (!box) return cells;
  const double u0 = std::clamp(box->u_min, 0.0, width), u1 = std::clamp(box->u_max, 0.0, width);
  const double v0 = std::clamp(box->v_min, 0.0, height), v1 = std::clamp(box->v_max, 0.0, height);
  if (u1 <= u0 || v1 <= v0) return cells;
  const double cw = width / cols, ch = height / rows;
  const double box_area = (u1 - u0) * (v1 - v0);
  for (uint32_t r = 0; r < rows; ++r) {
    for (uint32_t c = 0; c < cols; ++c) {
      // A cell counts when the box covers at least a quarter of the cell, or the cell holds
      // at least a quarter of the box: a small object straddling a cell border is in both.
      const double ox = std::min(u1, (c + 1) * cw) - std::max(u0, c * cw);
      const double oy = std::min(v1, (r + 1) * ch) - std::max(v0, r * ch);
      if (ox <= 0 || oy <= 0) continue;
      if (ox * oy >= 0.25 * cw * ch || ox * oy >= 0.25 * box_area) cells.push_back(r * cols + c);
    }
  }
  if (cells.empty()) {
    const auto cu = static_cast<uint32_t>(std::min((u0 + u1) / 2 / cw, cols - 1.0));
    const auto cv = static_cast<uint32_t>(std::min((v0 + v1) / 2 / ch, rows - 1.0));
    cells.push_back(cv * cols + cu);
  }
  return cells;
}

void SimulatedPanel::Alert(Watch& w, const WorldState& world, Outputs& out) {
  w.alerted = true;
  w.alert_sim_s = static_cast<double>(world.sim_time_ns) * 1e-9;
  const ReminderContext context{w.layout, w.request.mistake, world.plan};

  Reminder r;
  r.episode_id = w.request.episode_id;
  r.sim_time_ns = world.sim_time_ns;
  r.participant = w.request.participant;
  r.text = w.request.reminder_text.empty() ? words_(context, w.style, w.rng)
                                           : w.request.reminder_text;
  r.language = "en";
  r.published_wall_ns = WallNowNs();  // the edge re-stamps it just before publishing

  // Where the person looks: the object or place where the mistake is, as seen now.
  HumanAnnotation a;
  a.episode_id = r.episode_id;
  a.sim_time_ns = r.sim_time_ns;
  a.participant = r.participant;
  a.mistake = w.request.mistake;
  a.grid_cols = config_.grid_cols;
  a.grid_rows = config_.grid_rows;
  a.focus_object = sim::FocusOf(w.layout, w.request.mistake, world.plan);
  a.expected = sim::RightCorrection(w.layout, w.request.mistake);
  a.reaction_time_s = w.reaction_time_s;
  for (const ObjectInfo& o : world.objects) {
    if (o.id == a.focus_object) {
      a.focus_cells = FocusCells(world.scenario, world.seed, o.pose, o.extents, a.grid_cols,
                                 a.grid_rows);
    }
  }
  for (const PlaceInfo& p : world.places) {
    if (p.id == a.focus_object) {
      a.focus_cells = FocusCells(world.scenario, world.seed, p.pose, p.extents, a.grid_cols,
                                 a.grid_rows);
    }
  }

  TrustReport before;
  before.episode_id = r.episode_id;
  before.sim_time_ns = r.sim_time_ns;
  before.participant = r.participant;
  before.phase = TrustPhase::kBefore;
  before.scenario = w.request.scenario;
  before.mistake = w.request.mistake;
  before.case_number = w.request.case_number;
  before.level = w.trust->LevelBefore(w.request.mistake, w.request.scenario, w.rng);

  out.reminders.push_back(std::move(r));
  ++w.reminders_sent;
  out.annotations.push_back(std::move(a));
  out.trust.push_back(std::move(before));
}

std::string SimulatedPanel::Answer(const ReminderContext& context, const WritingStyle& style,
                                   const CorrectionCommand& question,
                                   std::mt19937_64& rng) const {
  size_t retargets = 0;
  for (const RankedCorrection& rc : question.alternatives) {
    retargets += rc.correction.kind == CorrectionKind::kRetarget;
  }
  const GeneratedReminder first = GenerateReminder(context, style, config_.reminder_split, rng);
  if (retargets < 2) return first.text;
  // Asked which object, a person answers with what the one asking can tell apart: where it lies
  // or what it looks like ("the one at the back on your right"), not again what is wrong with
  // it ("the chipped one"), which the robot has just shown it did not see, nor a place among
  // the chipped ones only ("the one with missing teeth on my right": a description singles the
  // object out as a whole, so without the defect the place may fit another). In their own
  // words: the first of their next few drafts that does so; else (no such words fit it alone:
  // a gear in the middle of a row) the first that at least says where it lies; else the first.
  // 2: what it looks like or where it lies, and not the defect; 1: where, with the defect.
  auto seen = [](const GeneratedReminder& g) {
    bool visible = false, where = false, shape = false;
    for (AttributeKind a : g.attributes) {
      where |= a == AttributeKind::kPosition || a == AttributeKind::kOrdinal ||
               a == AttributeKind::kLandmark;
      visible |= where || a == AttributeKind::kColour || a == AttributeKind::kSize;
      shape |= a == AttributeKind::kShape || a == AttributeKind::kKind;
    }
    return visible && !shape ? 2 : where ? 1 : 0;  // "the dark grey one", not "the broken one"
  };
  const int first_seen = seen(first);
  if (first_seen == 2) return first.text;
  std::string fallback = first_seen == 1 ? first.text : "";
  WritingStyle pointing = style;
  pointing.prefer_position = std::max(1.0, style.prefer_position) * 3;
  pointing.prefer_shape *= 0.2;
  for (int draft = 0; draft < 40; ++draft) {
    const GeneratedReminder g = GenerateReminder(context, pointing, config_.reminder_split, rng);
    const int s = seen(g);
    if (s == 2) return g.text;
    if (s == 1 && fallback.empty()) fallback = g.text;
  }
  return fallback.empty() ? first.text : fallback;
}

void SimulatedPanel::OnCorrection(const CorrectionCommand& command, Outputs& out) {
  auto it = episodes_.find(command.episode_id);
  if (it == episodes_.end()) return;
  Watch& w = *it->second;
  // The robot asks only the first time it is unsure; the panel answers only that.
  if (w.reminders_sent != 1 || command.status != Status::kLowConfidence ||
      command.choice.kind != CorrectionKind::kHold) {
    return;
  }
  // The same person answers, in their own style; the answer's words have their own random
  // stream, so the episode's other draws (trust) stay what they would have been without it.
  std::mt19937_64 rng(w.request.seed * 0x9E3779B97F4A7C15ull ^
                      (ParticipantIndex(w.request.participant) + 0xA5A5A5A5ull));
  const ReminderContext context{w.layout, w.request.mistake, w.last_world.plan};
  Reminder r;
  r.episode_id = w.request.episode_id;
  r.sim_time_ns = command.sim_time_ns;  // the arm has stood still since the reminder
  r.participant = w.request.participant;
  r.text = Answer(context, w.style, command, rng);
  r.language = "en";
  r.published_wall_ns = WallNowNs();
  if (r.text.empty()) return;
  out.reminders.push_back(std::move(r));
  ++w.reminders_sent;
  Promise(w, out);
}

void SimulatedPanel::OnOutcome(const EpisodeOutcome& outcome, Outputs& out) {
  auto it = episodes_.find(outcome.episode_id);
  if (it == episodes_.end()) return;
  Watch& w = *it->second;
  // Only the simulator the episode was given to ends it: a stranger's forged outcome must not
  // make the person stop watching (in lockstep the simulator would wait for them in vain).
  if (!w.request.simulator_id.empty() && outcome.simulator_id != w.request.simulator_id) return;
  TrustReport base;
  base.episode_id = outcome.episode_id;
  base.sim_time_ns = outcome.sim_time_ns;
  base.participant = w.request.participant;
  base.scenario = w.request.scenario;
  base.mistake = w.request.mistake;
  base.case_number = w.request.case_number;
  if (!w.alerted) {
    // No interruption (no mistake, or none noticed): the report before is the one the
    // participant would have given during the run.
    TrustReport before = base;
    before.phase = TrustPhase::kBefore;
    before.level = w.trust->LevelBefore(w.request.mistake, w.request.scenario, w.rng);
    out.trust.push_back(before);
  }
  const Observed seen = ObservedFromOutcome(outcome, w.request.mistake, w.request.scenario);
  TrustReport after = base;
  after.phase = TrustPhase::kAfter;
  after.level = w.trust->LevelAfter(seen, w.rng);
  out.trust.push_back(after);
  episodes_.erase(it);
}

}  // namespace h2r::participant
