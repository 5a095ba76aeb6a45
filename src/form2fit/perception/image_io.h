#pragma once
/// PNG files for frames and heightmaps: reading with messages that tell a missing file from an
/// undecodable one, and atomic writing (temporary file + rename).

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "form2fit/common/json.h"

namespace form2fit::perception {

/// Metres per count of the depth and height PNGs form2fit writes: 0.1 mm, finer than a depth
/// sensor's noise, so a plan made from files sees what the in-memory path sees; a uint16 then holds
/// 0 to 6.5535 m. The one place this unit lives; it is recorded beside every such PNG under
/// kDepthUnitKey (camera.json for frames, PREFIX_depth.json for heightmaps).
inline constexpr double kDepthUnit = 0.0001;
/// The unit of a depth or height PNG whose JSON declares none: whole millimetres, as form2fit wrote
/// before (datasets of version 1) and as many sensor loggers write.
inline constexpr double kLegacyDepthUnit = 0.001;
/// The JSON key that declares the unit of a depth or height PNG, in metres per count.
inline constexpr const char* kDepthUnitKey = "depth_unit_m";
/// Largest count a uint16 PNG holds.
inline constexpr double kMaxPngCount = 65535.0;

/// Reads a PNG file, unchanged (depth, channels). Only PNG: every image form2fit reads is one, and
/// OpenCV would otherwise hand other signatures to other decoders (GDAL's among them, which
/// writes the bytes to a temporary file and parses dozens of formats).
/// @throws InputError "PATH: cannot open file", "PATH: not a PNG file ..." or "PATH: cannot decode
/// image".
cv::Mat ReadPngFile(const std::filesystem::path& path);

/// Encodes `image` as PNG and writes it atomically. @throws InputError "PATH: cannot encode PNG (TYPE)".
void WritePngFile(const std::filesystem::path& path, const cv::Mat& image);

/// Metres (CV_32FC1, >= 0) to counts of `unit` metres (CV_16UC1), rounded to the nearest count.
/// Errors name the file, `what` and the place, as image pixels "u=C, v=R" when `camera_image`, else
/// "row R, col C": "PATH: depth at u=3, v=2 is 7 m; a uint16 PNG in 0.1 mm units holds 0 to 6.5535 m".
/// @throws InputError also if `unit` is not finite and > 0.
cv::Mat MetresToPngCounts(const cv::Mat& metres, double unit, const std::filesystem::path& path, const std::string& what,
                          bool camera_image);
/// Counts of `unit` metres (CV_16UC1) to metres (CV_32FC1); the one conversion every reader uses,
/// so heights rounded in memory (QuantiseHeightmap) equal heights read from the file bit for bit.
cv::Mat PngCountsToMetres(const cv::Mat& counts, double unit);

/// The unit a depth or height PNG's JSON declares under kDepthUnitKey, in metres per count;
/// kLegacyDepthUnit (1 mm) where `json` has no such key.
/// @throws InputError "CONTEXT: depth_unit_m: must be a finite number of metres per count > 0 (0.001
/// for millimetres), got -1" on anything else.
double DepthUnitFromJson(const JsonField& json);

/// "16-bit 1-channel" and the like, for messages.
std::string DescribeType(int type);

}  // namespace form2fit::perception
