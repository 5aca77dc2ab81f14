#pragma once
// The layout every es::nn routine shares: float32, features × batch, column-major (one sample per column).

#include <Eigen/Core>

namespace es::nn {

using Matrix = Eigen::MatrixXf;
using Vector = Eigen::VectorXf;

}  // namespace es::nn
