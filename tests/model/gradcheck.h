// Central finite differences in double precision for the gradient checks.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "model/layers.h"

namespace h2r::model::testing {

using MatD = Mat<double>;
using RowD = RowVec<double>;

inline MatD RandomMat(Eigen::Index r, Eigen::Index c, std::mt19937_64& rng, double scale = 1.0) {
  MatD m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    m.data()[i] = scale * (2.0 * (double(rng() >> 11) / 9007199254740992.0) - 1.0);
  }
  return m;
}

// Checks analytic gradient `grad` of scalar `loss()` w.r.t. every entry of `*x`:
// |analytic - numeric| <= kAbs + kRel * max(|analytic|, |numeric|), step 1e-6.
inline void ExpectGradientMatches(const std::string& what, MatD* x, const MatD& grad,
                                  const std::function<double()>& loss) {
  constexpr double kStep = 1e-6, kAbs = 1e-7, kRel = 1e-5;
  ASSERT_EQ(x->rows(), grad.rows()) << what;
  ASSERT_EQ(x->cols(), grad.cols()) << what;
  int bad = 0;
  for (Eigen::Index i = 0; i < x->size(); ++i) {
    const double keep = x->data()[i];
    x->data()[i] = keep + kStep;
    const double up = loss();
    x->data()[i] = keep - kStep;
    const double down = loss();
    x->data()[i] = keep;
    const double numeric = (up - down) / (2 * kStep);
    const double analytic = grad.data()[i];
    const double tol = kAbs + kRel * std::max(std::abs(analytic), std::abs(numeric));
    if (std::abs(analytic - numeric) > tol && bad++ < 5) {
      ADD_FAILURE() << what << "[" << i << "]: analytic " << analytic << " numeric " << numeric;
    }
  }
  EXPECT_EQ(bad, 0) << what << ": " << bad << " of " << x->size() << " entries differ";
}

}  // namespace h2r::model::testing
