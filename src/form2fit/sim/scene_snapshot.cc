#include "form2fit/sim/scene_snapshot.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/sim/ground_truth.h"
#include "form2fit/sim/success_judge.h"

namespace form2fit::sim {
namespace g = geometry;

void WriteHeightmapPreview(const std::filesystem::path& path, const perception::Heightmap& hm, const g::Workspace& ws) {
  // Gray channel above, height below (colour map from 0 to the highest point), kit half on the
  // left; drawn with row 0 at the bottom so +y points up as in the world frame.
  double max_h = 0;
  cv::minMaxLoc(hm.height, nullptr, &max_h);
  cv::Mat height8;
  hm.height.convertTo(height8, CV_8U, 255.0 / std::max(max_h, 1e-3));
  cv::Mat colour, gray3;
  cv::applyColorMap(height8, colour, cv::COLORMAP_VIRIDIS);
  cv::cvtColor(hm.gray, gray3, cv::COLOR_GRAY2BGR);
  cv::flip(gray3, gray3, 0);
  cv::flip(colour, colour, 0);
  cv::Mat both;
  cv::vconcat(gray3, colour, both);
  const int split = ws.half_cols();
  cv::line(both, {split, 0}, {split, both.rows - 1}, cv::Scalar(255, 255, 255), 1);
  perception::WritePngFile(path, both);
}

Json SceneGroundTruth(const World& world) {
  const Scene& scene = world.scene();
  Json j;
  const g::WorkspaceConfig& w = scene.workspace.config();
  j["workspace"] = {{"pixel_size_mm", w.pixel_size * 1e3}, {"rows", w.rows}, {"cols", w.cols}, {"kit_half_cols", scene.workspace.half_cols()},
                    {"frame", "W: origin at the table centre, +z up; heightmap rows along +y, columns along +x from (x_min, y_min)"},
                    {"x_min_mm", scene.workspace.bounds().x_min * 1e3}, {"y_min_mm", scene.workspace.bounds().y_min * 1e3}};
  for (size_t k = 0; k < scene.kits.size(); ++k) {
    Json slots = Json::array();
    for (size_t s = 0; s < scene.kits[k].slots.size(); ++s) {
      const g::Pose2 X = SlotPoseW(scene, int(k), int(s));
      slots.push_back({{"object", scene.kits[k].objects[scene.kits[k].slots[s].object].name},
                       {"pose_mm_deg", {X.x * 1e3, X.y * 1e3, X.yaw * 180 / M_PI}},
                       {"seat_mm", SlotSeatZ(scene, int(k), int(s)) * 1e3}});
    }
    j["kits"].push_back({{"name", scene.kits[k].name},
                         {"pose_mm_deg", {scene.X_WK[k].x * 1e3, scene.X_WK[k].y * 1e3, scene.X_WK[k].yaw * 180 / M_PI}},
                         {"slots", slots}});
  }
  const auto verdicts = JudgeAll(world);
  for (int i = 0; i < world.num_objects(); ++i) {
    const g::RigidTransform X = world.ObjectPose(i);
    const Eigen::Quaterniond q(X.rotation());
    j["objects"].push_back({{"label", ObjectLabel(scene, i)},
                            {"kit", scene.objects[i].kit},
                            {"slot", scene.objects[i].slot},
                            {"position_mm", {X.translation().x() * 1e3, X.translation().y() * 1e3, X.translation().z() * 1e3}},
                            {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                            {"yaw_deg", g::YawOf(X) * 180 / M_PI},
                            {"assembled", verdicts[i].success}});
  }
  return j;
}

perception::Heightmap WriteSceneSnapshot(const World& world, SimCamera& camera, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  const perception::RgbdFrame frame = camera.Capture();
  perception::WriteRgbdFrame(dir, frame);
  const g::Workspace& ws = world.scene().workspace;
  const perception::Heightmap hm = perception::ComputeHeightmap(frame, ws);
  perception::WriteHeightmap(dir, "heightmap", hm);
  perception::WriteHeightmap(dir, "kit", perception::KitHalf(hm, ws));
  perception::WriteHeightmap(dir, "object", perception::ObjectHalf(hm, ws));
  WriteHeightmapPreview(dir / "preview.png", hm, ws);
  // Ground-truth segmentation on the heightmap grid: 16-bit, object index + 1, 0 = table or kit.
  cv::Mat labels16;
  ObjectLabelMap(world, ws).convertTo(labels16, CV_16U, 1.0, 1.0);
  perception::WritePngFile(dir / "truth_labels.png", labels16);
  Json truth = SceneGroundTruth(world);
  truth["truth_labels_png"] = "heightmap grid, uint16: object index + 1 (objects[] order), 0 = table or kit";
  truth["camera"] = {{"intrinsics", perception::ToJson(frame.camera)}, {"X_WC", geometry::ToJson(frame.X_WC)}};
  WriteJsonFile(dir / "scene.json", truth);
  WriteFileAtomic(dir / "scene.xml", world.mjcf());
  return hm;
}

}  // namespace form2fit::sim
