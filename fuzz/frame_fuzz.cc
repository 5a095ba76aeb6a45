// Captured RGB-D frames, the `form2fit heightmap --frame` path: FRAME/camera.json,
// FRAME/intensity.png and FRAME/depth.png of an unpacked folder (fuzz_files.h) through
// perception::ReadRgbdFrame and ComputeHeightmap onto the default grid, and its two halves.
#include <cstdint>

#include "form2fit/common/error.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/pinhole_camera.h"
#include "fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("frame");
  static const form2fit::geometry::Workspace workspace;
  const auto& dir = scratch.Fresh();
  form2fit::fuzz::UnpackFiles(data, size, dir);
  try {
    const form2fit::perception::RgbdFrame frame = form2fit::perception::ReadRgbdFrame(dir);
    const form2fit::perception::Heightmap hm = form2fit::perception::ComputeHeightmap(frame, workspace);
    (void)form2fit::perception::KitHalf(hm, workspace);
    (void)form2fit::perception::ObjectHalf(hm, workspace);
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
