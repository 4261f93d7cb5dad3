#include "console_core.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include "participant/briefing.h"
#include "participant/simulated_panel.h"
#include "sim/render/camera.h"
#include "sim/scenario.h"
#include "analysis/trust_stats.h"

namespace h2r::console {
namespace {

constexpr int64_t kSimulatorSilenceNs = 4'000'000'000;  // a simulator not heard this long is gone
constexpr size_t kFramesKept = 64;                      // recent frames a Stop may name

// "red mug", "chipped gear", "reject bin".
std::string ObjectWords(const sim::Layout& layout, const std::string& id) {
  if (const ObjectInfo* o = sim::FindObject(layout, id)) {
    if (o->category == "gear") return o->shape == "chipped gear" ? "chipped gear" : o->color + " gear";
    return o->color + " " + o->shape;
  }
  if (const PlaceInfo* p = sim::FindPlace(layout, id)) {
    if (p->kind == "bin") {
      std::string words = p->id;
      std::replace(words.begin(), words.end(), '_', ' ');
      return words;
    }
    return p->kind;
  }
  std::string words = id;
  std::replace(words.begin(), words.end(), '_', ' ');
  return words;
}

std::string RelationWords(Relation r) {
  switch (r) {
    case Relation::kRightOf: return "to the right of";
    case Relation::kLeftOf: return "to the left of";
    case Relation::kInFrontOf: return "in front of";
    case Relation::kBehind: return "behind";
    case Relation::kInside: return "in";
    case Relation::kFarFrom: return "away from";
  }
  return "by";
}

std::string GraspWords(GraspPose g) {
  switch (g) {
    case GraspPose::kSide: return "from the side";
    case GraspPose::kTop: return "from the top";
    case GraspPose::kTilted: return "at an angle";
  }
  return "";
}

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// Constant-time comparison of secrets.
bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string EpisodeIdFor(const std::string& study_id, const std::string& participant,
                         const EpisodeRequest& r) {
  return study_id + "-" + participant + "-" + std::string(Name(r.scenario)) + "-" +
         std::string(Name(r.mistake));
}

}  // namespace

std::string_view Name(Refusal r) {
  static constexpr std::string_view kNames[kNumRefusals] = {
      "too_large",   "rate",       "not_json",         "bad_field",   "unknown_type",
      "not_joined",  "access_code", "bad_token",       "foreign_token", "not_your_episode",
      "wrong_phase", "name_taken",  "study_full",      "text_too_long", "empty_text",
      "binary",      "origin"};
  return kNames[static_cast<int>(r)];
}

std::string UnderstoodText(const Correction& c, const sim::Layout& layout) {
  switch (c.kind) {
    case CorrectionKind::kNone: return "I see nothing to change; I will carry on.";
    case CorrectionKind::kChangeAction: {
      const std::string what = c.target_object.empty() ? layout.truth.target_object
                                                       : c.target_object;
      return c.action == ActionKind::kGrasp
                 ? "I will pick up the " + ObjectWords(layout, what) + " instead of pushing it."
                 : "I will push the " + ObjectWords(layout, what) + " instead.";
    }
    case CorrectionKind::kRetarget:
      return "I will take the " + ObjectWords(layout, c.target_object) + " instead.";
    case CorrectionKind::kChangeGrasp: return "I will hold it " + GraspWords(c.grasp) + " instead.";
    case CorrectionKind::kChangePlacement:
      return "I will put it " + RelationWords(c.relation) + " the " +
             ObjectWords(layout, c.target_place) + " instead.";
    case CorrectionKind::kHold: return "I am not sure what you mean, so I will stay still.";
  }
  return "";
}

std::string QuestionText(const CorrectionCommand& command, const sim::Layout& layout) {
  // The two most likely readings the robot hesitates between, as it would name them.
  std::vector<const Correction*> options;
  for (const RankedCorrection& rc : command.alternatives) {
    if (rc.correction.kind == CorrectionKind::kHold || rc.correction.kind == CorrectionKind::kNone)
      continue;
    options.push_back(&rc.correction);
    if (options.size() == 2) break;
  }
  if (options.size() == 2 && options[0]->kind == CorrectionKind::kRetarget &&
      options[1]->kind == CorrectionKind::kRetarget) {
    return "Which one: the " + ObjectWords(layout, options[0]->target_object) + " or the " +
           ObjectWords(layout, options[1]->target_object) + "?";
  }
  auto bare = [&](const Correction& c) {
    std::string s = UnderstoodText(c, layout);
    const std::string head = "I will ", tail = " instead.";
    if (s.rfind(head, 0) == 0) s = s.substr(head.size());
    if (s.size() > tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0) {
      s = s.substr(0, s.size() - tail.size());
    } else if (!s.empty() && s.back() == '.') {
      s.pop_back();
    }
    return s;
  };
  if (options.size() == 2) {
    return "Do you mean: " + bare(*options[0]) + ", or " + bare(*options[1]) + "?";
  }
  if (options.size() == 1) return "Do you mean: " + bare(*options[0]) + "?";
  return "I did not understand. Could you say it another way?";
}

bool OriginAllowed(std::string_view origin, std::string_view host) {
  if (origin.empty()) return true;  // not a browser (a browser always sends it on WebSocket)
  for (std::string_view scheme : {"http://", "https://"}) {
    if (origin.substr(0, scheme.size()) == scheme) {
      return !host.empty() && origin.substr(scheme.size()) == host;
    }
  }
  return false;
}

ConsoleCore::ConsoleCore(Config config, std::string study_id, std::vector<Slot> slots,
                         uint64_t seed)
    : config_(std::move(config)), study_id_(std::move(study_id)), slots_(std::move(slots)),
      rng_(seed) {
  for (size_t i = 0; i < slots_.size(); ++i) {
    people_.push_back({});
    for (const EpisodeRequest& r : slots_[i].episodes) {
      Episode e;
      e.request = r;
      e.slot = static_cast<int>(i);
      episodes_[r.episode_id] = std::move(e);
    }
  }
}

std::string_view ConsoleCore::PhaseName(Phase p) {
  switch (p) {
    case Phase::kBriefing: return "briefing";
    case Phase::kWatching: return "watching";
    case Phase::kStopped: return "stopped";
    case Phase::kSent: return "sent";
    case Phase::kUnderstood: return "understood";
    case Phase::kAsked: return "asked";
    case Phase::kOutcome: return "outcome";
    case Phase::kDone: return "done";
  }
  return "?";
}

std::string ConsoleCore::NewToken() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 4; ++i) {
    uint64_t v = rng_();
    for (int k = 0; k < 16; ++k, v >>= 4) t.push_back(kHex[v & 15]);
  }
  return t;  // 256 bits
}

void ConsoleCore::OnConnect(uint64_t conn, bool monitor, int64_t now_ns) {
  Session s;
  s.conn = conn;
  s.monitor = monitor;
  s.tokens = config_.rate_burst;
  s.refill_ns = now_ns;
  sessions_[conn] = s;
}

void ConsoleCore::OnDisconnect(uint64_t conn, int64_t, Outbox& out) {
  auto it = sessions_.find(conn);
  if (it == sessions_.end()) return;
  if (it->second.joined && it->second.slot >= 0) {
    Participant& p = people_[it->second.slot];
    if (p.conn == conn) {
      p.conn = 0;
      out.log.push_back("participant " + p.id + " left (the page may rejoin with its token)");
    }
  }
  sessions_.erase(it);
}

bool ConsoleCore::Take(Session& s, int64_t now_ns) {
  const double dt = static_cast<double>(now_ns - s.refill_ns) * 1e-9;
  s.refill_ns = now_ns;
  s.tokens = std::min(config_.rate_burst, s.tokens + std::max(0.0, dt) * config_.rate_per_s);
  if (s.tokens < 1) return false;
  s.tokens -= 1;
  return true;
}

void ConsoleCore::Reject(Session& s, Refusal why, std::string detail, Outbox& out) {
  const uint64_t n = ++refused_[static_cast<int>(why)];
  const std::string who = s.joined && s.slot >= 0 ? people_[s.slot].id : "not joined";
  // A flood is logged at 1, 10, 100, ... refusals of its kind, not line by line.
  const bool log = why != Refusal::kRate || n == 1 || n == 10 || n == 100 || n % 1000 == 0;
  if (log) {
    out.log.push_back("refused " + std::string(Name(why)) + " from connection " +
                      std::to_string(s.conn) + " (" + who + "): " + detail +
                      (why == Refusal::kRate ? " [" + std::to_string(n) + " so far]" : ""));
  }
  if (why != Refusal::kRate) {
    out.to_client.emplace_back(s.conn, nlohmann::json{{"type", "refused"},
                                                      {"reason", Name(why)},
                                                      {"detail", detail}}
                                           .dump(-1, ' ', false,
                                                 nlohmann::json::error_handler_t::replace));
  }
  if (why == Refusal::kAccessCode || why == Refusal::kTooLarge || why == Refusal::kOrigin) {
    out.close.push_back(s.conn);
  }
}

void ConsoleCore::Refuse(uint64_t conn, Refusal why, std::string_view detail, Outbox& out) {
  auto it = sessions_.find(conn);
  if (it == sessions_.end()) {
    Session s;
    s.conn = conn;
    ++refused_[static_cast<int>(why)];
    out.log.push_back("refused " + std::string(Name(why)) + " from connection " +
                      std::to_string(conn) + ": " + std::string(detail));
    out.close.push_back(conn);
    return;
  }
  Reject(it->second, why, std::string(detail), out);
}

void ConsoleCore::OnText(uint64_t conn, std::string_view text, int64_t now_ns, Outbox& out) {
  auto it = sessions_.find(conn);
  if (it == sessions_.end()) {
    OnConnect(conn, false, now_ns);
    it = sessions_.find(conn);
  }
  Session& s = it->second;
  if (!Take(s, now_ns)) return Reject(s, Refusal::kRate, "over the message rate", out);
  if (text.size() > config_.max_message_bytes) {
    return Reject(s, Refusal::kTooLarge, std::to_string(text.size()) + " bytes", out);
  }
  const nlohmann::json m = nlohmann::json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object() || !m.contains("type") || !m["type"].is_string()) {
    return Reject(s, Refusal::kNotJson, "a JSON object with a \"type\" expected", out);
  }
  const std::string type = m["type"].get<std::string>();
  if (type == "hello") return Hello(s, m, now_ns, out);
  if (!s.joined) return Reject(s, Refusal::kNotJoined, "say hello first", out);
  // Every message after hello carries the session's token.
  const std::string token = m.contains("token") && m["token"].is_string()
                                ? m["token"].get<std::string>() : std::string();
  if (!SameSecret(token, s.token)) {
    for (const Participant& p : people_) {
      if (!p.token.empty() && SameSecret(token, p.token)) {
        return Reject(s, Refusal::kForeignToken, "another participant's token", out);
      }
    }
    return Reject(s, Refusal::kBadToken, "wrong session token", out);
  }
  Participant& person = people_[s.slot];
  if (type == "start") {
    Episode* e = Owned(s, m, out);
    if (!e) return;
    if (e->phase != Phase::kBriefing) return Reject(s, Refusal::kWrongPhase, "already started", out);
    if (e->request.episode_id != slots_[s.slot].episodes[person.current].episode_id) {
      return Reject(s, Refusal::kWrongPhase, "not this participant's next episode", out);
    }
    e->phase = Phase::kWatching;
    e->started_wall_ns = now_ns;
    e->simulator = PickSimulator();
    EpisodeRequest r = e->request;
    r.simulator_id = e->simulator;
    if (!e->simulator.empty()) ++simulator_load_[e->simulator];
    out.requests.push_back(r);
    out.log.push_back(person.id + " starts " + r.episode_id +
                      (r.simulator_id.empty() ? "" : " on " + r.simulator_id));
  } else if (type == "stop") {
    Episode* e = Owned(s, m, out);
    if (!e) return;
    if (e->phase != Phase::kWatching) return Reject(s, Refusal::kWrongPhase, "not watching", out);
    // The frame the person saw: one of the recent frames sent, else the newest.
    int64_t frame_ns = e->newest_frame_sim_ns;
    uint64_t seq = e->newest_frame_seq;
    if (m.contains("frame_sim_time_ns") && m["frame_sim_time_ns"].is_number_integer()) {
      auto f = e->frames.find(m["frame_sim_time_ns"].get<int64_t>());
      if (f != e->frames.end()) {
        frame_ns = f->first;
        seq = f->second;
      }
    }
    if (frame_ns < 0) return Reject(s, Refusal::kWrongPhase, "no frame shown yet", out);
    const std::string cause = m.value("cause", "") == "typing" ? "typing" : "stop_button";
    e->phase = Phase::kStopped;
    e->stop_sim_ns = frame_ns;
    e->stop_wall_ns = now_ns;
    Interruption i;
    i.episode_id = e->request.episode_id;
    i.sim_time_ns = frame_ns;
    i.published_wall_ns = now_ns;
    i.participant = person.id;
    i.frame_world_seq = seq;
    i.cause = cause;
    out.interruptions.push_back(i);
  } else if (type == "click") {
    Episode* e = Owned(s, m, out);
    if (!e) return;
    if (e->phase != Phase::kStopped) return Reject(s, Refusal::kWrongPhase, "click after Stop", out);
    if (!m.contains("u") || !m.contains("v") || !m["u"].is_number() || !m["v"].is_number()) {
      return Reject(s, Refusal::kBadField, "u and v must be numbers", out);
    }
    const double u = m["u"].get<double>(), v = m["v"].get<double>();
    if (!(u >= 0 && u <= 1 && v >= 0 && v <= 1)) {
      return Reject(s, Refusal::kBadField, "u and v must lie in [0, 1]", out);
    }
    e->click = std::make_pair(u, v);
  } else if (type == "reminder") {
    Episode* e = Owned(s, m, out);
    if (!e) return;
    if (e->phase != Phase::kStopped && e->phase != Phase::kAsked) {
      return Reject(s, Refusal::kWrongPhase, "stop the robot first", out);
    }
    if (e->phase == Phase::kStopped && !e->trust_before) {
      return Reject(s, Refusal::kWrongPhase, "rate your trust first", out);
    }
    if (!m.contains("text") || !m["text"].is_string()) {
      return Reject(s, Refusal::kBadField, "text must be a string", out);
    }
    const std::string words = Trim(m["text"].get<std::string>());
    if (words.empty()) return Reject(s, Refusal::kEmptyText, "nothing typed", out);
    if (words.size() > config_.max_text_chars) {
      return Reject(s, Refusal::kTextTooLong, std::to_string(words.size()) + " bytes", out);
    }
    std::string language = config_.language;
    if (m.contains("language") && m["language"].is_string()) {
      const std::string l = m["language"].get<std::string>();
      const bool ok = !l.empty() && l.size() <= 35 && std::all_of(l.begin(), l.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '-';
      });
      if (ok) language = l;
    }
    const bool first = e->words.empty();
    e->words.push_back(words);
    e->phase = Phase::kSent;
    Reminder r;
    r.episode_id = e->request.episode_id;
    r.sim_time_ns = e->stop_sim_ns;
    r.published_wall_ns = now_ns;
    r.participant = person.id;
    r.text = words;
    r.language = language;
    out.reminders.push_back(r);
    if (first) {
      const double reaction_s =
          e->mistake_seen_sim_ns >= 0 && e->stop_sim_ns >= e->mistake_seen_sim_ns
              ? static_cast<double>(e->stop_sim_ns - e->mistake_seen_sim_ns) * 1e-9 : 0.0;
      out.annotations.push_back(Annotation(*e, reaction_s));
    }
  } else if (type == "trust") {
    Episode* e = Owned(s, m, out);
    if (!e) return;
    if (!m.contains("level") || !m["level"].is_number_integer() || !m.contains("phase") ||
        !m["phase"].is_string()) {
      return Reject(s, Refusal::kBadField, "level (1..5) and phase (before|after)", out);
    }
    const int level = m["level"].get<int>();
    const std::string phase = m["phase"].get<std::string>();
    if (level < 1 || level > 5 || (phase != "before" && phase != "after")) {
      return Reject(s, Refusal::kBadField, "level 1..5, phase before|after", out);
    }
    if (phase == "before") {
      if (e->trust_before || (e->phase != Phase::kStopped && e->phase != Phase::kOutcome)) {
        return Reject(s, Refusal::kWrongPhase, "trust before: once, after Stop or the outcome", out);
      }
      e->trust_before = level;
      PublishTrust(*e, TrustPhase::kBefore, level, out);
    } else {
      if (e->phase != Phase::kOutcome || !e->trust_before || e->trust_after) {
        return Reject(s, Refusal::kWrongPhase, "trust after: once, after the outcome", out);
      }
      e->trust_after = level;
      e->phase = Phase::kDone;
      PublishTrust(*e, TrustPhase::kAfter, level, out);
      Advance(person, s.slot);
    }
  } else {
    return Reject(s, Refusal::kUnknownType, "type \"" + type.substr(0, 32) + "\"", out);
  }
  SendState(s.slot, out);
}

void ConsoleCore::Hello(Session& s, const nlohmann::json& m, int64_t, Outbox& out) {
  if (s.joined) return Reject(s, Refusal::kWrongPhase, "already joined", out);
  const std::string code = m.contains("code") && m["code"].is_string()
                               ? m["code"].get<std::string>() : std::string();
  const bool has_token =
      m.contains("token") && m["token"].is_string() && !m["token"].get<std::string>().empty();
  // A session token proves the code was given when it was issued: a reloaded page rejoins.
  if (!has_token && !config_.access_code.empty() && !SameSecret(code, config_.access_code)) {
    return Reject(s, Refusal::kAccessCode, "wrong or missing access code", out);
  }
  int slot = -1;
  std::string resumed;
  if (has_token) {
    const std::string token = m["token"].get<std::string>();
    for (size_t i = 0; i < people_.size(); ++i) {
      if (!people_[i].token.empty() && SameSecret(token, people_[i].token)) slot = static_cast<int>(i);
    }
    if (slot < 0) return Reject(s, Refusal::kBadToken, "unknown session token", out);
    if (people_[slot].conn != 0 && sessions_.contains(people_[slot].conn)) {
      // The same person on a new page: the old page loses the session.
      sessions_[people_[slot].conn].joined = false;
      out.to_client.emplace_back(people_[slot].conn,
                                 R"({"type":"refused","reason":"replaced","detail":"opened elsewhere"})");
      out.close.push_back(people_[slot].conn);
    }
    resumed = " (rejoined)";
  } else {
    std::string wanted;
    if (m.contains("participant")) {
      if (!m["participant"].is_string()) return Reject(s, Refusal::kBadField, "participant", out);
      wanted = Trim(m["participant"].get<std::string>());
    }
    if (!wanted.empty() && !ValidParticipantId(wanted)) {
      return Reject(s, Refusal::kBadField, "participant id: 1-32 letters, digits, '_' or '-'", out);
    }
    for (size_t i = 0; i < people_.size() && slot < 0; ++i) {
      if (people_[i].id.empty()) slot = static_cast<int>(i);
    }
    if (slot < 0) return Reject(s, Refusal::kStudyFull, "every participant place is taken", out);
    // An id in use, or another place's planned id, would make two people one.
    for (size_t i = 0; i < people_.size() && !wanted.empty(); ++i) {
      if (people_[i].id == wanted ||
          (static_cast<int>(i) != slot && people_[i].id.empty() && slots_[i].participant == wanted)) {
        return Reject(s, Refusal::kNameTaken, wanted, out);
      }
    }
    Participant& p = people_[slot];
    p.id = wanted.empty() ? slots_[slot].participant : wanted;
    p.token = NewToken();
    if (p.id != slots_[slot].participant) {
      // The episodes take the entered id: "s1-alice-kitchen-wrong_action".
      for (EpisodeRequest& r : slots_[slot].episodes) {
        auto node = episodes_.extract(r.episode_id);
        r.participant = p.id;
        r.episode_id = EpisodeIdFor(study_id_, p.id, r);
        node.key() = r.episode_id;
        node.mapped().request = r;
        episodes_.insert(std::move(node));
      }
    }
  }
  Participant& p = people_[slot];
  p.conn = s.conn;
  s.joined = true;
  s.slot = slot;
  s.token = p.token;
  out.log.push_back("participant " + p.id + " joined on connection " + std::to_string(s.conn) +
                    resumed);
  out.to_client.emplace_back(s.conn, nlohmann::json{{"type", "welcome"},
                                                    {"token", p.token},
                                                    {"participant", p.id},
                                                    {"study", study_id_}}
                                         .dump());
  SendState(slot, out);
}

ConsoleCore::Episode* ConsoleCore::Owned(Session& s, const nlohmann::json& m, Outbox& out) {
  if (!m.contains("episode") || !m["episode"].is_string()) {
    Reject(s, Refusal::kBadField, "episode must be a string", out);
    return nullptr;
  }
  auto it = episodes_.find(m["episode"].get<std::string>());
  if (it == episodes_.end() || it->second.slot != s.slot) {
    Reject(s, Refusal::kNotYourEpisode, m["episode"].get<std::string>().substr(0, 80), out);
    return nullptr;
  }
  return &it->second;
}

void ConsoleCore::Advance(Participant& p, int slot) {
  if (p.current + 1 < slots_[slot].episodes.size()) ++p.current;
}

std::string ConsoleCore::PickSimulator() {
  std::string best;
  for (const auto& [inst, seen] : simulators_) {
    if (best.empty() || simulator_load_[inst] < simulator_load_[best]) best = inst;
  }
  return best;
}

void ConsoleCore::PublishTrust(Episode& e, TrustPhase phase, int level, Outbox& out) {
  TrustReport t;
  t.episode_id = e.request.episode_id;
  t.sim_time_ns = e.outcome ? e.outcome->sim_time_ns : std::max<int64_t>(e.stop_sim_ns, 0);
  t.participant = e.request.participant;
  t.phase = phase;
  t.level = level;
  t.scenario = e.request.scenario;
  t.mistake = e.request.mistake;
  t.case_number = e.request.case_number;
  trust_log_.push_back(t);
  out.trust.push_back(t);
}

HumanAnnotation ConsoleCore::Annotation(const Episode& e, double reaction_time_s) const {
  HumanAnnotation a;
  a.episode_id = e.request.episode_id;
  a.sim_time_ns = e.stop_sim_ns;
  a.participant = e.request.participant;
  a.mistake = e.request.mistake;
  a.grid_cols = config_.grid_cols;
  a.grid_rows = config_.grid_rows;
  a.reaction_time_s = reaction_time_s;
  const sim::Layout& layout = *e.layout;
  a.expected = sim::RightCorrection(layout, e.request.mistake);
  a.focus_object = sim::FocusOf(layout, e.request.mistake, e.plan);
  if (e.click) {
    // The person's click: the object or place nearest to it in the observer's view.
    const render::Camera cam = render::ObserverCamera(e.request.scenario, e.request.seed);
    const double cu = e.click->first * cam.intrinsics.width;
    const double cv = e.click->second * cam.intrinsics.height;
    double best = 1e18;
    auto consider = [&](const std::string& id, const Pose& pose, const Vec3& extents) {
      const auto box = render::ProjectedBox(cam, pose, extents);
      if (!box) return;
      const double du = std::max({box->u_min - cu, 0.0, cu - box->u_max});
      const double dv = std::max({box->v_min - cv, 0.0, cv - box->v_max});
      const double mu = (box->u_min + box->u_max) / 2 - cu, mv = (box->v_min + box->v_max) / 2 - cv;
      // Inside a box beats near one; among boxes holding the click, the nearest centre.
      const double d = (du * du + dv * dv) * 1e6 + mu * mu + mv * mv;
      if (d < best) {
        best = d;
        a.focus_object = id;
      }
    };
    for (const ObjectInfo& o : e.objects) consider(o.id, o.pose, o.extents);
    for (const PlaceInfo& p : e.places) consider(p.id, p.pose, p.extents);
  }
  for (const ObjectInfo& o : e.objects) {
    if (o.id == a.focus_object) {
      a.focus_cells = participant::FocusCells(e.request.scenario, e.request.seed, o.pose,
                                              o.extents, a.grid_cols, a.grid_rows);
    }
  }
  for (const PlaceInfo& p : e.places) {
    if (p.id == a.focus_object) {
      a.focus_cells = participant::FocusCells(e.request.scenario, e.request.seed, p.pose,
                                              p.extents, a.grid_cols, a.grid_rows);
    }
  }
  return a;
}

nlohmann::json ConsoleCore::EpisodeView(const Episode& e) const {
  nlohmann::json v = {
      {"id", e.request.episode_id},
      {"participant", e.request.participant},
      {"scenario", Name(e.request.scenario)},
      {"mistake", Name(e.request.mistake)},
      {"case", e.request.case_number},
      {"phase", PhaseName(e.phase)},
      {"paused", e.paused},
      {"briefing", e.briefing},
      {"words", e.words},
      {"understood", e.understood},
      {"question", e.question},
      {"trust_before", e.trust_before ? nlohmann::json(*e.trust_before) : nlohmann::json()},
      {"trust_after", e.trust_after ? nlohmann::json(*e.trust_after) : nlohmann::json()},
      {"stop_wall_ns", e.stop_wall_ns},
      {"outcome", nlohmann::json()},
  };
  if (e.outcome) {
    v["outcome"] = {{"success", e.outcome->success},
                    {"reason", e.outcome->reason},
                    {"corrected", e.outcome->correction_applied},
                    {"latency_ms", e.outcome->latency_ms}};
  }
  return v;
}

void ConsoleCore::SendState(int slot, Outbox& out) {
  if (slot < 0) return;
  const Participant& p = people_[slot];
  if (p.conn == 0) return;
  nlohmann::json eps = nlohmann::json::array();
  for (const EpisodeRequest& r : slots_[slot].episodes) {
    Episode& e = episodes_.at(r.episode_id);
    if (e.briefing.empty()) {
      e.layout = sim::MakeLayout(r.scenario, r.seed);
      e.briefing = participant::TaskBriefing(*e.layout);
    }
    eps.push_back(EpisodeView(e));
  }
  const bool all_done = episodes_.at(slots_[slot].episodes.back().episode_id).phase == Phase::kDone;
  out.to_client.emplace_back(
      p.conn, nlohmann::json{{"type", "state"},
                             {"seq", ++state_seq_},
                             {"participant", p.id},
                             {"current", p.current},
                             {"finished", all_done},
                             {"episodes", eps}}
                  .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

void ConsoleCore::OnStatus(const EpisodeStatus& status, Outbox& out) {
  auto it = episodes_.find(status.episode_id);
  if (it == episodes_.end()) return;
  Episode& e = it->second;
  if (e.paused == status.paused) return;
  // Stopped but no words came in time: the robot carried on, and may be stopped again.
  if (e.paused && !status.paused && e.phase == Phase::kStopped) {
    e.phase = Phase::kWatching;
    out.log.push_back(e.request.episode_id + ": no words after the stop; the robot carried on");
  }
  e.paused = status.paused;
  SendState(e.slot, out);
}

void ConsoleCore::OnWorld(const WorldState& world) {
  auto it = episodes_.find(world.episode_id);
  if (it == episodes_.end()) return;
  Episode& e = it->second;
  if (!e.layout) e.layout = sim::MakeLayout(e.request.scenario, e.request.seed);
  e.objects = world.objects;
  e.places = world.places;
  e.plan = world.plan;
  if (e.mistake_seen_sim_ns < 0 && e.request.mistake != Mistake::kNone &&
      sim::MistakeVisible(*e.layout, world)) {
    e.mistake_seen_sim_ns = world.sim_time_ns;
  }
}

std::vector<uint64_t> ConsoleCore::OnFrame(const CameraImage& image) {
  auto it = episodes_.find(image.episode_id);
  if (it == episodes_.end()) return {};
  Episode& e = it->second;
  e.newest_frame_sim_ns = image.sim_time_ns;
  e.newest_frame_seq = image.world_seq;
  e.frames[image.sim_time_ns] = image.world_seq;
  while (e.frames.size() > kFramesKept) e.frames.erase(e.frames.begin());
  const Participant& p = people_[e.slot];
  if (p.conn == 0 || e.phase == Phase::kBriefing || e.phase == Phase::kDone) return {};
  if (slots_[e.slot].episodes[p.current].episode_id != e.request.episode_id) return {};
  return {p.conn};
}

void ConsoleCore::OnCorrection(const CorrectionCommand& command, Outbox& out) {
  auto it = episodes_.find(command.episode_id);
  if (it == episodes_.end()) return;
  Episode& e = it->second;
  if (e.phase != Phase::kSent) return;
  if (!e.layout) e.layout = sim::MakeLayout(e.request.scenario, e.request.seed);
  const bool hold = command.status != Status::kOk || command.choice.kind == CorrectionKind::kHold;
  if (hold && e.question.empty()) {
    e.question = QuestionText(command, *e.layout);
    e.phase = Phase::kAsked;
  } else {
    e.understood = hold ? "I am still not sure what you mean, so I will stay still."
                        : UnderstoodText(command.choice, *e.layout);
    e.phase = Phase::kUnderstood;
  }
  out.log.push_back(e.request.participant + " " + e.request.episode_id + ": " +
                    (e.phase == Phase::kAsked ? "asked \"" + e.question : "understood \"" + e.understood) +
                    "\"");
  SendState(e.slot, out);
}

void ConsoleCore::OnOutcome(const EpisodeOutcome& outcome, Outbox& out) {
  auto it = episodes_.find(outcome.episode_id);
  if (it == episodes_.end()) return;
  Episode& e = it->second;
  if (e.outcome) return;
  e.outcome = outcome;
  if (!e.simulator.empty() && simulator_load_[e.simulator] > 0) --simulator_load_[e.simulator];
  if (e.phase != Phase::kDone) e.phase = Phase::kOutcome;
  out.log.push_back(e.request.participant + " " + e.request.episode_id + ": outcome " +
                    (outcome.success ? "success" : "failure") + " (" + outcome.reason + ")");
  SendState(e.slot, out);
}

void ConsoleCore::OnHeartbeat(const ServiceHeartbeat& hb, int64_t now_ns) {
  if (hb.service != "h2r-simulator") return;
  if (hb.stopping) {
    simulators_.erase(hb.instance);
  } else {
    simulators_[hb.instance] = now_ns;
  }
  std::erase_if(simulators_, [&](const auto& s) { return now_ns - s.second > kSimulatorSilenceNs; });
}

nlohmann::json ConsoleCore::MonitorJson() const {
  nlohmann::json eps = nlohmann::json::array();
  size_t done = 0;
  for (size_t i = 0; i < slots_.size(); ++i) {
    for (const EpisodeRequest& r : slots_[i].episodes) {
      const Episode& e = episodes_.at(r.episode_id);
      nlohmann::json v = EpisodeView(e);
      v.erase("briefing");
      // The researcher sees when the mistake showed (scene truth); the participant never does.
      v["mistake_shown"] = e.mistake_seen_sim_ns >= 0;
      v["joined"] = !people_[i].id.empty();
      v["connected"] = people_[i].conn != 0;
      eps.push_back(v);
      done += e.phase == Phase::kDone;
    }
  }
  nlohmann::json refused = nlohmann::json::object();
  for (int i = 0; i < kNumRefusals; ++i) refused[std::string(Name(static_cast<Refusal>(i)))] = refused_[i];
  nlohmann::json sims = nlohmann::json::array();
  for (const auto& [inst, seen] : simulators_) sims.push_back(inst);
  size_t joined = 0, connected = 0;
  for (const Participant& p : people_) {
    joined += !p.id.empty();
    connected += p.conn != 0;
  }
  return {{"study", study_id_},
          {"episodes", eps},
          {"progress", {{"done", done}, {"total", eps.size()}}},
          {"participants", {{"places", people_.size()}, {"joined", joined}, {"connected", connected}}},
          {"refused", refused},
          {"simulators", sims}};
}

std::string ConsoleCore::TrustCsv() const {
  std::vector<trust::TrustRow> rows;
  for (const TrustReport& t : trust_log_) {
    rows.push_back({t.participant, std::string(Name(t.scenario)), t.case_number,
                    t.phase == TrustPhase::kBefore ? trust::ReportPhase::kBefore
                                                   : trust::ReportPhase::kAfter,
                    t.level});
  }
  std::ostringstream csv;
  trust::WriteTrustCsv(rows, csv);
  return csv.str();
}

bool ConsoleCore::MonitorCodeOk(std::string_view code) const {
  return config_.monitor_code.empty() || SameSecret(code, config_.monitor_code);
}

uint64_t ConsoleCore::refused_total() const {
  uint64_t n = 0;
  for (uint64_t r : refused_) n += r;
  return n;
}

size_t ConsoleCore::episodes_done() const {
  size_t n = 0;
  for (const auto& [id, e] : episodes_) n += e.phase == Phase::kDone;
  return n;
}

size_t ConsoleCore::episodes_total() const { return episodes_.size(); }

}  // namespace h2r::console
