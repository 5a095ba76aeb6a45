#pragma once
/// Where RGB-D frames come from: the MuJoCo cell (sim/) renders them, FileCamera replays frames
/// logged to disk (by WriteRgbdFrame or a real sensor's logger), so recorded data can stand in for
/// the simulator anywhere a Camera is taken.

#include <filesystem>
#include <vector>

#include "form2fit/perception/pinhole_camera.h"

namespace form2fit::perception {

/// A source of RGB-D frames, simulated or real.
class Camera {
 public:
  virtual ~Camera() = default;
  /// Delivers the next frame. @throws InputError if no frame can be delivered.
  virtual RgbdFrame Capture() = 0;
};

/// Replays frames in the layout WriteRgbdFrame writes (intensity.png, depth.png, camera.json).
///
/// `dir` either holds one frame itself (DIR/camera.json exists), or numbered subdirectories
/// DIR/000000, DIR/000001, ... (names of decimal digits only), played in increasing number.
/// Other entries of DIR are ignored. Frames are read lazily, one per Capture().
class FileCamera : public Camera {
 public:
  /// @throws InputError "DIR: ..." if DIR is not a directory or holds no frame.
  explicit FileCamera(const std::filesystem::path& dir);

  /// Reads the next frame. @throws InputError naming the file and field on a bad frame, or
  /// "DIR: no more frames" once all frames were played.
  RgbdFrame Capture() override;

  int num_frames() const { return static_cast<int>(frames_.size()); }
  /// Index of the frame the next Capture() returns.
  int next_index() const { return next_; }

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> frames_;  // frame directories, in play order.
  int next_ = 0;
};

}  // namespace form2fit::perception
