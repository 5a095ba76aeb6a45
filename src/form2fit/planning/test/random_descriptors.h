#pragma once
// Random descriptor maps for the planner's tests and benchmark.

#include <random>

#include "form2fit/nn/model.h"

namespace form2fit::planning::testing {

inline nn::DescriptorMap RandomMap(int rows, int cols, int dim, std::mt19937& gen) {
  std::normal_distribution<float> n(0, 1);
  nn::DescriptorMap m;
  m.rows = rows;
  m.cols = cols;
  m.dim = dim;
  m.data.resize(static_cast<size_t>(rows) * cols * dim);
  for (auto& v : m.data) v = n(gen);
  return m;
}

}  // namespace form2fit::planning::testing
