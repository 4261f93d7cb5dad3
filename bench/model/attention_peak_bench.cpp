// h2r-bench-attention-peak: where the second attention map's peak lands against a dataset's
// focus cells, read four ways, per scenario x mistake and in all. Prints one JSON line.
//   h2r-bench-attention-peak --data DIR [--model FILE]
// The readings: the arg max of attention2 (what the fusion publishes as the peak), the arg max
// of attention2 smoothed over each cell's 3x3 neighbourhood (weights 1, 1/2 edge, 1/4 corner),
// of attention1 x attention2, and of attention1. Also how far, in cells (Chebyshev), an arg
// max that misses lies from the nearest focus cell. An analysis, not a test: docs/notebook.md.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "model/dataset.h"
#include "model/model.h"
#include "model/model_flag.h"

namespace {
int ArgMax(const std::vector<float>& v) {
  return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
}
}  // namespace

int main(int argc, char** argv) {
  using namespace h2r::model;
  CLI::App app{"where the attention peak lands against the focus cells"};
  std::string model_path = h2r::DefaultModelPath(), data;
  app.add_option("--model", model_path, "checkpoint (default: the default model)");
  app.add_option("--data", data, "dataset directory (h2r dataset)")->required();
  CLI11_PARSE(app, argc, argv);
  std::string error;
  const auto model = Model::Load(model_path, &error);
  if (!model) {
    std::cerr << "h2r-bench-attention-peak: " << error << "\n";
    return 1;
  }
  const auto dataset = DatasetReader::Open(data, &error);
  if (!dataset) {
    std::cerr << "h2r-bench-attention-peak: " << error << "\n";
    return 1;
  }
  const int cols = model->arch().GridCols(), rows = model->arch().GridRows();
  struct Count {
    int samples = 0;
    std::array<int, 4> hits{};           // argmax, smoothed, a1 x a2, a1
    std::map<int, int> miss_distance;    // of the argmax's misses
  };
  std::map<std::string, Count> counts;
  std::vector<uint8_t> rgb;
  int done = 0;
  for (const Sample& s : dataset->Samples()) {
    const auto cells = RemapCells(s.focus_cells, s.grid_cols, s.grid_rows, cols, rows);
    if (cells.empty() || !dataset->Frame(s.frame, &rgb, &error)) continue;
    const Fusion f = model->Fuse(model->Encode(s.text),
                                 model->Features(rgb.data(), dataset->FrameWidth(),
                                                 dataset->FrameHeight()));
    if (f.status != h2r::Status::kOk) continue;
    const std::vector<float>& a = f.attention2;
    std::vector<float> smooth(a.size(), 0.0f), product(a.size());
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
            const float w = (dr == 0 && dc == 0) ? 1.0f : (dr == 0 || dc == 0) ? 0.5f : 0.25f;
            smooth[r * cols + c] += w * a[rr * cols + cc];
          }
        }
        product[r * cols + c] = a[r * cols + c] * f.attention1[r * cols + c];
      }
    }
    const auto in_focus = [&](int cell) {
      return std::find(cells.begin(), cells.end(), static_cast<uint32_t>(cell)) != cells.end();
    };
    const std::array<int, 4> peaks = {ArgMax(a), ArgMax(smooth), ArgMax(product),
                                      ArgMax(f.attention1)};
    int distance = 1 << 20;
    for (uint32_t cell : cells) {
      distance = std::min(distance, std::max(std::abs(peaks[0] % cols - int(cell) % cols),
                                             std::abs(peaks[0] / cols - int(cell) / cols)));
    }
    for (const std::string& key :
         {std::string(h2r::Name(s.scenario)) + "/" + std::string(h2r::Name(s.mistake)),
          std::string("all")}) {
      Count& k = counts[key];
      ++k.samples;
      for (size_t i = 0; i < peaks.size(); ++i) k.hits[i] += in_focus(peaks[i]);
      if (!in_focus(peaks[0])) ++k.miss_distance[distance];
    }
    if (++done % 200 == 0) std::cerr << "\rh2r-bench-attention-peak: " << done << " samples";
  }
  std::cerr << "\n";
  std::printf("{");
  bool first = true;
  for (const auto& [key, k] : counts) {
    std::printf("%s\"%s\": {\"samples\": %d, \"argmax\": %.4f, \"smoothed\": %.4f, "
                "\"a1_times_a2\": %.4f, \"attention1\": %.4f, \"argmax_miss_cells_away\": {",
                first ? "" : ", ", key.c_str(), k.samples, k.hits[0] / double(k.samples),
                k.hits[1] / double(k.samples), k.hits[2] / double(k.samples),
                k.hits[3] / double(k.samples));
    bool f2 = true;
    for (const auto& [d, n] : k.miss_distance) {
      std::printf("%s\"%d\": %d", f2 ? "" : ", ", d, n);
      f2 = false;
    }
    std::printf("}}");
    first = false;
  }
  std::printf("}\n");
  return 0;
}
