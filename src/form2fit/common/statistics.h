#pragma once
/// Small statistics shared by the data checks, training metrics and pose estimation.

#include <vector>

namespace form2fit {

/// The median (mean of the two middle values for an even count); NaN for no values.
double Median(std::vector<double> values);

}  // namespace form2fit
