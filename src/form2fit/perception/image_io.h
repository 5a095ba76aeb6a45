#pragma once
/// PNG files for frames and heightmaps: reading with messages that tell a missing file from an
/// undecodable one, and atomic writing (temporary file + rename).

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace form2fit::perception {

/// Millimetres per metre, for the uint16 millimetre PNGs (depth and height).
inline constexpr double kMetresPerMillimetre = 0.001;
/// Largest value a uint16 millimetre PNG holds.
inline constexpr double kMaxPngMillimetres = 65535.0;

/// Reads any image OpenCV decodes, unchanged (depth, channels).
/// @throws InputError "PATH: cannot open file" or "PATH: cannot decode image".
cv::Mat ReadImageFile(const std::filesystem::path& path);

/// Encodes `image` as PNG and writes it atomically. @throws InputError "PATH: cannot encode PNG (TYPE)".
void WritePngFile(const std::filesystem::path& path, const cv::Mat& image);

/// Metres (CV_32FC1, >= 0) to whole millimetres (CV_16UC1), rounded. Errors name the file, `what`
/// and the place, as image pixels "u=C, v=R" when `camera_image`, else "row R, col C":
/// "PATH: depth at u=3, v=2 is 70 m; a uint16 millimetre PNG holds 0 to 65.535 m".
cv::Mat MetresToMillimetres(const cv::Mat& metres, const std::filesystem::path& path, const std::string& what, bool camera_image);

/// "16-bit 1-channel" and the like, for messages.
std::string DescribeType(int type);

}  // namespace form2fit::perception
