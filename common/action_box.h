#pragma once
// The env's action box and the affine map from a tanh output in [−1, 1] onto it. Every Gym MuJoCo task has a
// symmetric box (mid 0), but nothing here assumes it.

#include <span>
#include <stdexcept>
#include <vector>

#include "common/types.h"

namespace es {

struct ActionBox {
  Vector low, high, mid, half_range;

  ActionBox() = default;
  ActionBox(std::span<const double> lo, std::span<const double> hi) : low(lo.size()), high(hi.size()) {
    if (lo.size() != hi.size() || lo.empty()) throw std::invalid_argument("action box: bounds of different sizes");
    for (size_t i = 0; i < lo.size(); ++i) {
      if (!(hi[i] > lo[i])) throw std::invalid_argument("action box: high must exceed low in every dimension");
      low[i] = static_cast<float>(lo[i]);
      high[i] = static_cast<float>(hi[i]);
    }
    mid = (high + low) / 2.0f;
    half_range = (high - low) / 2.0f;
  }
  int dim() const { return static_cast<int>(low.size()); }
};

}  // namespace es
