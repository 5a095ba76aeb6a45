// The workspace grid, heightmaps and RGB-D frames: what a real camera's numpy arrays need to
// become the planner's input, by the same function `form2fit heightmap --frame` calls.

#include <cmath>

#include <fmt/format.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "convert.h"
#include "form2fit/common/error.h"
#include "form2fit/geometry/workspace.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/pinhole_camera.h"
#include "form2fit/perception/sensor_profile.h"

namespace form2fit::python {

namespace {

using perception::Heightmap;

/// Intrinsics from a 3 x 3 matrix K and the image size.
perception::PinholeCamera CameraFromK(const py::handle& K_handle, int width, int height) {
  const auto K = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(K_handle);
  if (!K || K.ndim() != 2 || K.shape(0) != 3 || K.shape(1) != 3) throw InputError("intrinsics: expected a 3 x 3 matrix K (pixels)");
  if (K.at(0, 1) != 0 || K.at(1, 0) != 0 || K.at(2, 0) != 0 || K.at(2, 1) != 0 || K.at(2, 2) != 1)
    throw InputError("intrinsics: expected a pinhole K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)");
  perception::PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = K.at(0, 0);
  c.fy = K.at(1, 1);
  c.cx = K.at(0, 2);
  c.cy = K.at(1, 2);
  c.Validate("intrinsics");
  return c;
}

py::array KOf(const perception::PinholeCamera& c) {
  py::array_t<double> K({3, 3});
  auto m = K.mutable_unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) m(r, col) = 0;
  m(0, 0) = c.fx;
  m(1, 1) = c.fy;
  m(0, 2) = c.cx;
  m(1, 2) = c.cy;
  m(2, 2) = 1;
  return K;
}

/// A depth array for RgbdFrame: float32 metres, NaN read as no reading (0).
cv::Mat DepthFromNumpy(const py::handle& depth) {
  cv::Mat d = NumpyToMat(depth, CV_32FC1, "depth");
  for (int r = 0; r < d.rows; ++r) {
    float* row = d.ptr<float>(r);
    for (int c = 0; c < d.cols; ++c)
      if (std::isnan(row[c])) row[c] = 0;
  }
  return d;
}

perception::HeightmapOptions HeightmapOptionsOf(int fill_radius, double flying_pixel_step_mm, double flying_pixel_tolerance_mm,
                                                double shadow_reach_mm) {
  perception::HeightmapOptions o;
  o.fill_radius = fill_radius;
  o.flying_pixel_step = flying_pixel_step_mm * 1e-3;
  o.flying_pixel_tolerance = flying_pixel_tolerance_mm * 1e-3;
  o.shadow_reach = shadow_reach_mm * 1e-3;
  o.Validate();
  return o;
}

// A frame's sensor from Python: None, a profile name or JSON file, or a dict as read_frame,
// Cell.observe and sensor_profile give.
std::optional<perception::SensorProfile> SensorOf(const py::handle& sensor) {
  if (sensor.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(sensor)) return perception::LoadSensorProfile(sensor.cast<std::string>());
  if (!py::isinstance<py::dict>(sensor)) throw InputError("sensor: expected None, a profile name or file, or a dict");
  const std::string text = py::module_::import("json").attr("dumps")(sensor).cast<std::string>();
  return perception::SensorProfileFromJson(JsonField(Json::parse(text), "sensor", ""));
}

}  // namespace

py::dict FrameToPython(const perception::RgbdFrame& f) {
  py::dict d;
  d["intensity"] = MatToNumpy(f.intensity);
  d["depth"] = MatToNumpy(f.depth);
  d["intrinsics"] = KOf(f.camera);
  d["camera_pose"] = TransformToNumpy(f.X_WC);
  d["sensor"] = f.sensor ? JsonToPython(perception::ToJson(*f.sensor)) : py::object(py::none());
  return d;
}

void BindGeometry(py::module_& m) {
  py::class_<geometry::Workspace>(m, "Workspace", R"doc(
The tabletop workspace and its heightmap grid (metres in the world frame W: origin at the table
centre, +z up). Rows run along +y, columns along +x; the kit half is columns [0, cols/2) (x < 0),
the object half the rest. The default is 360 x 464 cells of 2 mm; `pixel_size_mm` keeps the
same table at another cell edge (rows and half-columns multiples of 8 cells).)doc")
      .def(py::init([](double pixel_size_mm) { return geometry::Workspace(geometry::WorkspaceAtPixelSize(pixel_size_mm * 1e-3)); }),
           py::arg("pixel_size_mm") = 2.0)
      .def_property_readonly("rows", &geometry::Workspace::rows)
      .def_property_readonly("cols", &geometry::Workspace::cols)
      .def_property_readonly("half_cols", &geometry::Workspace::half_cols)
      .def_property_readonly("pixel_size", &geometry::Workspace::pixel_size, "cell edge, metres")
      .def_property_readonly(
          "max_height", [](const geometry::Workspace& ws) { return ws.config().max_height; }, "heights above this (metres) are clipped")
      .def_property_readonly(
          "bounds",
          [](const geometry::Workspace& ws) {
            const auto b = ws.bounds();
            return py::make_tuple(b.x_min, b.y_min, b.x_max, b.y_max);
          },
          "(x_min, y_min, x_max, y_max) of the table the grid covers, metres in W")
      .def(
          "cell_center",
          [](const geometry::Workspace& ws, double row, double col) {
            const auto p = ws.CellCenter(row, col);
            return py::make_tuple(p.x(), p.y());
          },
          py::arg("row"), py::arg("col"), "Centre (x, y) in W of cell (row, col), metres")
      .def(
          "cell_of",
          [](const geometry::Workspace& ws, double x, double y) {
            const auto rc = ws.CellOf({x, y});
            return py::make_tuple(rc.x(), rc.y());
          },
          py::arg("x"), py::arg("y"), "Continuous (row, col) of a point (x, y) in W; the cell is floor() of each")
      .def(
          "to_dict", [](const geometry::Workspace& ws) { return JsonToPython(geometry::ToJson(ws.config())); },
          "The grid as datasets and models record it (pixel_size_mm, rows, cols, half_cols, max_height_mm)")
      .def("__repr__", [](const geometry::Workspace& ws) { return fmt::format("Workspace({})", geometry::DescribeGrid(ws.config())); });
}

void BindPerception(py::module_& m) {
  py::class_<Heightmap>(m, "Heightmap", R"doc(
Two aligned channels on the workspace grid: `gray` (rows x cols uint8, intensity of the highest
point) and `height` (rows x cols float32, metres above the table; 0 where nothing was seen). The
arrays are read-only views of the C++ heightmap, no copies.)doc")
      .def(py::init([](const py::array& gray, const py::array& height) {
             Heightmap hm{NumpyToMat(gray, CV_8UC1, "gray"), NumpyToMat(height, CV_32FC1, "height")};
             if (hm.gray.size() != hm.height.size())
               throw InputError(
                   fmt::format("height: is {} x {}, gray is {} x {}", hm.height.rows, hm.height.cols, hm.gray.rows, hm.gray.cols));
             return hm;
           }),
           py::arg("gray"), py::arg("height"), "A heightmap from arrays (copied): gray uint8 and height float32 metres, the same shape")
      .def_property_readonly("gray", &HeightmapGray)
      .def_property_readonly("height", &HeightmapHeight)
      .def_property_readonly("shape", [](const Heightmap& hm) { return py::make_tuple(hm.rows(), hm.cols()); })
      .def(
          "kit_half", [](const Heightmap& hm, const geometry::Workspace& ws) { return perception::KitHalf(hm, ws); }, py::arg("workspace"),
          "Columns [0, cols/2): where kits lie")
      .def(
          "object_half", [](const Heightmap& hm, const geometry::Workspace& ws) { return perception::ObjectHalf(hm, ws); },
          py::arg("workspace"), "The other columns: where loose objects lie")
      .def(
          "write",
          [](const Heightmap& hm, const std::filesystem::path& dir, const std::string& prefix) {
            perception::WriteHeightmap(dir, prefix, hm);
          },
          py::arg("dir"), py::arg("prefix") = "heightmap",
          "Writes DIR/PREFIX_gray.png, PREFIX_depth.png (uint16, 0.1 mm) and PREFIX_depth.json, as `form2fit heightmap` does")
      .def_static("read", &perception::ReadHeightmap, py::arg("dir"), py::arg("prefix") = "heightmap",
                  "Reads what write() (or `form2fit heightmap`, `scene render`) wrote")
      .def("__repr__", [](const Heightmap& hm) { return fmt::format("Heightmap({} x {})", hm.rows(), hm.cols()); });

  m.def(
      "compute_heightmap",
      [](const py::array& depth, const py::array& intensity, const py::handle& intrinsics, const py::handle& camera_pose,
         const std::optional<geometry::Workspace>& workspace, int fill_radius, double flying_pixel_step_mm,
         double flying_pixel_tolerance_mm, const py::handle& sensor, double shadow_reach_mm) {
        perception::RgbdFrame frame;
        frame.depth = DepthFromNumpy(depth);
        frame.intensity = NumpyToMat(intensity, CV_8UC1, "intensity");
        frame.camera = CameraFromK(intrinsics, frame.depth.cols, frame.depth.rows);
        frame.X_WC = NumpyToTransform(camera_pose, "camera_pose");
        frame.sensor = SensorOf(sensor);
        frame.Validate("frame");
        const perception::HeightmapOptions options =
            HeightmapOptionsOf(fill_radius, flying_pixel_step_mm, flying_pixel_tolerance_mm, shadow_reach_mm);
        const geometry::Workspace ws = workspace.value_or(geometry::Workspace(geometry::WorkspaceAtPixelSize(0.002)));
        py::gil_scoped_release release;
        return perception::ComputeHeightmap(frame, ws, options);
      },
      py::arg("depth"), py::arg("intensity"), py::arg("intrinsics"), py::arg("camera_pose"), py::arg("workspace") = py::none(),
      py::arg("fill_radius") = 3, py::arg("flying_pixel_step_mm") = 10.0, py::arg("flying_pixel_tolerance_mm") = 2.0,
      py::arg("sensor") = py::none(), py::arg("shadow_reach_mm") = perception::HeightmapOptions{}.shadow_reach * 1e3, R"doc(
The heightmap of one RGB-D frame (paper, "Visual Representation"), the function `form2fit
heightmap --frame` runs: the frame is lifted to points in W and projected straight down onto the
workspace grid, the highest point per cell wins; flying pixels are dropped first and unseen cells
filled from their neighbours (within `fill_radius` cells; 0: no fill). sensor: the frame's sensor
(read_frame's or Cell.observe's "sensor", a profile name, or None): where its baseline puts a
projector or second camera, a cell in that viewpoint's shadow may take the seen surface at the
shadow's far end, up to `shadow_reach_mm` beyond it (0: off), when lower.

depth: (H x W) float32, metres along the optical axis; 0 or NaN = no reading (missing, never a
height). intensity: (H x W) uint8. intrinsics: 3 x 3 K in pixels. camera_pose: 4 x 4 X_WC (the
camera in W: +z along the optical axis, +x right, +y down the image). workspace: default 2 mm.)doc");

  m.def(
      "read_frame", [](const std::filesystem::path& dir) { return FrameToPython(perception::ReadRgbdFrame(dir)); }, py::arg("dir"),
      "Reads a frame folder (intensity.png, depth.png, camera.json) into a dict with the arguments of compute_heightmap "
      "(intensity, depth, intrinsics, camera_pose) and the declared sensor (or None)");
  m.def(
      "write_frame",
      [](const std::filesystem::path& dir, const py::array& depth, const py::array& intensity, const py::handle& intrinsics,
         const py::handle& camera_pose) {
        perception::RgbdFrame frame;
        frame.depth = DepthFromNumpy(depth);
        frame.intensity = NumpyToMat(intensity, CV_8UC1, "intensity");
        frame.camera = CameraFromK(intrinsics, frame.depth.cols, frame.depth.rows);
        frame.X_WC = NumpyToTransform(camera_pose, "camera_pose");
        perception::WriteRgbdFrame(dir, frame);
      },
      py::arg("dir"), py::arg("depth"), py::arg("intensity"), py::arg("intrinsics"), py::arg("camera_pose"),
      "Writes a frame folder in the layout `form2fit heightmap --frame` and FileCamera read (depth in 0.1 mm counts)");
  m.def(
      "sensor_profile",
      [](const std::string& name_or_file) { return JsonToPython(perception::ToJson(perception::LoadSensorProfile(name_or_file))); },
      py::arg("name_or_file"), "A sensor profile's values (ideal, structured-light, stereo, or a profile JSON file), as a dict");
}

}  // namespace form2fit::python
