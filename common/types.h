#pragma once
// Plain data shared by every component: float32 matrices laid out features x batch (column-major, one column per
// sample), matching the neural-network code.

#include <Eigen/Core>

namespace es {

using Matrix = Eigen::MatrixXf;
using Vector = Eigen::VectorXf;

}  // namespace es
