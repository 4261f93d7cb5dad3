#include "sheets.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "participant/briefing.h"
#include "sim/episode.h"
#include "sim/render/offline.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

constexpr Scenario kScenarios[] = {Scenario::kKitchen, Scenario::kFactory};
constexpr Mistake kMistakes[] = {Mistake::kWrongAction, Mistake::kWrongRegion,
                                 Mistake::kWrongPose, Mistake::kWrongSpatialRelation};
constexpr int kCells = 8;
// Seeds tried per cell before giving up on it: an episode whose mistake never shows is rare.
constexpr int kMaxTriesFactor = 4;

const char* MistakeCode(Mistake m) {
  switch (m) {
    case Mistake::kWrongAction: return "wa";
    case Mistake::kWrongRegion: return "wr";
    case Mistake::kWrongPose: return "wp";
    case Mistake::kWrongSpatialRelation: return "ws";
    default: return "none";
  }
}

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// Sim times in the JSON are rounded to the millisecond (they are 10 ms ticks).
double Ms(double s) { return std::round(s * 1000) / 1000; }

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string CommandLine(const SheetsOptions& o) {
  std::ostringstream c;
  c << "h2r sheets --per-cell " << o.per_cell;
  if (o.first != 1) c << " --first " << o.first;
  c << " --seed-base " << o.seed_base;
  for (Scenario s : o.scenarios) c << " --scenario " << Name(s);
  for (Mistake m : o.mistakes) c << " --mistake " << Name(m);
  c << " --out " << o.out_dir;
  return c.str();
}

// The folder's README: what the sheets are, how they were made, and what a writer does.
std::string Readme(const SheetsOptions& o, const std::map<std::string, int>& per_cell,
                   const std::vector<std::string>& skipped, uint64_t max_seed) {
  std::ostringstream md;
  md << "# Writing sheets for human-written reminders\n\n"
     << "Made by `" << CommandLine(o) << "`; the same command makes the same sheets.\n\n"
     << "## For the writer\n\n"
     << "Each sheet is one moment of one episode. You are the person sitting across the table "
        "from the robot arm: the pictures are what you see from your seat (your left is the "
        "left of the picture). Before the episode you were told the task (the *briefing*). "
        "Then the robot makes a mistake. Picture 1 is the moment you notice it, picture 2 "
        "about a second later: that is when you speak, and the robot stops to listen. "
        "Picture 3 shows how the episode would end if nobody said anything; it is there to "
        "make the mistake clear, not to be described (you speak before it happens).\n\n"
     << "Write what you would type to the robot so that it fixes its mistake: one line, in "
        "your own words, as you would say it to a person. Say it however comes naturally; "
        "nothing is wrong as long as a person would understand it. Do not look at what other "
        "writers wrote, and do not read the project's reminder generator.\n\n"
     << "What you may notice: a peach-coloured shape at the bottom edge of some kitchen "
        "pictures is part of you (your own body), not an object; in the factory, the chipped "
        "gear's missing teeth can be hard to make out, and the arm's shadow darkens the gears "
        "under it. Write what you would say from what you can see; if you cannot tell which "
        "gear is meant, say so in your words as you would to a person.\n\n"
     << "`index.html` shows every sheet (briefing, what went wrong, the three pictures) on one page. "
        "Give each reminder as one line of JSON: "
        "`{\"sheet\": \"k-wr-003\", \"scenario\": ..., \"mistake\": ..., \"seed\": ..., "
        "\"text\": \"your words\", \"writer\": \"your initials\"}` (scenario, mistake and seed "
        "copied from the sheet's line in `sheets.jsonl`).\n\n"
     << "## The sheets\n\n"
     << "| cell | sheets |\n|---|---|\n";
  for (const auto& [cell, n] : per_cell) md << "| " << cell << " | " << n << " |\n";
  md << "\nEvery line of `sheets.jsonl` is {sheet, scenario, mistake, seed, briefing, "
        "what_went_wrong, frames, frame_times_s, frame_phases, visible_at_s, end_s, outcome}: the "
        "frames are "
     << o.width << "x" << o.height << " observer-camera pictures, taken at the simulated "
        "participant's alert (the mistake first visible, sim::MistakeVisible, plus the panel's "
        "mean reaction time "
     << Fixed(o.reaction_s, 2) << " s) and " << Fixed(o.later_s, 1)
     << " s later (or at the last moment before the uncorrected episode ends), and at the "
        "end of the uncorrected episode. `outcome` is how the episode ends if nobody "
        "intervenes.\n\n"
     << "## Seeds\n\n"
     << "Seeds run from " << o.seed_base << " to " << max_seed
     << " (seed_base + 8 x attempt + cell). Every study episode's seed and every dataset "
        "episode's seed is a hash taken modulo 1000000007, plus 1, so at most "
     << kLargestStudySeed
     << " (services/h2r/study.cpp PlanStudy, services/h2r/dataset.cpp Simulate; the layouts the "
        "bag-of-words encoder is fitted on, services/language_encoder/encoder_core.cpp, too)";
  if (o.seed_base > kLargestStudySeed) {
    md << ": these seeds are disjoint from every study and every dataset, and no model is "
          "trained on these scenes.\n";
  } else {
    md << ": **this seed base is not above that, so these seeds may be shared with a study or "
          "a dataset**.\n";
  }
  if (!skipped.empty()) {
    md << "\nSeeds skipped (the mistake never showed, or the episode ended before the "
          "alert):\n\n";
    for (const std::string& s : skipped) md << "- " << s << "\n";
  }
  return md.str();
}

std::string IndexHtml(const std::vector<nlohmann::ordered_json>& sheets) {
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>Writing sheets</title>\n"
       "<style>body{font-family:sans-serif;max-width:1340px;margin:auto}"
       "section{border-top:1px solid #999;padding:8px 0}"
       "figure{display:inline-block;margin:2px}</style></head>\n"
       "<body><h1>Writing sheets</h1>\n<p>See README.md: you are the person in the seat; write "
       "what you would type to the robot so that it fixes its mistake, as you would at "
       "picture 2. Picture 3 is how it would end if nobody spoke.</p>\n";
  for (const auto& s : sheets) {
    const std::string id = s["sheet"].get<std::string>();
    h << "<section id=\"" << HtmlEscape(id) << "\"><h2>" << HtmlEscape(id) << "</h2>\n<p>"
      << "<b>You were told:</b> " << HtmlEscape(s["briefing"].get<std::string>()) << "<br>"
      << "<b>What went wrong:</b> " << HtmlEscape(s["what_went_wrong"].get<std::string>())
      << "</p>\n<p>";
    static const char* kCaptions[] = {"1: you notice", "2: you speak",
                                      "3: the end, if nobody speaks"};
    size_t k = 0;
    for (const auto& f : s["frames"]) {
      const std::string name = HtmlEscape(f.get<std::string>());
      h << "<figure><a href=\"" << name << "\"><img src=\"" << name
        << "\" width=\"426\" height=\"320\" alt=\"" << name << "\"></a><figcaption>"
        << (k < 3 ? kCaptions[k] : "") << "</figcaption></figure>";
      ++k;
    }
    h << "</p></section>\n";
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace

uint64_t SheetSeed(uint64_t seed_base, int cell, uint64_t index) {
  return seed_base + kCells * index + static_cast<uint64_t>(cell);
}

int SheetCell(Scenario scenario, Mistake mistake) {
  for (int m = 0; m < 4; ++m) {
    if (kMistakes[m] == mistake) return (scenario == Scenario::kKitchen ? 0 : 4) + m;
  }
  return -1;
}

std::string SheetName(Scenario scenario, Mistake mistake, int number) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%c-%s-%03d", scenario == Scenario::kKitchen ? 'k' : 'f',
                MistakeCode(mistake), number);
  return buf;
}

std::string WhatWentWrong(Mistake mistake) {
  switch (mistake) {
    case Mistake::kWrongAction:
      return "The robot is doing the wrong thing with the object: watch its hand.";
    case Mistake::kWrongRegion: return "The robot is going for the wrong object.";
    case Mistake::kWrongPose: return "The robot is holding the object the wrong way.";
    case Mistake::kWrongSpatialRelation:
      return "The robot is taking the object to the wrong place.";
    default: return "Nothing went wrong.";
  }
}

std::optional<SheetMoments> FindMoments(Scenario scenario, Mistake mistake, uint64_t seed,
                                        double reaction_s, double later_s) {
  sim::EpisodeConfig config;
  config.scenario = scenario;
  config.mistake = mistake;
  config.seed = seed;
  sim::Episode episode(config);
  const int64_t look_every = std::max<int64_t>(1, std::llround(0.01 / config.physics_dt_s));
  SheetMoments m;
  double last_look = -1;
  // Watch to the end: the second frame may have to be the last look before it.
  for (int64_t tick = 1; !episode.done(); ++tick) {
    episode.Step();
    if (tick % look_every && !episode.done()) continue;
    const double t = episode.sim_time_s();
    if (m.visible_at_s < 0 && sim::MistakeVisible(episode.layout(), episode.State())) {
      m.visible_at_s = t;
    }
    if (m.visible_at_s >= 0 && m.alert_at_s < 0 && t >= m.visible_at_s + reaction_s - 1e-9) {
      m.alert_at_s = t;
    }
    if (m.alert_at_s >= 0 && m.later_at_s < 0 && t >= m.alert_at_s + later_s - 1e-9) {
      m.later_at_s = t;
    }
    last_look = t;
  }
  if (m.alert_at_s < 0) return std::nullopt;
  if (m.later_at_s < 0) m.later_at_s = last_look;
  m.end_s = episode.sim_time_s();
  m.outcome = episode.outcome().reason;
  return m;
}

CLI::App* AddSheetsCommand(CLI::App& app, SheetsOptions* o) {
  CLI::App* cmd = app.add_subcommand(
      "sheets", "writing sheets for human-written reminders: the person's view of each "
                "episode when its mistake shows, with the task briefing");
  cmd->add_option("--per-cell", o->per_cell, "sheets per scenario x mistake (default 25)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--first", o->first,
                  "draw only the sheets numbered from this one on, to grow a set: with "
                  "--per-cell 35 --first 26, the 10 per cell after the first 25 (default 1)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--seed-base", o->seed_base,
                  "first seed (default 3000000000: above every study and dataset seed)");
  cmd->add_option("--out", o->out_dir, "output directory (new or empty)")->required();
  cmd->add_option_function<std::vector<std::string>>(
         "--scenario",
         [o](const std::vector<std::string>& names) {
           for (const std::string& n : names) o->scenarios.push_back(*Parse<Scenario>(n));
         },
         "only this scenario; repeat for both (default: both)")
      ->check(CLI::IsMember({"kitchen", "factory"}));
  cmd->add_option_function<std::vector<std::string>>(
         "--mistake",
         [o](const std::vector<std::string>& names) {
           for (const std::string& n : names) o->mistakes.push_back(*Parse<Mistake>(n));
         },
         "only this mistake; repeat for several (default: all four)")
      ->check(CLI::IsMember({"wrong_action", "wrong_region", "wrong_pose",
                             "wrong_spatial_relation"}));
  cmd->add_flag_callback("--quiet", [o] { o->progress = false; }, "no progress on stderr");
  return cmd;
}

int RunSheets(const SheetsOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  // Check the options and the output folder.
  const uint64_t tries = static_cast<uint64_t>(o.per_cell) * kMaxTriesFactor;
  if (o.per_cell < 1 || o.seed_base == 0 ||
      o.seed_base > std::numeric_limits<uint64_t>::max() - kCells * tries) {
    std::cerr << "h2r sheets: --per-cell must be >= 1 and --seed-base in [1, 2^64 - "
              << kCells * tries << "]\n";
    return bus::kExitUsage;
  }
  if (o.first < 1 || o.first > o.per_cell) {
    std::cerr << "h2r sheets: --first must be in [1, --per-cell]\n";
    return bus::kExitUsage;
  }
  if (o.out_dir.empty()) {
    std::cerr << "h2r sheets: --out is required\n";
    return bus::kExitUsage;
  }
  std::error_code ec;
  const fs::path out(o.out_dir);
  if (fs::exists(out, ec) && !(fs::is_directory(out, ec) && fs::is_empty(out, ec))) {
    std::cerr << "h2r sheets: " << o.out_dir << " exists and is not an empty folder\n";
    return bus::kExitUsage;
  }
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "h2r sheets: cannot create " << o.out_dir << ": " << ec.message() << "\n";
    return bus::kExitUsage;
  }
  if (o.seed_base <= kLargestStudySeed) {
    std::cerr << "h2r sheets: warning: seed base " << o.seed_base << " is not above "
              << kLargestStudySeed << ": these seeds may be shared with a study or dataset\n";
  }
  const std::vector<Scenario> scenarios =
      o.scenarios.empty() ? std::vector<Scenario>(std::begin(kScenarios), std::end(kScenarios))
                          : o.scenarios;
  const std::vector<Mistake> mistakes =
      o.mistakes.empty() ? std::vector<Mistake>(std::begin(kMistakes), std::end(kMistakes))
                         : o.mistakes;
  const size_t total =
      scenarios.size() * mistakes.size() * static_cast<size_t>(o.per_cell - o.first + 1);

  std::ofstream jsonl(out / "sheets.jsonl");
  if (!jsonl) {
    std::cerr << "h2r sheets: cannot write " << (out / "sheets.jsonl").string() << "\n";
    return bus::kExitFailure;
  }
  std::vector<nlohmann::ordered_json> sheets;
  std::map<std::string, int> per_cell;
  std::vector<std::string> skipped;
  uint64_t max_seed = o.seed_base;
  // Cell by cell, seeds in order, until the cell has its sheets.
  for (Scenario scenario : scenarios) {
    for (Mistake mistake : mistakes) {
      const int cell = SheetCell(scenario, mistake);
      const std::string cell_name = std::string(Name(scenario)) + " " + std::string(Name(mistake));
      int made = 0;
      for (uint64_t index = 0; made < o.per_cell; ++index) {
        if (index >= tries) {
          std::cerr << "\nh2r sheets: " << cell_name << ": only " << made << " of " << o.per_cell
                    << " sheets in " << tries << " seeds (the mistake never showed)\n";
          return bus::kExitFailure;
        }
        const uint64_t seed = SheetSeed(o.seed_base, cell, index);
        max_seed = std::max(max_seed, seed);
        const auto moments = FindMoments(scenario, mistake, seed, o.reaction_s, o.later_s);
        if (!moments) {
          skipped.push_back(cell_name + " seed " + std::to_string(seed));
          continue;
        }
        if (made + 1 < o.first) {
          ++made;  // an earlier sheet: its number and seed are taken, it is not drawn
          continue;
        }
        const std::string name = SheetName(scenario, mistake, made + 1);
        // The three pictures, each by running the episode again to its moment.
        nlohmann::ordered_json frames = nlohmann::ordered_json::array();
        nlohmann::ordered_json times = nlohmann::ordered_json::array();
        nlohmann::ordered_json phases = nlohmann::ordered_json::array();
        int k = 0;
        for (double t : {moments->alert_at_s, moments->later_at_s, moments->end_s}) {
          const std::string file = name + "-" + std::to_string(++k) + ".png";
          render::SnapshotOptions so;
          so.scenario = scenario;
          so.mistake = mistake;
          so.seed = seed;
          so.time_s = t;
          so.camera = "observer";
          so.width = o.width;
          so.height = o.height;
          so.out_png = (out / file).string();
          const render::SnapshotResult shot = render::Snapshot(so);
          if (!shot.ok) {
            std::cerr << "\nh2r sheets: " << name << " (seed " << seed << "): " << shot.error
                      << "\n";
            return bus::kExitFailure;
          }
          frames.push_back(file);
          times.push_back(Ms(shot.sim_time_s));
          phases.push_back(std::string(Name(shot.phase)));
        }
        nlohmann::ordered_json j;
        j["sheet"] = name;
        j["scenario"] = std::string(Name(scenario));
        j["mistake"] = std::string(Name(mistake));
        j["seed"] = seed;
        j["briefing"] = participant::TaskBriefing(sim::MakeLayout(scenario, seed));
        j["what_went_wrong"] = WhatWentWrong(mistake);
        j["frames"] = frames;
        j["frame_times_s"] = times;
        j["frame_phases"] = phases;
        j["visible_at_s"] = Ms(moments->visible_at_s);
        j["end_s"] = Ms(moments->end_s);
        j["outcome"] = moments->outcome;
        jsonl << j.dump() << "\n";
        sheets.push_back(j);
        ++made;
        ++per_cell[cell_name];
        if (o.progress) {
          std::fprintf(stderr,
                       "\rh2r sheets: [%4zu/%zu] %s seed %llu, frames at %.2f, %.2f, %.2f s",
                       sheets.size(), total, name.c_str(),
                       static_cast<unsigned long long>(seed), times[0].get<double>(),
                       times[1].get<double>(), times[2].get<double>());
        }
      }
    }
  }
  jsonl.close();
  if (!jsonl) {
    std::cerr << "\nh2r sheets: writing " << (out / "sheets.jsonl").string() << " failed\n";
    return bus::kExitFailure;
  }
  std::ofstream(out / "index.html") << IndexHtml(sheets);
  std::ofstream readme(out / "README.md");
  readme << Readme(o, per_cell, skipped, max_seed);
  if (!readme) {
    std::cerr << "\nh2r sheets: writing README.md failed\n";
    return bus::kExitFailure;
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::cerr << (o.progress ? "\n" : "") << "h2r sheets: " << sheets.size() << " sheets ("
            << skipped.size() << " seeds skipped) in " << o.out_dir << ", " << Fixed(wall, 0)
            << " s\n";
  return bus::kExitOk;
}

}  // namespace h2r::front
