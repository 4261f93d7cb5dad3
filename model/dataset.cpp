#include "model/dataset.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "model/network.h"

namespace h2r::model {
namespace {

using nlohmann::json;
constexpr int kFormatVersion = 1;

template <typename E>
std::string EnumName(E v) {
  return std::string(Name(v));
}

// Reads one enum field; on failure writes "field \"name\": ..." into *error.
template <typename E>
bool ReadEnum(const json& j, const char* field, E* out, std::string* error) {
  if (!j.contains(field)) {
    *error = std::string("missing field \"") + field + "\"";
    return false;
  }
  if (!j[field].is_string()) {
    *error = std::string("field \"") + field + "\": expected a string";
    return false;
  }
  const auto v = Parse<E>(j[field].get<std::string>());
  if (!v) {
    *error = std::string("field \"") + field + "\": unknown value \"" +
             j[field].get<std::string>() + "\"";
    return false;
  }
  *out = *v;
  return true;
}

bool ReadString(const json& j, const char* field, std::string* out, std::string* error,
                bool required = true) {
  if (!j.contains(field)) {
    if (!required) return true;
    *error = std::string("missing field \"") + field + "\"";
    return false;
  }
  if (!j[field].is_string()) {
    *error = std::string("field \"") + field + "\": expected a string";
    return false;
  }
  *out = j[field].get<std::string>();
  return true;
}

bool ParseSample(const json& j, Sample* s, std::string* error) {
  if (!j.is_object()) {
    *error = "expected a JSON object";
    return false;
  }
  if (!ReadString(j, "id", &s->id, error) || !ReadString(j, "text", &s->text, error) ||
      !ReadEnum(j, "scenario", &s->scenario, error) ||
      !ReadEnum(j, "mistake", &s->mistake, error) ||
      !ReadString(j, "family", &s->family, error, false) ||
      !ReadString(j, "split", &s->split, error, false)) {
    return false;
  }
  if (!j.contains("grid") || !j["grid"].is_array() || j["grid"].size() != 2 ||
      !j["grid"][0].is_number_integer() || !j["grid"][1].is_number_integer()) {
    *error = "field \"grid\": expected [cols, rows]";
    return false;
  }
  s->grid_cols = j["grid"][0].get<int>();
  s->grid_rows = j["grid"][1].get<int>();
  if (s->grid_cols < 1 || s->grid_rows < 1 || s->grid_cols > 1024 || s->grid_rows > 1024) {
    *error = "field \"grid\": sizes must be in [1, 1024]";
    return false;
  }
  if (!j.contains("focus_cells") || !j["focus_cells"].is_array()) {
    *error = "field \"focus_cells\": expected an array of cell indices";
    return false;
  }
  // Cell lists: focus_cells required, target_cells optional (datasets before it had none).
  auto read_cells = [&](const char* field, std::vector<uint32_t>* cells) {
    cells->clear();
    if (!j.contains(field)) return true;
    if (!j[field].is_array()) {
      *error = std::string("field \"") + field + "\": expected an array of cell indices";
      return false;
    }
    for (const auto& c : j[field]) {
      if (!c.is_number_unsigned() || c.get<uint64_t>() >= uint64_t(s->grid_cols) * s->grid_rows) {
        *error = std::string("field \"") + field + "\": " + c.dump() + " is not a cell of the " +
                 std::to_string(s->grid_cols) + "x" + std::to_string(s->grid_rows) + " grid";
        return false;
      }
      cells->push_back(c.get<uint32_t>());
    }
    return true;
  };
  if (!read_cells("focus_cells", &s->focus_cells) ||
      !read_cells("target_cells", &s->target_cells)) {
    return false;
  }
  if (!j.contains("correction") || !j["correction"].is_object()) {
    *error = "field \"correction\": expected an object";
    return false;
  }
  const json& c = j["correction"];
  std::string sub;
  if (!ReadEnum(c, "kind", &s->correction.kind, &sub) ||
      !ReadEnum(c, "action", &s->correction.action, &sub) ||
      !ReadEnum(c, "grasp", &s->correction.grasp, &sub) ||
      !ReadEnum(c, "relation", &s->correction.relation, &sub) ||
      !ReadString(c, "target_object", &s->correction.target_object, &sub, false) ||
      !ReadString(c, "target_place", &s->correction.target_place, &sub, false)) {
    *error = "correction: " + sub;
    return false;
  }
  if (!j.contains("frame") || !j["frame"].is_number_unsigned()) {
    *error = "field \"frame\": expected a frame index";
    return false;
  }
  s->frame = j["frame"].get<int64_t>();
  return true;
}

}  // namespace

std::vector<uint32_t> RemapCells(const std::vector<uint32_t>& cells, int from_cols,
                                 int from_rows, int to_cols, int to_rows) {
  std::set<uint32_t> out;
  for (uint32_t cell : cells) {
    const int c = static_cast<int>(cell) % from_cols, r = static_cast<int>(cell) / from_cols;
    // The source cell covers [c/fc, (c+1)/fc) x [r/fr, (r+1)/fr) of the image; every target
    // cell whose interior meets it is kept.
    const int c0 = c * to_cols / from_cols, c1 = ((c + 1) * to_cols - 1) / from_cols;
    const int r0 = r * to_rows / from_rows, r1 = ((r + 1) * to_rows - 1) / from_rows;
    for (int rr = r0; rr <= r1; ++rr) {
      for (int cc = c0; cc <= c1; ++cc) out.insert(static_cast<uint32_t>(rr * to_cols + cc));
    }
  }
  return {out.begin(), out.end()};
}

// ---- Writer -------------------------------------------------------------------------------

struct DatasetWriter::Files {
  std::ofstream samples;
  std::ofstream images;
};

std::unique_ptr<DatasetWriter> DatasetWriter::Open(const std::string& dir, const Options& options,
                                                   std::string* error) {
  if (options.frame_width < 1 || options.frame_height < 1 || options.frame_width > 4096 ||
      options.frame_height > 4096) {
    *error = "dataset frame size must be in [1, 4096]";
    return nullptr;
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    *error = dir + ": cannot create directory: " + ec.message();
    return nullptr;
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter());
  w->dir_ = dir;
  w->options_ = options;
  w->files_ = std::make_unique<Files>();
  w->files_->samples.open(dir + "/samples.jsonl", std::ios::binary | std::ios::trunc);
  w->files_->images.open(dir + "/images.rgb", std::ios::binary | std::ios::trunc);
  if (!w->files_->samples || !w->files_->images) {
    *error = dir + ": cannot write samples.jsonl / images.rgb";
    return nullptr;
  }
  std::filesystem::remove(dir + "/dataset.json", ec);
  return w;
}

bool DatasetWriter::Add(const Sample& s, std::string* error) {
  if (closed_) {
    *error = "dataset writer is closed";
    return false;
  }
  if (s.width < 1 || s.height < 1 ||
      s.rgb.size() != static_cast<size_t>(s.width) * s.height * 3) {
    *error = "sample " + s.id + ": rgb holds " + std::to_string(s.rgb.size()) +
             " bytes, expected width*height*3 = " + std::to_string(size_t(s.width) * s.height * 3);
    return false;
  }
  for (const auto* cells : {&s.focus_cells, &s.target_cells}) {
    for (uint32_t c : *cells) {
      if (s.grid_cols < 1 || s.grid_rows < 1 || c >= uint32_t(s.grid_cols * s.grid_rows)) {
        *error = "sample " + s.id + ": " + (cells == &s.focus_cells ? "focus" : "target") +
                 " cell " + std::to_string(c) + " is outside the grid";
        return false;
      }
    }
  }
  // Frame, resized to the dataset size.
  std::vector<uint8_t> frame;
  ResizeRgb(s.rgb.data(), s.width, s.height, options_.frame_width, options_.frame_height, &frame);
  files_->images.write(reinterpret_cast<const char*>(frame.data()),
                       static_cast<std::streamsize>(frame.size()));
  json j = {{"id", s.id},
            {"text", s.text},
            {"scenario", EnumName(s.scenario)},
            {"mistake", EnumName(s.mistake)},
            {"grid", {s.grid_cols, s.grid_rows}},
            {"focus_cells", s.focus_cells},
            {"target_cells", s.target_cells},
            {"correction",
             {{"kind", EnumName(s.correction.kind)},
              {"action", EnumName(s.correction.action)},
              {"target_object", s.correction.target_object},
              {"grasp", EnumName(s.correction.grasp)},
              {"relation", EnumName(s.correction.relation)},
              {"target_place", s.correction.target_place}}},
            {"family", s.family},
            {"split", s.split},
            {"frame", count_}};
  files_->samples << j.dump(-1, ' ', false, json::error_handler_t::replace) << '\n';
  if (!files_->samples || !files_->images) {
    *error = dir_ + ": write failed";
    return false;
  }
  ++count_;
  return true;
}

bool DatasetWriter::Close(std::string* error) {
  if (closed_) return true;
  closed_ = true;
  files_->samples.close();
  files_->images.close();
  const json info = {{"format", "h2r-dataset"},       {"version", kFormatVersion},
                     {"frame_width", options_.frame_width}, {"frame_height", options_.frame_height},
                     {"frames", count_},               {"images", "images.rgb"}};
  std::ofstream out(dir_ + "/dataset.json", std::ios::trunc);
  out << info.dump(2) << '\n';
  if (!out || files_->samples.fail() || files_->images.fail()) {
    if (error) *error = dir_ + ": failed to finish the dataset files";
    return false;
  }
  return true;
}

DatasetWriter::~DatasetWriter() {
  std::string ignored;
  Close(&ignored);
}

// ---- Reader -------------------------------------------------------------------------------

DatasetReader::~DatasetReader() {
  if (fd_ >= 0) close(fd_);
}

std::unique_ptr<DatasetReader> DatasetReader::Open(const std::string& dir, std::string* error) {
  std::unique_ptr<DatasetReader> r(new DatasetReader());
  r->dir_ = dir;
  // dataset.json
  std::ifstream info_in(dir + "/dataset.json");
  if (!info_in) {
    *error = dir + "/dataset.json: cannot open (not a dataset directory?)";
    return nullptr;
  }
  json info = json::parse(info_in, nullptr, false);
  if (info.is_discarded() || !info.is_object()) {
    *error = dir + "/dataset.json: not valid JSON";
    return nullptr;
  }
  if (info.value("format", "") != "h2r-dataset") {
    *error = dir + "/dataset.json: field \"format\": expected \"h2r-dataset\"";
    return nullptr;
  }
  if (!info.contains("version") || !info["version"].is_number_integer() ||
      info["version"].get<int>() != kFormatVersion) {
    *error = dir + "/dataset.json: field \"version\": expected " + std::to_string(kFormatVersion) +
             ", found " + (info.contains("version") ? info["version"].dump() : "nothing");
    return nullptr;
  }
  for (const char* f : {"frame_width", "frame_height", "frames"}) {
    if (!info.contains(f) || !info[f].is_number_unsigned()) {
      *error = dir + "/dataset.json: field \"" + f + "\": expected a non-negative integer";
      return nullptr;
    }
  }
  r->frame_width_ = info["frame_width"].get<int>();
  r->frame_height_ = info["frame_height"].get<int>();
  r->frames_ = info["frames"].get<int64_t>();
  const std::string images = dir + "/" + info.value("images", "images.rgb");
  r->fd_ = open(images.c_str(), O_RDONLY | O_CLOEXEC);
  if (r->fd_ < 0) {
    *error = images + ": cannot open";
    return nullptr;
  }
  const int64_t frame_bytes = int64_t(r->frame_width_) * r->frame_height_ * 3;
  const off_t size = lseek(r->fd_, 0, SEEK_END);
  if (size != r->frames_ * frame_bytes) {
    *error = images + ": " + std::to_string(size) + " bytes, expected frames*W*H*3 = " +
             std::to_string(r->frames_ * frame_bytes);
    return nullptr;
  }
  // samples.jsonl
  std::ifstream in(dir + "/samples.jsonl");
  if (!in) {
    *error = dir + "/samples.jsonl: cannot open";
    return nullptr;
  }
  std::string line;
  for (int64_t line_no = 1; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    json j = json::parse(line, nullptr, false);
    Sample s;
    std::string why;
    if (j.is_discarded()) {
      why = "not valid JSON";
    } else if (ParseSample(j, &s, &why) && (s.frame < 0 || s.frame >= r->frames_)) {
      why = "field \"frame\": " + std::to_string(s.frame) + " is beyond the " +
            std::to_string(r->frames_) + " frames";
    }
    if (!why.empty()) {
      *error = dir + "/samples.jsonl line " + std::to_string(line_no) + ": " + why;
      return nullptr;
    }
    s.width = r->frame_width_;
    s.height = r->frame_height_;
    r->samples_.push_back(std::move(s));
  }
  return r;
}

bool DatasetReader::Frame(int64_t index, std::vector<uint8_t>* rgb, std::string* error) const {
  const int64_t bytes = int64_t(frame_width_) * frame_height_ * 3;
  if (index < 0 || index >= frames_) {
    *error = "frame " + std::to_string(index) + " is outside [0, " + std::to_string(frames_) + ")";
    return false;
  }
  rgb->resize(static_cast<size_t>(bytes));
  if (pread(fd_, rgb->data(), static_cast<size_t>(bytes), static_cast<off_t>(index * bytes)) !=
      bytes) {
    *error = dir_ + "/images.rgb: short read at frame " + std::to_string(index);
    return false;
  }
  return true;
}

bool DatasetReader::AllFrames(std::vector<uint8_t>* rgb, std::string* error) const {
  const int64_t total = int64_t(frame_width_) * frame_height_ * 3 * frames_;
  rgb->resize(static_cast<size_t>(total));
  for (int64_t done = 0; done < total;) {
    const ssize_t n = pread(fd_, rgb->data() + done, static_cast<size_t>(total - done),
                            static_cast<off_t>(done));
    if (n <= 0) {
      *error = dir_ + "/images.rgb: short read at byte " + std::to_string(done);
      return false;
    }
    done += n;
  }
  return true;
}

}  // namespace h2r::model
