#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/render/renderer.h"

namespace h2r::render {

std::vector<uint8_t> EncodeImage(const Frame& frame, const std::string& extension,
                                 int jpeg_quality) {
  if (frame.empty() || frame.rgb.size() != static_cast<size_t>(frame.width) * frame.height * 3) {
    return {};
  }
  if (extension != ".png" && extension != ".jpg" && extension != ".jpeg") return {};
  // OpenCV wants BGR.
  const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<int> params;
  if (extension != ".png") params = {cv::IMWRITE_JPEG_QUALITY, std::clamp(jpeg_quality, 0, 100)};
  std::vector<uint8_t> bytes;
  if (!cv::imencode(extension, bgr, bytes, params)) return {};
  return bytes;
}

bool WriteImage(const Frame& frame, const std::string& path, std::string* error) {
  const size_t dot = path.find_last_of('.');
  std::string extension = dot == std::string::npos ? "" : path.substr(dot);
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const std::vector<uint8_t> bytes = EncodeImage(frame, extension);
  if (bytes.empty()) {
    *error = frame.empty() ? path + ": the frame is empty"
                           : path + ": unknown image type '" + extension + "' (use .png or .jpg)";
    return false;
  }
  FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    *error = path + ": cannot open for writing";
    return false;
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) {
    *error = path + ": write failed";
    return false;
  }
  return true;
}

Frame ColorizeLabels(const Frame& frame) {
  Frame out;
  out.width = frame.width;
  out.height = frame.height;
  out.camera = frame.camera;
  out.rgb.resize(frame.labels.size() * 3);
  for (size_t i = 0; i < frame.labels.size(); ++i) {
    const uint16_t label = frame.labels[i];
    if (label == 0) continue;
    // Golden-ratio hues: neighbouring labels get distant colours.
    const double hue = std::fmod(label * 0.618033988749895, 1.0) * 6.0;
    const int sector = static_cast<int>(hue);
    const double f = hue - sector;
    const uint8_t hi = 230, lo = 40;
    const auto mid = static_cast<uint8_t>(lo + (hi - lo) * (sector % 2 == 0 ? f : 1.0 - f));
    const uint8_t rgb[6][3] = {{hi, mid, lo}, {mid, hi, lo}, {lo, hi, mid},
                               {lo, mid, hi}, {mid, lo, hi}, {hi, lo, mid}};
    for (int c = 0; c < 3; ++c) out.rgb[3 * i + c] = rgb[sector % 6][c];
  }
  return out;
}

}  // namespace h2r::render
