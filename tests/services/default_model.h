// The committed default model, for the service tests that run the real network.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "model/model.h"

namespace h2r::test_support {

// model/default/h2r-at.ckpt, or null with a test failure that says why.
inline std::unique_ptr<model::Model> LoadDefaultModel() {
  std::string error;
  auto m = model::Model::Load(std::string(H2R_SOURCE_DIR) + "/model/default/h2r-at.ckpt", &error);
  EXPECT_NE(m, nullptr) << error;
  return m;
}

}  // namespace h2r::test_support
