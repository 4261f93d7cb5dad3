// Where the simulator's assets (meshes/*.obj + .mtl) live.
#pragma once

#include <string>

namespace h2r::sim {

// $H2R_ASSET_DIR when set and non-empty, else the source tree's sim/assets (compiled in).
std::string AssetDir();
// AssetDir() + "/meshes/" + file.
std::string MeshPath(const std::string& file);

}  // namespace h2r::sim
