#pragma once
// Pieces the tasks build their observations and rewards from.

#include <algorithm>
#include <cassert>
#include <span>

namespace es::env {

// Σ vᵢ²: the control costs, and Humanoid's impact cost.
inline double sum_of_squares(std::span<const double> v) {
  double sum = 0.0;
  for (double x : v) sum += x * x;
  return sum;
}

// Σ clip(vᵢ, −bound, bound)²: Ant's contact cost.
inline double clipped_sum_of_squares(std::span<const double> v, double bound) {
  double sum = 0.0;
  for (double x : v) {
    const double c = std::clamp(x, -bound, bound);
    sum += c * c;
  }
  return sum;
}

// Fills an observation slice by slice, in Gym's concatenation order.
class ObsWriter {
 public:
  explicit ObsWriter(std::span<double> obs) : next_(obs.begin()), end_(obs.end()) {}

  void put(const double* values, int n) {
    assert(n <= end_ - next_);
    next_ = std::copy_n(values, n, next_);
  }
  void put_clipped(const double* values, int n, double bound) {
    assert(n <= end_ - next_);
    next_ = std::transform(values, values + n, next_, [bound](double x) { return std::clamp(x, -bound, bound); });
  }

 private:
  std::span<double>::iterator next_, end_;
};

}  // namespace es::env
