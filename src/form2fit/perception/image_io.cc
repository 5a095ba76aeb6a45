#include "form2fit/perception/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/json.h"

namespace form2fit::perception {

std::string DescribeType(int type) {
  const int depth = CV_MAT_DEPTH(type);
  const char* name = depth == CV_8U    ? "8-bit"
                     : depth == CV_8S  ? "8-bit signed"
                     : depth == CV_16U ? "16-bit"
                     : depth == CV_16S ? "16-bit signed"
                     : depth == CV_32S ? "32-bit integer"
                     : depth == CV_32F ? "32-bit float"
                     : depth == CV_64F ? "64-bit float"
                                       : "unknown";
  return fmt::format("{} {}-channel", name, CV_MAT_CN(type));
}

// Through imdecode, so that a missing file and an undecodable one give different messages
// (imread returns an empty Mat for both).
cv::Mat ReadPngFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (!std::filesystem::exists(path)) throw MissingFileError(fmt::format("{}: cannot open file", path.string()));
    throw InputError(fmt::format("{}: cannot open file", path.string()));
  }
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  static constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < sizeof kPngSignature || !std::equal(std::begin(kPngSignature), std::end(kPngSignature), bytes.begin()))
    throw InputError(fmt::format("{}: not a PNG file (no PNG signature in its first 8 bytes)", path.string()));
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw InputError(fmt::format("{}: cannot decode image", path.string()));
  return image;
}

namespace {

/// "0.1 mm" for a unit in metres.
std::string DescribeUnit(double unit) { return fmt::format("{:g} mm", unit * 1000.0); }

void CheckUnit(double unit, const std::string& context) {
  if (!(std::isfinite(unit) && unit > 0))
    throw InputError(fmt::format("{}: unit must be a finite number of metres per count > 0, got {}", context, unit));
}

}  // namespace

cv::Mat MetresToPngCounts(const cv::Mat& metres, double unit, const std::filesystem::path& path, const std::string& what,
                          bool camera_image) {
  CheckUnit(unit, path.string());
  cv::Mat counts(metres.size(), CV_16UC1);
  for (int r = 0; r < metres.rows; ++r) {
    const float* in = metres.ptr<float>(r);
    uint16_t* out = counts.ptr<uint16_t>(r);
    for (int c = 0; c < metres.cols; ++c) {
      const double count = std::round(static_cast<double>(in[c]) / unit);
      if (!(count >= 0 && count <= kMaxPngCount))
        throw InputError(fmt::format("{}: {} at {} is {} m; a uint16 PNG in {} units holds 0 to {:g} m", path.string(), what,
                                     camera_image ? fmt::format("u={}, v={}", c, r) : fmt::format("row {}, col {}", r, c), in[c],
                                     DescribeUnit(unit), kMaxPngCount * unit));
      out[c] = static_cast<uint16_t>(count);
    }
  }
  return counts;
}

cv::Mat PngCountsToMetres(const cv::Mat& counts, double unit) {
  CheckUnit(unit, "PngCountsToMetres");
  cv::Mat metres;
  counts.convertTo(metres, CV_32FC1, unit);
  return metres;
}

double DepthUnitFromJson(const JsonField& json) {
  if (!json.Has(kDepthUnitKey)) return kLegacyDepthUnit;
  const JsonField field = json.At(kDepthUnitKey);
  const Json& value = field.json();
  // Files hold no NaN or infinity (a literal too large for a double fails to parse); JSON built in
  // memory may.
  if (!value.is_number() || !std::isfinite(value.get<double>()) || !(value.get<double>() > 0))
    field.Fail(fmt::format("must be a finite number of metres per count > 0 (0.001 for millimetres), got {}", value.dump()));
  return value.get<double>();
}

void WritePngFile(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes))
    throw InputError(fmt::format("{}: cannot encode PNG ({})", path.string(), DescribeType(image.type())));
  WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace form2fit::perception
