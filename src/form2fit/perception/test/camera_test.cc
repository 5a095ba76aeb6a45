#include "form2fit/perception/camera.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/perception/test/test_util.h"

#include "form2fit/common/error.h"

namespace form2fit::perception {
namespace {

namespace fs = std::filesystem;
using testing::Contains;
using testing::MessageOf;
using testing::TempDir;

// A tiny frame whose intensity is `tag` everywhere, so replayed frames can be told apart.
RgbdFrame TaggedFrame(uint8_t tag) {
  RgbdFrame frame;
  frame.camera = PinholeCamera{8, 6, 10, 10, 3.5, 2.5};
  frame.intensity = cv::Mat(6, 8, CV_8UC1, cv::Scalar(tag));
  frame.depth = cv::Mat(6, 8, CV_32FC1, cv::Scalar(1.0f));
  return frame;
}

TEST(FileCamera, PlaysNumberedFramesInOrderThenThrows) {
  TempDir tmp("camera_test");
  // Written out of order; 000010 sorts after 000002 by number. Other entries are ignored.
  WriteRgbdFrame(tmp.path() / "000010", TaggedFrame(30));
  WriteRgbdFrame(tmp.path() / "000000", TaggedFrame(10));
  WriteRgbdFrame(tmp.path() / "000002", TaggedFrame(20));
  fs::create_directories(tmp.path() / "notes");
  std::ofstream(tmp.path() / "README.txt") << "logged frames";

  FileCamera camera(tmp.path());
  EXPECT_EQ(camera.num_frames(), 3);
  for (uint8_t tag : {10, 20, 30}) {
    const RgbdFrame frame = camera.Capture();
    EXPECT_EQ(frame.intensity.at<uint8_t>(0, 0), tag);
  }
  EXPECT_EQ(camera.next_index(), 3);
  EXPECT_EQ(MessageOf([&] { camera.Capture(); }), tmp.path().string() + ": no more frames (all 3 played)");
}

TEST(FileCamera, DirectoryHoldingOneFramePlaysItOnce) {
  TempDir tmp("camera_test");
  WriteRgbdFrame(tmp.path(), TaggedFrame(77));
  FileCamera camera(tmp.path());
  ASSERT_EQ(camera.num_frames(), 1);
  const RgbdFrame frame = camera.Capture();
  EXPECT_EQ(frame.intensity.at<uint8_t>(5, 7), 77);
  EXPECT_EQ(frame.camera.width, 8);
  EXPECT_TRUE(Contains(MessageOf([&] { camera.Capture(); }), "no more frames"));
}

TEST(FileCamera, IsACamera) {
  TempDir tmp("camera_test");
  WriteRgbdFrame(tmp.path() / "000000", TaggedFrame(5));
  std::unique_ptr<Camera> camera = std::make_unique<FileCamera>(tmp.path());
  EXPECT_EQ(camera->Capture().intensity.at<uint8_t>(1, 1), 5);
}

TEST(FileCamera, EmptyOrMissingDirectoryIsAnError) {
  TempDir tmp("camera_test");
  EXPECT_TRUE(Contains(MessageOf([&] { FileCamera camera(tmp.path()); }),
                       tmp.path().string() + ": no frames (expected camera.json or numbered subdirectories"));
  EXPECT_EQ(MessageOf([&] { FileCamera camera(tmp.path() / "nope"); }),
            (tmp.path() / "nope").string() + ": not a directory");
}

TEST(FileCamera, BadFrameErrorNamesItsFile) {
  TempDir tmp("camera_test");
  WriteRgbdFrame(tmp.path() / "000000", TaggedFrame(1));
  WriteRgbdFrame(tmp.path() / "000001", TaggedFrame(2));
  fs::remove(tmp.path() / "000001" / "intensity.png");
  FileCamera camera(tmp.path());
  camera.Capture();
  EXPECT_EQ(MessageOf([&] { camera.Capture(); }),
            (tmp.path() / "000001" / "intensity.png").string() + ": cannot open file");
}

}  // namespace
}  // namespace form2fit::perception
