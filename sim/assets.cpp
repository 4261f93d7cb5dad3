#include "sim/assets.h"

#include <cstdlib>

namespace h2r::sim {

std::string AssetDir() {
  const char* env = std::getenv("H2R_ASSET_DIR");
  if (env != nullptr && *env != '\0') return env;
  return H2R_SIM_ASSET_DIR;
}

std::string MeshPath(const std::string& file) { return AssetDir() + "/meshes/" + file; }

}  // namespace h2r::sim
