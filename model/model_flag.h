// The --model flag shared by the services that load the H2R-AT model (and h2r), with the model
// library since it is about where the model lives and how it loads.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <iostream>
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

// Loads the model named by --model into *model: "none" loads nothing, and so does the
// default path when no default model exists (said on stderr). Returns false with *error when
// a named model cannot be used.
inline bool LoadModelFlag(const std::string& path, std::unique_ptr<model::Model>* model,
                          std::string* error) {
  model->reset();
  if (path == "none") return true;
  if (path == DefaultModelPath() && !std::filesystem::exists(path)) {
    std::cerr << "warning: no default model at " << path << "; running without a model\n";
    return true;
  }
  *model = model::Model::Load(path, error);
  return *model != nullptr;
}

}  // namespace h2r
