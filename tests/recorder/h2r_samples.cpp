#include "h2r_samples.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "h2r.h"

namespace h2r::recorder::testing {
namespace {

char* S(const char* s) { return const_cast<char*>(s); }

nlohmann::json Vec(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }
nlohmann::json QuatJ(double w, double x, double y, double z) {
  return {{"w", w}, {"x", x}, {"y", y}, {"z", z}};
}

}  // namespace

std::string H2rIdlText() {
  std::ifstream in(std::string(H2R_SOURCE_DIR) + "/interfaces/h2r.idl");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<RecordedSample> MakeH2rSamples(CycloneCdr& cdr) {
  std::vector<RecordedSample> out;
  const uint64_t t0 = 1'000'000'000;

  // Reminder: strings and int64s.
  for (int i = 0; i < 3; ++i) {
    const std::string text = "no, the red cup " + std::to_string(i);
    h2r_Reminder m{};
    m.episode_id = S("ep-0001");
    m.sim_time_ns = 1500000000 + i;
    m.published_wall_ns = 1765700000000000000 + i;
    m.participant = S("P07");
    m.text = S(text.c_str());
    m.language = S("en");
    out.push_back({"h2r/Reminder",
                   "h2r::Reminder",
                   cdr.ToCdr(&h2r_Reminder_desc, "h2r/Reminder", &m),
                   t0 + 100 * i,
                   {{"episode_id", "ep-0001"},
                    {"sim_time_ns", m.sim_time_ns},
                    {"published_wall_ns", std::to_string(m.published_wall_ns)},
                    {"participant", "P07"},
                    {"text", text},
                    {"language", "en"}}});
  }

  // CorrectionCommand: nested appendable structs, a sequence of structs, enums, strings.
  for (int i = 0; i < 2; ++i) {
    h2r_RankedCorrection alts[2]{};
    alts[0].correction = {h2r_CORRECTION_RETARGET, h2r_ACTION_GRASP,     S("cup_red"),
                          h2r_GRASP_TOP,           h2r_RELATION_LEFT_OF, S("")};
    alts[0].probability = 0.75;
    alts[1].correction = {h2r_CORRECTION_CHANGE_PLACEMENT,
                          h2r_ACTION_PUSH,
                          S(""),
                          h2r_GRASP_TILTED,
                          h2r_RELATION_BEHIND,
                          S("table_left")};
    alts[1].probability = 0.125;
    char* served[2] = {S("h2r-corrector@0.1"), S("h2r-attention-fusion@0.1")};
    h2r_CorrectionCommand m{};
    m.episode_id = S("ep-0001");
    m.sim_time_ns = 1600000000 + i;
    m.reminder_wall_ns = -5;
    m.status = h2r_STATUS_LOW_CONFIDENCE;
    m.reason = S("best guess");
    m.choice = alts[0].correction;
    m.probability = 0.75;
    m.alternatives = {2, 2, alts, false};
    m.served_by = {2, 2, served, false};
    nlohmann::json alt0 = {{"correction",
                            {{"kind", 2},
                             {"action", 0},
                             {"target_object", "cup_red"},
                             {"grasp", 1},
                             {"relation", 1},
                             {"target_place", ""}}},
                           {"probability", 0.75}};
    nlohmann::json alt1 = {{"correction",
                            {{"kind", 4},
                             {"action", 1},
                             {"target_object", ""},
                             {"grasp", 2},
                             {"relation", 3},
                             {"target_place", "table_left"}}},
                           {"probability", 0.125}};
    out.push_back({"h2r/CorrectionCommand",
                   "h2r::CorrectionCommand",
                   cdr.ToCdr(&h2r_CorrectionCommand_desc, "h2r/CorrectionCommand", &m),
                   t0 + 150 + 100 * i,
                   {{"episode_id", "ep-0001"},
                    {"sim_time_ns", m.sim_time_ns},
                    {"reminder_wall_ns", -5},
                    {"status", 8},
                    {"reason", "best guess"},
                    {"choice", alt0["correction"]},
                    {"probability", 0.75},
                    {"alternatives", {alt0, alt1}},
                    {"served_by", {"h2r-corrector@0.1", "h2r-attention-fusion@0.1"}}}});
  }

  // WorldState: booleans, uint64, sequences of nested appendable structs, uint16.
  for (int i = 0; i < 3; ++i) {
    h2r_JointState joints[2] = {{S("shoulder"), 0.5 + i, -0.25, 1.5}, {S("elbow"), -1.0, 0.0, 0.0}};
    h2r_BodyState bodies[1]{};
    bodies[0] = {S("cup_red"),
                 S("cup.obj"),
                 {1.0f, 0.0f, 0.0f, 1.0f},
                 {1, 1, 1},
                 {{0.5, -0.25, 0.75}, {1, 0, 0, 0}},
                 7};
    h2r_ObjectInfo objects[1]{};
    objects[0] = {S("cup_red"),      S("cup"),   S("red"),
                  S("cylinder"),     S("small"), {{0.5, -0.25, 0.75}, {1, 0, 0, 0}},
                  {0.08, 0.08, 0.1}, 7};
    h2r_PlaceInfo places[1]{};
    places[0] = {
        S("table_left"), S("table_area"), {{0, 0.5, 0.7}, {0.5, 0.5, 0.5, 0.5}}, {0.4, 0.3, 0.0}};
    h2r_WorldState m{};
    m.episode_id = S("ep-0001");
    m.sim_time_ns = 1000000000 + 20000000 * i;
    m.seq = 18446744073709551000ull + i;
    m.scenario = h2r_FACTORY;
    m.seed = 42;
    m.phase = h2r_PHASE_GRASP;
    m.paused = (i == 1);
    m.joints = {2, 2, joints, false};
    m.gripper = {0.25, true, S("cup_red")};
    m.end_effector = {{0.1, 0.2, 0.3}, {0.5, -0.5, 0.5, -0.5}};
    m.bodies = {1, 1, bodies, false};
    m.objects = {1, 1, objects, false};
    m.places = {1, 1, places, false};
    m.plan = {h2r_ACTION_PUSH, S("gear_3"), h2r_GRASP_SIDE, h2r_RELATION_INSIDE, S("bin")};
    nlohmann::json pose = {{"position", Vec(0.5, -0.25, 0.75)}, {"orientation", QuatJ(1, 0, 0, 0)}};
    out.push_back(
        {"h2r/WorldState",
         "h2r::WorldState",
         cdr.ToCdr(&h2r_WorldState_desc, "h2r/WorldState", &m),
         t0 + 20 + 100 * i,
         {{"episode_id", "ep-0001"},
          {"sim_time_ns", m.sim_time_ns},
          {"seq", std::to_string(m.seq)},
          {"scenario", 1},
          {"seed", 42},
          {"phase", 2},
          {"paused", i == 1},
          {"joints",
           {{{"name", "shoulder"}, {"position", 0.5 + i}, {"velocity", -0.25}, {"effort", 1.5}},
            {{"name", "elbow"}, {"position", -1.0}, {"velocity", 0.0}, {"effort", 0.0}}}},
          {"gripper", {{"opening", 0.25}, {"closed", true}, {"held_object", "cup_red"}}},
          {"end_effector",
           {{"position", Vec(0.1, 0.2, 0.3)}, {"orientation", QuatJ(0.5, -0.5, 0.5, -0.5)}}},
          {"bodies",
           {{{"name", "cup_red"},
             {"mesh", "cup.obj"},
             {"color", {{"r", 1.0}, {"g", 0.0}, {"b", 0.0}, {"a", 1.0}}},
             {"scale", Vec(1, 1, 1)},
             {"pose", pose},
             {"label", 7}}}},
          {"objects",
           {{{"id", "cup_red"},
             {"category", "cup"},
             {"color", "red"},
             {"shape", "cylinder"},
             {"size", "small"},
             {"pose", pose},
             {"extents", Vec(0.08, 0.08, 0.1)},
             {"label", 7}}}},
          {"places",
           {{{"id", "table_left"},
             {"kind", "table_area"},
             {"pose", {{"position", Vec(0, 0.5, 0.7)}, {"orientation", QuatJ(0.5, 0.5, 0.5, 0.5)}}},
             {"extents", Vec(0.4, 0.3, 0.0)}}}},
          {"plan",
           {{"action", 1},
            {"target_object", "gear_3"},
            {"grasp", 0},
            {"relation", 4},
            {"target_place", "bin"}}}}});
  }

  // CameraImage: a sequence<octet> (4x3 rgb8) followed by more appendable structs.
  for (int i = 0; i < 2; ++i) {
    uint8_t pixels[36];
    for (int k = 0; k < 36; ++k) pixels[k] = static_cast<uint8_t>(k * 7 + i);
    h2r_CameraImage m{};
    m.episode_id = S("ep-0001");
    m.sim_time_ns = 1000000000 + 33000000 * i;
    m.world_seq = 11 + i;
    m.camera = S("robot");
    m.width = 4;
    m.height = 3;
    m.encoding = S("rgb8");
    m.step = 12;
    m.data = {36, 36, pixels, false};
    m.intrinsics = {500.5, 501.25, 2.0, 1.5, 4, 3};
    m.camera_pose = {{0.0, -0.5, 1.25}, {0.0, 1.0, 0.0, 0.0}};
    std::vector<int> data(pixels, pixels + 36);
    out.push_back(
        {"h2r/CameraImage",
         "h2r::CameraImage",
         cdr.ToCdr(&h2r_CameraImage_desc, "h2r/CameraImage", &m),
         t0 + 50 + 100 * i,
         {{"episode_id", "ep-0001"},
          {"sim_time_ns", m.sim_time_ns},
          {"world_seq", 11 + i},
          {"camera", "robot"},
          {"width", 4},
          {"height", 3},
          {"encoding", "rgb8"},
          {"step", 12},
          {"data", data},
          {"intrinsics",
           {{"fx", 500.5}, {"fy", 501.25}, {"cx", 2.0}, {"cy", 1.5}, {"width", 4}, {"height", 3}}},
          {"camera_pose",
           {{"position", Vec(0.0, -0.5, 1.25)}, {"orientation", QuatJ(0, 1, 0, 0)}}}}});
  }

  // AttentionMap: float sequences (exactly representable values), uint32, strings.
  for (int i = 0; i < 2; ++i) {
    float a1[4] = {0.5f, 0.25f, 0.125f, 0.125f};
    float a2[4] = {0.0f, 1.0f, 0.0f, 0.0f};
    float mistakes[5] = {0.0f, 0.5f, 0.25f, 0.25f, 0.0f};
    float corrections[6] = {0, 0, 1, 0, 0, 0};
    float fused[3] = {-1.5f, 2.0f, 0.0625f};
    char* served[1] = {S("h2r-attention-fusion@0.1")};
    h2r_AttentionMap m{};
    m.episode_id = S("ep-0001");
    m.sim_time_ns = 1550000000 + i;
    m.reminder_wall_ns = 123;
    m.status = h2r_STATUS_OK;
    m.status_detail = S("");
    m.image_sim_time_ns = 1540000000;
    m.image_world_seq = 9;
    m.grid_cols = 2;
    m.grid_rows = 2;
    m.attention1 = {4, 4, a1, false};
    m.attention2 = {4, 4, a2, false};
    m.peak_cell = 1;
    m.mistake_probs = {5, 5, mistakes, false};
    m.correction_probs = {6, 6, corrections, false};
    m.fused = {3, 3, fused, false};
    m.model_version = S("sa2-v1");
    m.served_by = {1, 1, served, false};
    out.push_back({"h2r/AttentionMap",
                   "h2r::AttentionMap",
                   cdr.ToCdr(&h2r_AttentionMap_desc, "h2r/AttentionMap", &m),
                   t0 + 170 + 100 * i,
                   {{"episode_id", "ep-0001"},
                    {"sim_time_ns", m.sim_time_ns},
                    {"reminder_wall_ns", 123},
                    {"status", 0},
                    {"status_detail", ""},
                    {"image_sim_time_ns", 1540000000},
                    {"image_world_seq", 9},
                    {"grid_cols", 2},
                    {"grid_rows", 2},
                    {"attention1", {0.5, 0.25, 0.125, 0.125}},
                    {"attention2", {0.0, 1.0, 0.0, 0.0}},
                    {"peak_cell", 1},
                    {"mistake_probs", {0.0, 0.5, 0.25, 0.25, 0.0}},
                    {"correction_probs", {0, 0, 1, 0, 0, 0}},
                    {"fused", {-1.5, 2.0, 0.0625}},
                    {"model_version", "sa2-v1"},
                    {"served_by", {"h2r-attention-fusion@0.1"}}}});
  }

  std::stable_sort(out.begin(), out.end(), [](const RecordedSample& a, const RecordedSample& b) {
    return a.log_time < b.log_time;
  });
  return out;
}

}  // namespace h2r::recorder::testing
