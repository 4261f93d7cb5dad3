// h2r-bench-frames-digest: one line per camera frame, segmentation image and camera view of
// recordings, `<episode_id> <topic> <sim_time_ns> <FNV-1a 64 of the CDR bytes>`, sorted, so that
// two studies of the same seed can be compared frame by frame (`diff`, or `comm -3`): a change
// that claims to leave the pixels alone must leave these lines alone. The bytes hashed hold no
// wall-clock stamp (CameraImage and SegmentationImage carry sim time only; so does the view).
//
//   h2r-bench-frames-digest A/recordings/*.mcap > a.txt
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "bus/cdr_peek.h"
#include "mcap/reader.h"

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << "usage: h2r-bench-frames-digest FILE.mcap...\n"
                 "prints <episode_id> <topic> <sim_time_ns> <fnv1a64> for every h2r/CameraImage,\n"
                 "h2r/SegmentationImage and foxglove/camera/robot message, sorted\n";
    return argc < 2 ? 2 : 0;
  }
  const std::set<std::string> topics = {"h2r/CameraImage", "h2r/SegmentationImage",
                                        "foxglove/camera/robot"};
  std::vector<std::string> lines;
  int failed = 0;
  for (int i = 1; i < argc; ++i) {
    auto reader = h2r::mcap::Reader::Open(argv[i]);
    if (!reader.ok()) {
      std::cerr << argv[i] << ": " << reader.status().message() << "\n";
      ++failed;
      continue;
    }
    const std::string file = argv[i];
    const std::string episode = file.substr(file.find_last_of('/') + 1);
    const h2r::mcap::Status st =
        reader.value()->ForEachMessage([&](const h2r::mcap::MessageView& v) {
          if (!topics.contains(v.channel.topic)) return;
          uint64_t h = 1469598103934665603ull;
          for (uint8_t b : v.message.data) h = (h ^ b) * 1099511628211ull;
          // The view (foxglove CompressedImage) starts with its sim-time stamp, not an episode.
          int64_t t = static_cast<int64_t>(v.message.publish_time);
          if (v.channel.topic.rfind("h2r/", 0) == 0) {
            if (auto stamp = h2r::bus::PeekStamp(v.message.data)) t = stamp->sim_time_ns;
          } else if (v.message.data.size() >= 12) {
            uint32_t sec, nsec;
            std::memcpy(&sec, v.message.data.data() + 4, 4);
            std::memcpy(&nsec, v.message.data.data() + 8, 4);
            t = static_cast<int64_t>(sec) * 1'000'000'000 + nsec;
          }
          char line[512];
          std::snprintf(line, sizeof line, "%s %s %lld %016llx", episode.c_str(),
                        v.channel.topic.c_str(), static_cast<long long>(t),
                        static_cast<unsigned long long>(h));
          lines.push_back(line);
        });
    if (!st.ok()) {
      std::cerr << argv[i] << ": " << st.message() << "\n";
      ++failed;
    }
  }
  std::sort(lines.begin(), lines.end());
  for (const std::string& l : lines) std::cout << l << "\n";
  return failed == 0 ? 0 : 1;
}
