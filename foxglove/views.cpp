#include "views.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cdr.h"

extern "C" const char kFoxgloveIdlText[];  // generated from interfaces/foxglove.idl by CMake

namespace h2r::foxglove {

std::string_view IdlText() { return kFoxgloveIdlText; }

std::string CameraTopic(std::string_view camera) {
  return "foxglove/camera/" + std::string(camera);
}

namespace {

// --- field writers, in foxglove.idl's field order ----------------------------------------------

void PutTime(CdrWriter& w, int64_t ns) {
  const int64_t t = std::max<int64_t>(ns, 0);
  w.U32(static_cast<uint32_t>(t / 1'000'000'000));
  w.U32(static_cast<uint32_t>(t % 1'000'000'000));
}
void PutVector3(CdrWriter& w, double x, double y, double z) {
  w.F64(x);
  w.F64(y);
  w.F64(z);
}
void PutPose(CdrWriter& w, const Pose& p) {
  PutVector3(w, p.position.x, p.position.y, p.position.z);
  // foxglove::Quaternion is x, y, z, w; h2r::Quat is w, x, y, z.
  w.F64(p.orientation.x);
  w.F64(p.orientation.y);
  w.F64(p.orientation.z);
  w.F64(p.orientation.w);
}
struct Rgb {
  double r, g, b, a;
};
void PutColor(CdrWriter& w, const Rgb& c) {
  w.F64(c.r);
  w.F64(c.g);
  w.F64(c.b);
  w.F64(c.a);
}

// One SceneEntity with the given primitives; every other primitive list empty.
struct Entity {
  std::string id;
  std::vector<std::pair<std::string, std::string>> metadata;
  struct Box {
    Pose pose;
    Vec3 size;
    Rgb color;
  };
  std::vector<Box> cubes, spheres;
  struct Arrow {
    Pose pose;
    double length;
    Rgb color;
  };
  std::vector<Arrow> arrows;
  std::vector<Vec3> line;  // one line strip
  Rgb line_color{0, 0, 0, 1};
  struct Text {
    Pose pose;
    std::string text;
  };
  std::vector<Text> texts;
};

void PutEntity(CdrWriter& w, int64_t ns, const Entity& e) {
  PutTime(w, ns);
  w.String("world");  // frame_id
  w.String(e.id);
  w.I32(0);  // lifetime: until replaced or deleted
  w.U32(0);
  w.Bool(false);  // frame_locked
  w.U32(static_cast<uint32_t>(e.metadata.size()));
  for (const auto& [k, v] : e.metadata) {
    w.String(k);
    w.String(v);
  }
  w.U32(static_cast<uint32_t>(e.arrows.size()));
  for (const auto& a : e.arrows) {
    PutPose(w, a.pose);
    w.F64(a.length * 0.7);   // shaft_length
    w.F64(a.length * 0.08);  // shaft_diameter
    w.F64(a.length * 0.3);   // head_length
    w.F64(a.length * 0.18);  // head_diameter
    PutColor(w, a.color);
  }
  w.U32(static_cast<uint32_t>(e.cubes.size()));
  for (const auto& c : e.cubes) {
    PutPose(w, c.pose);
    PutVector3(w, c.size.x, c.size.y, c.size.z);
    PutColor(w, c.color);
  }
  w.U32(static_cast<uint32_t>(e.spheres.size()));
  for (const auto& s : e.spheres) {
    PutPose(w, s.pose);
    PutVector3(w, s.size.x, s.size.y, s.size.z);
    PutColor(w, s.color);
  }
  w.U32(0);  // cylinders
  w.U32(e.line.empty() ? 0 : 1);
  if (!e.line.empty()) {
    w.U32(0);  // LINE_STRIP
    PutPose(w, Pose{});
    w.F64(0.02);    // thickness, metres
    w.Bool(false);  // scale_invariant
    w.U32(static_cast<uint32_t>(e.line.size()));
    for (const Vec3& p : e.line) PutVector3(w, p.x, p.y, p.z);
    PutColor(w, e.line_color);
    w.U32(0);  // colors
    w.U32(0);  // indices
  }
  w.U32(0);  // triangles
  w.U32(static_cast<uint32_t>(e.texts.size()));
  for (const auto& t : e.texts) {
    PutPose(w, t.pose);
    w.Bool(true);  // billboard
    w.F64(14.0);   // font_size, pixels when scale_invariant
    w.Bool(true);  // scale_invariant
    PutColor(w, {1, 1, 1, 1});
    w.String(t.text);
  }
  w.U32(0);  // models
}

Rgb BodyColor(const WorldState& world, const std::string& name, Rgb fallback) {
  for (const BodyState& b : world.bodies) {
    if (b.name == name) return {b.color.r, b.color.g, b.color.b, 1.0};
  }
  return fallback;
}

bool IsArmLink(const BodyState& b) { return b.mesh.rfind("jaco_", 0) == 0; }

// The frame's pixels as RGB (decoding a JPEG frame), possibly pointing into image.data. False
// for what cannot be read.
bool ToRgb(const CameraImage& image, cv::Mat* rgb) {
  if (image.encoding == "rgb8") {
    const size_t step = image.step != 0 ? image.step : image.width * 3u;
    if (image.width == 0 || image.height == 0 || step < image.width * 3u ||
        image.data.size() < step * image.height) {
      return false;
    }
    cv::Mat view(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC3,
                 const_cast<uint8_t*>(image.data.data()), step);
    // Rows without padding are used where they lie (no copy; *rgb lives no longer than image).
    *rgb = view.isContinuous() ? view : view.clone();
    return true;
  }
  if (image.encoding == "jpeg") {
    cv::Mat bgr = cv::imdecode(image.data, cv::IMREAD_COLOR);
    if (bgr.empty()) return false;
    cv::cvtColor(bgr, *rgb, cv::COLOR_BGR2RGB);
    return true;
  }
  return false;
}

std::vector<uint8_t> Jpeg(const cv::Mat& rgb, int quality) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> out;
  cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, quality});
  return out;
}

// The heat of a grid (rows x cols, any scale) over an RGB frame, as a JPEG.
std::vector<uint8_t> HeatOver(const cv::Mat& rgb, const std::vector<float>& grid, uint32_t rows,
                              uint32_t cols, double opacity, int quality) {
  cv::Mat g(static_cast<int>(rows), static_cast<int>(cols), CV_32F);
  std::copy(grid.begin(), grid.end(), g.ptr<float>());
  double lo, hi;
  cv::minMaxLoc(g, &lo, &hi);
  cv::Mat norm;
  g.convertTo(norm, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0.0,
              hi > lo ? -lo * 255.0 / (hi - lo) : 0);
  cv::Mat big, heat_bgr, heat;
  cv::resize(norm, big, rgb.size(), 0, 0, cv::INTER_LINEAR);
  cv::applyColorMap(big, heat_bgr, cv::COLORMAP_JET);
  cv::cvtColor(heat_bgr, heat, cv::COLOR_BGR2RGB);
  cv::Mat blend;
  cv::addWeighted(rgb, 1.0 - opacity, heat, opacity, 0.0, blend);
  return Jpeg(blend, quality);
}

}  // namespace

std::vector<uint8_t> EncodeCompressedImage(int64_t sim_time_ns, std::string_view frame_id,
                                           std::span<const uint8_t> data, std::string_view format) {
  CdrWriter w;
  PutTime(w, sim_time_ns);
  w.String(frame_id);
  w.Bytes(data);
  w.String(format);
  return std::move(w).Finish();
}

std::vector<uint8_t> EncodeSceneUpdate(const WorldState& world) {
  std::vector<Entity> entities;
  // Objects: boxes of their extents, in their own colour, named.
  for (const ObjectInfo& o : world.objects) {
    Entity e;
    e.id = "object/" + o.id;
    e.metadata = {
        {"category", o.category}, {"color", o.color}, {"shape", o.shape}, {"size", o.size}};
    e.cubes.push_back({o.pose, o.extents, BodyColor(world, o.id, {0.7, 0.7, 0.7, 1.0})});
    Pose label = o.pose;
    label.position.z += o.extents.z * 0.5 + 0.04;
    e.texts.push_back({label, o.id});
    entities.push_back(std::move(e));
  }
  // Places: translucent boxes, named.
  for (const PlaceInfo& p : world.places) {
    Entity e;
    e.id = "place/" + p.id;
    e.metadata = {{"kind", p.kind}};
    e.cubes.push_back({p.pose, p.extents, {0.3, 0.6, 1.0, 0.25}});
    Pose label = p.pose;
    label.position.z += p.extents.z * 0.5 + 0.02;
    e.texts.push_back({label, p.id});
    entities.push_back(std::move(e));
  }
  // The arm: a sphere per link, a line through them, the end effector as an arrow along its z.
  Entity arm;
  arm.id = "arm";
  arm.line_color = {0.95, 0.8, 0.2, 1.0};
  for (const BodyState& b : world.bodies) {
    if (!IsArmLink(b)) continue;
    arm.spheres.push_back({b.pose, {0.07, 0.07, 0.07}, {b.color.r, b.color.g, b.color.b, 1.0}});
    arm.line.push_back(b.pose.position);
    arm.metadata.emplace_back(b.name, b.mesh);
  }
  {
    // The arrow primitive points along its pose's +x: turn the gripper's z onto x.
    const Quat& q = world.end_effector.orientation;
    const Quat turn{std::sqrt(0.5), 0, -std::sqrt(0.5), 0};  // -90 deg about y: x -> z
    const Quat r{q.w * turn.w - q.x * turn.x - q.y * turn.y - q.z * turn.z,
                 q.w * turn.x + q.x * turn.w + q.y * turn.z - q.z * turn.y,
                 q.w * turn.y - q.x * turn.z + q.y * turn.w + q.z * turn.x,
                 q.w * turn.z + q.x * turn.y - q.y * turn.x + q.z * turn.w};
    Pose p{world.end_effector.position, r};
    arm.arrows.push_back(
        {p, 0.12, world.gripper.closed ? Rgb{1, 0.2, 0.2, 1} : Rgb{0.2, 1, 0.2, 1}});
  }
  arm.metadata.emplace_back("held_object", world.gripper.held_object);
  entities.push_back(std::move(arm));

  CdrWriter w;
  // Everything before is replaced: one deletion of ALL, then this state's entities.
  w.U32(1);
  PutTime(w, world.sim_time_ns);
  w.U32(1);  // ALL
  w.String("");
  w.U32(static_cast<uint32_t>(entities.size()));
  for (const Entity& e : entities) PutEntity(w, world.sim_time_ns, e);
  return std::move(w).Finish();
}

std::vector<ViewMessage> Views::OnCameraImage(const CameraImage& image) {
  std::vector<ViewMessage> out;
  cv::Mat rgb;
  if (!ToRgb(image, &rgb)) return out;
  const std::string frame_id = image.camera + "_camera";
  ViewMessage m{
      CameraTopic(image.camera), kCompressedImage, image.episode_id, image.sim_time_ns, {}};
  if (image.encoding == "jpeg") {
    m.cdr = EncodeCompressedImage(image.sim_time_ns, frame_id, image.data, "jpeg");
  } else {
    m.cdr =
        EncodeCompressedImage(image.sim_time_ns, frame_id, Jpeg(rgb, config_.jpeg_quality), "jpeg");
  }
  out.push_back(std::move(m));
  if (image.camera == "robot" && config_.frames_kept > 0) {
    size_t kept = 0;
    for (const Frame& f : frames_) kept += f.episode_id == image.episode_id;
    if (kept >= config_.frames_kept) {
      auto oldest = std::find_if(frames_.begin(), frames_.end(),
                                 [&](const Frame& f) { return f.episode_id == image.episode_id; });
      frames_.erase(oldest);
    }
    Frame f{image.episode_id, image.world_seq, image.sim_time_ns, image.width, image.height, {}};
    f.width = static_cast<uint32_t>(rgb.cols);
    f.height = static_cast<uint32_t>(rgb.rows);
    f.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
    frames_.push_back(std::move(f));
    // A map that came first and waits for this frame.
    for (auto it = waiting_.begin(); it != waiting_.end();) {
      if (it->episode_id == image.episode_id && it->image_world_seq == image.world_seq) {
        for (ViewMessage& v : AttentionViews(*it, frames_.back())) out.push_back(std::move(v));
        it = waiting_.erase(it);
      } else {
        ++it;
      }
    }
  }
  return out;
}

std::vector<ViewMessage> Views::OnWorldState(const WorldState& world) {
  auto clock = std::find_if(scene_clocks_.begin(), scene_clocks_.end(),
                            [&](const SceneClock& c) { return c.episode_id == world.episode_id; });
  if (clock == scene_clocks_.end()) {
    // The scene's schedule outlives the episode's outcome (a state may come after it), so
    // that the same messages in the same order always give the same scenes; the oldest
    // episodes' schedules go.
    if (scene_clocks_.size() >= kSceneClocksKept) scene_clocks_.erase(scene_clocks_.begin());
    scene_clocks_.push_back({world.episode_id, world.sim_time_ns});
    clock = scene_clocks_.end() - 1;
  }
  if (world.sim_time_ns < clock->next_ns) return {};
  const auto period = static_cast<int64_t>(1e9 / std::max(config_.scene_rate_hz, 1e-3));
  clock->next_ns = world.sim_time_ns + period;
  std::vector<ViewMessage> out;
  out.push_back(
      {kSceneTopic, kSceneUpdate, world.episode_id, world.sim_time_ns, EncodeSceneUpdate(world)});
  return out;
}

bool Views::SceneDue(std::string_view episode_id, int64_t sim_time_ns) const {
  const auto clock = std::find_if(scene_clocks_.begin(), scene_clocks_.end(),
                                  [&](const SceneClock& c) { return c.episode_id == episode_id; });
  return clock == scene_clocks_.end() || sim_time_ns >= clock->next_ns;
}

std::vector<ViewMessage> Views::OnAttentionMap(const AttentionMap& map) {
  std::vector<ViewMessage> out;
  const size_t cells = static_cast<size_t>(map.grid_rows) * map.grid_cols;
  if (map.status != Status::kOk || cells == 0 || map.attention2.size() != cells) return out;
  auto frame = std::find_if(frames_.rbegin(), frames_.rend(), [&](const Frame& f) {
    return f.episode_id == map.episode_id && f.world_seq == map.image_world_seq;
  });
  if (frame != frames_.rend()) return AttentionViews(map, *frame);
  // Not kept: gone (older than every frame kept of the episode), or not come yet.
  const bool gone = std::any_of(frames_.begin(), frames_.end(), [&](const Frame& f) {
    return f.episode_id == map.episode_id && f.world_seq > map.image_world_seq;
  });
  constexpr size_t kWaitingKept = 64;
  if (gone || config_.frames_kept == 0 || waiting_.size() >= kWaitingKept) {
    ++attention_without_frame_;
  } else {
    waiting_.push_back(map);
  }
  return out;
}

std::vector<ViewMessage> Views::AttentionViews(const AttentionMap& map, const Frame& frame) const {
  std::vector<ViewMessage> out;
  const size_t cells = static_cast<size_t>(map.grid_rows) * map.grid_cols;
  const cv::Mat rgb(static_cast<int>(frame.height), static_cast<int>(frame.width), CV_8UC3,
                    const_cast<uint8_t*>(frame.rgb.data()));
  auto view = [&](const char* topic, const std::vector<float>& grid, const char* frame_id) {
    out.push_back({topic, kCompressedImage, map.episode_id, map.sim_time_ns,
                   EncodeCompressedImage(map.sim_time_ns, frame_id,
                                         HeatOver(rgb, grid, map.grid_rows, map.grid_cols,
                                                  config_.heat_opacity, config_.jpeg_quality),
                                         "jpeg")});
  };
  view(kAttentionSecondTopic, map.attention2, "robot_camera");
  if (map.target_attention.size() == cells) {
    view(kAttentionTargetTopic, map.target_attention, "robot_camera");
  }
  return out;
}

void Views::Forget(const std::string& episode_id) {
  std::erase_if(frames_, [&](const Frame& f) { return f.episode_id == episode_id; });
  attention_without_frame_ += std::erase_if(
      waiting_, [&](const AttentionMap& m) { return m.episode_id == episode_id; });
}

}  // namespace h2r::foxglove
