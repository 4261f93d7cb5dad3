// The --model flag shared by the services that load the H2R-AT model.
#pragma once

#include <cstdlib>
#include <memory>
#include <string>

#include "model/model.h"

namespace h2r {

// The model `h2r study`, `h2r eval` and the services use when none is named:
// $H2R_MODEL, else the committed default under model/default/.
inline std::string DefaultModelPath() {
  if (const char* env = std::getenv("H2R_MODEL")) return env;
  return std::string(H2R_SOURCE_DIR) + "/model/default/h2r-at.ckpt";
}

// Loads `path` ("none": no model). Returns null with *error when the file cannot be used.
inline std::unique_ptr<model::Model> LoadModelFlag(const std::string& path, std::string* error) {
  if (path == "none") return nullptr;
  return model::Model::Load(path, error);
}

}  // namespace h2r
