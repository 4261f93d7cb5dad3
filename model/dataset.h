// The on-disk dataset of labelled alert moments: one directory holding
//   dataset.json    {"format": "h2r-dataset", "version": 1, "frame_width": W,
//                    "frame_height": H, "frames": N, "images": "images.rgb"}
//   samples.jsonl   one JSON object per line (see Sample and kSampleFields below)
//   images.rgb      N raw RGB8 frames of W x H, back to back (frame i at byte i*W*H*3)
// Raw frames at one fixed size make 12,000 samples a 147 MB file at 64x64 that is written and
// read at disk speed, with no codec in the loop.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "interfaces/messages.h"

namespace h2r::model {

// One labelled sample: the camera frame at the alert, the reminder, and what was wrong.
// A samples.jsonl line:
//   {"id": "k-000017", "text": "no, the blue one on the left", "scenario": "kitchen",
//    "mistake": "wrong_region", "grid": [8, 8], "focus_cells": [19, 20, 27],
//    "target_cells": [22, 23],
//    "correction": {"kind": "retarget", "action": "grasp", "target_object": "cup_2",
//                   "grasp": "side", "relation": "right_of", "target_place": ""},
//    "family": "retarget-colour-3", "split": "train", "frame": 17}
struct Sample {
  std::string id;
  std::string text;
  Scenario scenario = Scenario::kKitchen;
  Mistake mistake = Mistake::kNone;
  int grid_cols = 8, grid_rows = 8;     // grid the focus cells index (row-major, row 0 on top)
  std::vector<uint32_t> focus_cells;    // where the human looked
  std::vector<uint32_t> target_cells;   // where the correction acts (the object meant for a
                                        // wrong region); empty: not labelled
  Correction correction;                // what the robot should do
  std::string family;                   // reminder paraphrase family (for held-out splits)
  std::string split = "train";          // "train", "val" or "test"
  // The frame, RGB8, width*height*3 bytes. DatasetWriter resizes to the dataset's frame size;
  // DatasetReader::Samples() leaves rgb empty (use Frame()).
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  int64_t frame = -1;                   // frame index in images.rgb (set by reader/writer)
};

class DatasetWriter final {
 public:
  struct Options {
    int frame_width = 64;   // every frame is resized (box filter) to this size
    int frame_height = 64;
  };
  // Creates `dir` (and parents) and starts samples.jsonl and images.rgb, replacing old ones.
  static std::unique_ptr<DatasetWriter> Open(const std::string& dir, const Options& options,
                                             std::string* error);
  // Appends one sample and its frame. False (with error) on bad sample data or I/O failure.
  bool Add(const Sample& sample, std::string* error);
  // Flushes and writes dataset.json. Called by the destructor if not called before.
  bool Close(std::string* error);
  ~DatasetWriter();
  int64_t Count() const { return count_; }

 private:
  DatasetWriter() = default;
  struct Files;
  std::string dir_;
  Options options_;
  std::unique_ptr<Files> files_;
  int64_t count_ = 0;
  bool closed_ = false;
};

class DatasetReader final {
 public:
  // Reads dataset.json and samples.jsonl and checks them against images.rgb. Errors name the
  // file, line and field, e.g. "samples.jsonl line 17: field \"mistake\": unknown value \"x\"".
  static std::unique_ptr<DatasetReader> Open(const std::string& dir, std::string* error);
  ~DatasetReader();

  const std::vector<Sample>& Samples() const { return samples_; }
  int FrameWidth() const { return frame_width_; }
  int FrameHeight() const { return frame_height_; }
  // Copies frame `index` (FrameWidth*FrameHeight*3 bytes) into *rgb. Thread-safe.
  bool Frame(int64_t index, std::vector<uint8_t>* rgb, std::string* error) const;
  // All frames in one buffer (frames * W * H * 3 bytes), read in one pass.
  bool AllFrames(std::vector<uint8_t>* rgb, std::string* error) const;

 private:
  DatasetReader() = default;
  std::string dir_;
  int frame_width_ = 0, frame_height_ = 0;
  int64_t frames_ = 0;
  int fd_ = -1;
  std::vector<Sample> samples_;
};

// Cells of a (to_cols x to_rows) grid that overlap any of `cells` of a (from_cols x from_rows)
// grid over the same image; identity when the grids are equal. Sorted, unique.
std::vector<uint32_t> RemapCells(const std::vector<uint32_t>& cells, int from_cols,
                                 int from_rows, int to_cols, int to_rows);

}  // namespace h2r::model
