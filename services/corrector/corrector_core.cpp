#include "corrector_core.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <optional>
#include <sstream>

#include "bus/topics.h"
#include "grounding.h"
#include "model/model.h"
#include "model/tokenizer.h"
#include "sim/render/camera.h"

namespace h2r::corrector {

double AttentionMass(const std::vector<float>& attention, uint32_t cols, uint32_t rows,
                     const CameraIntrinsics& intrinsics, const Pose& camera_pose,
                     const Pose& pose, const Vec3& extents) {
  if (attention.size() != static_cast<size_t>(cols) * rows || cols == 0) return 0;
  const render::Camera cam{camera_pose, intrinsics};
  const auto box = render::ProjectedBox(cam, pose, extents);
  if (!box) return 0;
  const double w = intrinsics.width, h = intrinsics.height;
  const double cw = w / cols, ch = h / rows;
  double mass = 0;
  for (uint32_t r = 0; r < rows; ++r) {
    for (uint32_t c = 0; c < cols; ++c) {
      // Each cell's attention counts in proportion to how much of the cell the box covers.
      const double ox = std::min(box->u_max, (c + 1) * cw) - std::max(box->u_min, c * cw);
      const double oy = std::min(box->v_max, (r + 1) * ch) - std::max(box->v_min, r * ch);
      if (ox > 0 && oy > 0) mass += attention[r * cols + c] * (ox * oy) / (cw * ch);
    }
  }
  return mass;
}

void CorrectorCore::OnWorldCdr(const std::string& episode_id, int64_t sim_time_ns,
                               std::vector<uint8_t> cdr) {
  auto& states = worlds_[episode_id];
  // A state older than the newest starts the episode's history afresh (a restarted episode).
  if (!states.empty() && sim_time_ns < states.back().sim_time_ns) states.clear();
  states.push_back({sim_time_ns, std::move(cdr)});
  while (states.size() > 1 && states.front().sim_time_ns < sim_time_ns - kHistoryNs) {
    states.pop_front();
  }
}

void CorrectorCore::OnWorld(const WorldState& world) {
  OnWorldCdr(world.episode_id, world.sim_time_ns, bus::SerializeCdr(world));
}

void CorrectorCore::OnImage(CameraImage image) {
  if (image.camera != "robot" || image.encoding != "rgb8" || image.width == 0 ||
      image.data.size() != static_cast<size_t>(image.width) * image.height * 3) {
    return;
  }
  auto& frames = frames_[image.episode_id];
  if (!frames.empty() && image.sim_time_ns < frames.back().sim_time_ns) frames.clear();
  const int64_t now_ns = image.sim_time_ns;
  frames.push_back(std::move(image));
  while (frames.size() > 1 && frames.front().sim_time_ns < now_ns - kHistoryNs) {
    frames.pop_front();
  }
}

void CorrectorCore::OnEncoding(const ReminderEncoding& encoding) {
  // The grounding reads a misspelt word as the encoder corrected it ("the purplle cup" ->
  // "purple"; the generator's common typos, "yoru", "lfet", are words of the model's vocabulary
  // and stay as they are): only corrections of spelling (words of 3 letters or more, at edit distance at
  // most 1 up to 4 letters, else 2: "ur" is no "uh"). Replacements by meaning (a synonym, a
  // hypernym, a word vector's neighbour) are not taken: the grounding has its own words, and
  // "medium" is not "small".
  std::vector<std::string> tokens = encoding.tokens;
  for (const TokenMapping& u : encoding.unknown_words) {
    if (u.word.size() < 3 || u.mapped_to.empty() || u.mapped_to.front() == '<') continue;
    const int most = u.word.size() <= 4 ? 1 : 2;
    if (model::EditDistance(u.word, u.mapped_to, most) > most) continue;
    for (std::string& t : tokens) {
      if (t == u.word) t = u.mapped_to;
    }
  }
  auto& words = words_[encoding.episode_id];
  words.push_back({encoding.sim_time_ns, std::move(tokens)});
  while (words.size() > 4) words.pop_front();
}

std::optional<WorldState> CorrectorCore::WorldAt(const std::string& episode_id,
                                                 int64_t sim_time_ns) const {
  const auto it = worlds_.find(episode_id);
  if (it == worlds_.end() || it->second.empty()) return std::nullopt;
  const auto& states = it->second;
  const EncodedWorld* best = &states.front();
  for (const EncodedWorld& w : states) {
    if (w.sim_time_ns <= sim_time_ns) best = &w;
  }
  WorldState world;
  std::string why;
  if (!bus::DeserializeCdr(best->cdr, &world, &why)) return std::nullopt;
  return world;
}

bool CorrectorCore::HasInputs(const AttentionMap& m) const {
  if (m.status != Status::kOk) return true;  // a hold needs nothing more
  const auto w = worlds_.find(m.episode_id);
  if (w == worlds_.end() || w->second.empty() ||
      w->second.back().sim_time_ns < m.image_sim_time_ns) {
    return false;
  }
  const auto said = words_.find(m.episode_id);
  if (said == words_.end() ||
      std::none_of(said->second.begin(), said->second.end(),
                   [&](const Words& x) { return x.sim_time_ns == m.sim_time_ns; })) {
    return false;
  }
  const auto f = frames_.find(m.episode_id);
  return f != frames_.end() &&
         std::any_of(f->second.begin(), f->second.end(), [&](const CameraImage& image) {
           return image.world_seq == m.image_world_seq && image.sim_time_ns == m.image_sim_time_ns;
         });
}

CorrectionCommand CorrectorCore::Decide(const AttentionMap& m, std::string* why) const {
  std::ostringstream explain;
  // Says why on the way out, whatever the way.
  struct Said {
    std::string* why;
    std::ostringstream& text;
    ~Said() {
      if (why != nullptr) *why = text.str();
    }
  } said_on_exit{why, explain};
  CorrectionCommand cmd;
  cmd.episode_id = m.episode_id;
  cmd.sim_time_ns = m.sim_time_ns;
  cmd.reminder_wall_ns = m.reminder_wall_ns;
  cmd.served_by = m.served_by;
  cmd.served_by.push_back(served_by_);
  auto hold = [&](Status status, std::string reason) {
    explain << "hold: " << reason << "\n";
    cmd.status = status;
    cmd.reason = std::move(reason);
    cmd.choice = Correction{};
    cmd.choice.kind = CorrectionKind::kHold;
    cmd.probability = 0;
    return cmd;
  };
  if (m.status != Status::kOk) {
    return hold(m.status, m.status_detail.empty() ? std::string(Name(m.status)) : m.status_detail);
  }
  const std::optional<WorldState> seen = WorldAt(m.episode_id, m.image_sim_time_ns);
  if (!seen) return hold(Status::kUpstreamError, "no world state for the episode");
  const WorldState& world = *seen;

  // What the robot perceives, and where each thing lies under the attention.
  std::string current_category;
  for (const ObjectInfo& o : world.objects) {
    if (o.id == world.plan.target_object) current_category = o.category;
  }
  auto mass_of = [&](const std::vector<float>& attention, const Pose& pose, const Vec3& extents) {
    return AttentionMass(attention, m.grid_cols, m.grid_rows, m.intrinsics, m.camera_pose, pose,
                         extents);
  };
  // Another object to take: where the target layer says the correction acts (the object the
  // words describe), or without one the second attention layer.
  const std::vector<float>& target_map =
      m.target_attention.size() == m.attention2.size() ? m.target_attention : m.attention2;
  std::vector<std::pair<std::string, double>> objects, places;  // candidate targets, mass
  for (const ObjectInfo& o : world.objects) {
    if (o.category == current_category && o.id != world.plan.target_object) {
      objects.emplace_back(o.id, mass_of(target_map, o.pose, o.extents));
    }
  }
  // A placement correction puts the object in another relation to the place the robot meant,
  // or on another place of the same kind (the other bin): the robot's own idea of where the
  // object can go.
  std::string place_kind;
  for (const PlaceInfo& p : world.places) {
    if (p.id == world.plan.target_place) place_kind = p.kind;
  }
  for (const PlaceInfo& p : world.places) {
    if (place_kind.empty() || p.kind == place_kind) {
      places.emplace_back(p.id, mass_of(m.attention2, p.pose, p.extents));
    }
  }
  auto normalize = [](std::vector<std::pair<std::string, double>>& v) {
    double total = 0;
    for (const auto& [id, mass] : v) total += mass;
    for (auto& [id, mass] : v) mass = total > 0 ? mass / total : 1.0 / v.size();
  };
  normalize(objects);
  normalize(places);

  // What the words say about the object and the place meant, grounded on the attended frame's
  // pixels: each share weighted by exp(score), with a floor so that words can outvote a map
  // that rests elsewhere.
  const std::vector<std::string>* tokens = nullptr;
  if (const auto w = words_.find(m.episode_id); w != words_.end()) {
    for (const Words& said : w->second) {
      if (said.sim_time_ns == m.sim_time_ns) tokens = &said.tokens;
    }
  }
  const CameraImage* frame = nullptr;
  if (const auto f = frames_.find(m.episode_id); f != frames_.end()) {
    for (const CameraImage& image : f->second) {
      if (image.world_seq == m.image_world_seq && image.sim_time_ns == m.image_sim_time_ns) {
        frame = &image;
      }
    }
  }
  bool place_grounded = false;
  std::string named_place;  // the one place the words name clearly, if any
  bool place_named = false;  // the words name a place noun
  // The relation to the one place the words name ("to the left of the plate", in the person's
  // frame), when there is a single place of the kind to be left or right of.
  std::optional<Relation> named_relation;
  // How much the words' description of an object fits the one the robot handles now, against
  // the others of its kind (-1: they describe none): a fix of how it handles that object
  // (action, grasp) is as likely as that.
  double current_share = -1;
  bool object_grounded = false;  // the words described the object meant
  if (tokens != nullptr) {
    const Reading reading = ReadDescription(*tokens);
    if (why != nullptr) {
      explain << "words:";
      for (const std::string& t : *tokens) explain << " " << t;
      explain << "\n  object: " << Explain(reading.object) << "\n  place: "
              << Explain(reading.place) << "\n";
    }
    if (reading.place.inside) {
      named_relation = Relation::kInside;
    } else if (places.size() == 1) {
      if (reading.place.lateral != 0) {
        named_relation = reading.place.lateral > 0 ? Relation::kRightOf : Relation::kLeftOf;
      } else if (reading.place.depth != 0) {
        named_relation = reading.place.depth > 0 ? Relation::kInFrontOf : Relation::kBehind;
      }
    }
    View view;
    if (frame != nullptr) {
      view.rgb = frame->data.data();
      view.width = static_cast<int>(frame->width);
      view.height = static_cast<int>(frame->height);
      view.intrinsics = frame->intrinsics;
      view.camera_pose = frame->camera_pose;
    }
    Surroundings around;
    for (const PlaceInfo& p : world.places) {
      around.things.push_back({p.id, p.kind, p.pose, p.extents});
      if (p.kind == "seat") around.person = p.pose.position;
    }
    for (const ObjectInfo& o : world.objects) {
      around.things.push_back({o.id, o.category, o.pose, o.extents});
    }
    around.current_target = world.plan.target_object;
    // Weighs `shares` (normalised, by id) by the words' fit; true if the words chose at all.
    auto weigh = [&](const Description& words, std::vector<std::pair<std::string, double>>& shares,
                     const std::vector<Candidate>& candidates) {
      const std::vector<Looks> looks = PoolLooksInLight(view, candidates);
      const std::vector<double> score = GroundingScores(words, candidates, looks, around);
      bool any = false;
      for (double g : score) any = any || std::abs(g) > 1e-9;
      const auto before = shares;
      if (any) {
        for (size_t i = 0; i < shares.size(); ++i) {
          shares[i].second = (shares[i].second + 0.05) * std::exp(score[i]);
        }
        normalize(shares);
      }
      if (why != nullptr) {
        for (size_t i = 0; i < shares.size(); ++i) {
          const Vec3& p = candidates[i].pose.position;
          explain << "  " << candidates[i].id << " at (" << std::fixed << std::setprecision(3)
                  << p.x << ", " << p.y << "): attention " << before[i].second << ", "
                  << Explain(looks[i]) << ", score " << score[i] << " -> " << shares[i].second
                  << "\n";
        }
      }
      return any;
    };
    std::vector<Candidate> object_candidates, place_candidates;
    for (const auto& [id, share] : objects) {
      for (const Candidate& c : around.things) {
        if (c.id == id) object_candidates.push_back(c);
      }
    }
    for (const auto& [id, share] : places) {
      for (const Candidate& c : around.things) {
        if (c.id == id) place_candidates.push_back(c);
      }
    }
    // The object the words describe may be the one the robot already handles ("grab the dark
    // gear, don't push it"): it competes with the others, and its share is no retarget's.
    const ObjectInfo* current = nullptr;
    for (const ObjectInfo& o : world.objects) {
      if (o.id == world.plan.target_object) current = &o;
    }
    if (current != nullptr && !objects.empty()) {
      auto with_current = objects;
      with_current.emplace_back(current->id, mass_of(target_map, current->pose, current->extents));
      normalize(with_current);
      auto candidates = object_candidates;
      candidates.push_back({current->id, current->category, current->pose, current->extents});
      if (weigh(reading.object, with_current, candidates)) {
        object_grounded = true;
        current_share = with_current.back().second;
        with_current.pop_back();
        objects = with_current;  // the current target's share is dropped, not spread
      }
    }
    place_grounded = weigh(reading.place, places, place_candidates);
    // A destination the words name clearly (one place far ahead of the others: a colour, a side)
    // is the only one: a placement elsewhere contradicts them.
    if (place_grounded) {
      auto best = std::max_element(places.begin(), places.end(),
                                   [](const auto& a, const auto& b) { return a.second < b.second; });
      if (best->second > 0.9) {
        for (auto& [id, share] : places) share = (&share == &best->second) ? 1.0 : 0.0;
        named_place = best->first;
      }
    }
    // Whether the words name the place itself ("of the plate", "the red bin"), not only a side.
    for (const std::string& t : *tokens) {
      place_named |= t == "plate" || t == "dish" || t == "side" || t == "bin" || t == "box" ||
                     t == "container" || t == "crate" || t == "basket";
    }
  }

  // Every (kind, argument) the model proposes, split over the targets it can apply to.
  model::Fusion fusion;
  fusion.grid_cols = static_cast<int>(m.grid_cols);
  fusion.grid_rows = static_cast<int>(m.grid_rows);
  fusion.attention2 = m.attention2;
  fusion.peak_cell = m.peak_cell;
  fusion.correction_probs = m.correction_probs;
  fusion.argument_probs = m.argument_probs;
  std::vector<RankedCorrection> ranked;
  for (const model::RankedChoice& choice : model::RankCorrections(fusion, 1000)) {
    Correction c = choice.correction;
    switch (c.kind) {
      case CorrectionKind::kRetarget:
        for (const auto& [id, share] : objects) {
          c.target_object = id;
          ranked.push_back({c, choice.probability * share});
        }
        break;
      case CorrectionKind::kChangePlacement: {
        // What the robot already intends is no correction: the person's attention may rest on
        // the wrong place itself ("not that bin!"), so that place is not a candidate.
        // Words that name the destination keep the intended place's share: when they name the
        // place the robot already means, a placement change is not what they ask for.
        double total = 0;
        for (const auto& [id, share] : places) {
          if (!(id == world.plan.target_place && c.relation == world.plan.relation)) total += share;
        }
        if (place_grounded) total = 1;
        // A relation the words name is the one meant; when it is the one the robot already
        // intends, a placement change is not what they ask for.
        const double fit = !named_relation || c.relation == *named_relation ? 1.0 : 0.0;
        for (const auto& [id, share] : places) {
          if (id == world.plan.target_place && c.relation == world.plan.relation) continue;
          c.target_place = id;
          ranked.push_back({c, choice.probability * fit * (total > 0 ? share / total : 0)});
        }
        break;
      }
      case CorrectionKind::kChangeAction:
      case CorrectionKind::kChangeGrasp:
        // What the robot already does is no correction ("pick it up" while it grasps, "hold it
        // from the side" while it holds it so); a grasp to change while it pushes means: grasp
        // ("pick it up by the handle" while it shoves the mug).
        if (c.kind == CorrectionKind::kChangeGrasp && world.plan.action != ActionKind::kGrasp) {
          c.kind = CorrectionKind::kChangeAction;
          c.action = ActionKind::kGrasp;
          c.grasp = Correction{}.grasp;  // as the network's own "grasp it", to join it below
        }
        if ((c.kind == CorrectionKind::kChangeAction && c.action == world.plan.action) ||
            (c.kind == CorrectionKind::kChangeGrasp && c.grasp == world.plan.grasp)) {
          break;
        }
        c.target_object = world.plan.target_object;  // the object the robot holds or nears
        ranked.push_back({c, choice.probability * (current_share >= 0 ? current_share : 1.0)});
        break;
      default: ranked.push_back({c, choice.probability}); break;
    }
  }
  // Words that name a destination other than the one the robot means ("to the left of my plate"
  // while it goes to the right; "the red bin" while it carries the gear to the green one) ask
  // for that placement, whatever else the network reads in them: it is weighed up as a
  // candidate the words describe (a floor, then e^4).
  if (place_named) {
    for (RankedCorrection& r : ranked) {
      const Correction& c = r.correction;
      if (c.kind != CorrectionKind::kChangePlacement) continue;
      const bool other_relation = named_relation && c.relation == *named_relation &&
                                  *named_relation != world.plan.relation;
      const bool other_place = !named_place.empty() && c.target_place == named_place &&
                               named_place != world.plan.target_place;
      if (other_relation || other_place) r.probability = (r.probability + 0.05) * std::exp(4.0);
    }
  }
  // One entry per change of action (a grasp change while pushing joined the grasp).
  for (size_t i = 0; i < ranked.size(); ++i) {
    if (ranked[i].correction.kind != CorrectionKind::kChangeAction) continue;
    for (size_t j = i + 1; j < ranked.size();) {
      if (ranked[j].correction == ranked[i].correction) {
        ranked[i].probability += ranked[j].probability;
        ranked.erase(ranked.begin() + static_cast<std::ptrdiff_t>(j));
      } else {
        ++j;
      }
    }
  }
  // What the words ruled out goes to what they left: the candidates' probabilities sum to one.
  double sum = 0;
  for (const RankedCorrection& r : ranked) sum += r.probability;
  if (sum > 0) {
    for (RankedCorrection& r : ranked) r.probability /= sum;
  }
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.probability > b.probability; });
  if (ranked.empty()) return hold(Status::kUpstreamError, "the model proposed no correction");
  if (static_cast<int>(ranked.size()) > config_.alternatives) ranked.resize(config_.alternatives);
  cmd.alternatives = ranked;
  if (why != nullptr) {
    if (current_share >= 0) explain << "  the words fit the object handled now: " << current_share << "\n";
    for (const RankedCorrection& r : ranked) {
      explain << "  " << Describe(r.correction) << " " << r.probability << "\n";
    }
  }
  // Another object, on the attention alone, the words saying nothing the robot can see of it,
  // or on the person's own guess ("maybe the small one at the back"): ask which one rather
  // than guess.
  double best_object = 0;
  for (const auto& [id, share] : objects) best_object = std::max(best_object, share);
  const bool retarget = ranked.front().correction.kind == CorrectionKind::kRetarget &&
                        objects.size() >= 2;
  if (retarget && !object_grounded && best_object < config_.min_object_share) {
    CorrectionCommand held =
        hold(Status::kLowConfidence,
             "which one: the words do not say what the robot can see of the object meant, and "
             "the attention gives " + Describe(ranked.front().correction) + " only " +
             std::to_string(best_object) + " of the objects' share");
    held.alternatives = ranked;
    return held;
  }
  if (retarget && tokens != nullptr && Hedged(*tokens)) {
    CorrectionCommand held = hold(Status::kLowConfidence,
                                  "which one: the person is not sure of the object meant (" +
                                      Describe(ranked.front().correction) + " is a guess)");
    held.alternatives = ranked;
    return held;
  }
  if (ranked.front().probability < config_.min_probability) {
    CorrectionCommand held = hold(Status::kLowConfidence,
                                  "best correction " + Describe(ranked.front().correction) +
                                      " has probability " +
                                      std::to_string(ranked.front().probability));
    held.alternatives = ranked;
    return held;
  }
  cmd.status = Status::kOk;
  cmd.choice = ranked.front().correction;
  cmd.probability = ranked.front().probability;
  return cmd;
}

}  // namespace h2r::corrector
