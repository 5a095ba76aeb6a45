#pragma once
// Hand-made heightmaps for the data tests: exact heights, whole cells.

#include <cstdint>

#include <opencv2/core.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::data::testing {

/// Heights used by the hand-made kits: a 10 mm cavity floor in a 25 mm plate, 20 mm objects.
inline constexpr float kFloor = 0.010f, kPlate = 0.025f, kObject = 0.020f;

/// An empty table on the workspace grid: height 0, gray 0.
inline perception::Heightmap Empty(const geometry::Workspace& ws) {
  perception::Heightmap hm;
  hm.height = cv::Mat::zeros(ws.rows(), ws.cols(), CV_32FC1);
  hm.gray = cv::Mat::zeros(ws.rows(), ws.cols(), CV_8UC1);
  return hm;
}

/// A deep copy (cv::Mat copies share their pixels).
inline perception::Heightmap Clone(const perception::Heightmap& hm) { return perception::Heightmap{hm.gray.clone(), hm.height.clone()}; }

/// Sets rows [r0, r1) x cols [c0, c1) to height h (and gray, unless gray < 0).
inline void Fill(perception::Heightmap& hm, int r0, int r1, int c0, int c1, float h, int gray = -1) {
  hm.height(cv::Range(r0, r1), cv::Range(c0, c1)).setTo(h);
  if (gray >= 0) hm.gray(cv::Range(r0, r1), cv::Range(c0, c1)).setTo(gray);
}

}  // namespace form2fit::data::testing
