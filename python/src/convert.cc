#include "convert.h"

#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::python {

namespace {

py::dtype DtypeOf(int depth) {
  switch (depth) {
    case CV_8U:
      return py::dtype::of<uint8_t>();
    case CV_16U:
      return py::dtype::of<uint16_t>();
    case CV_32S:
      return py::dtype::of<int32_t>();
    case CV_32F:
      return py::dtype::of<float>();
    case CV_64F:
      return py::dtype::of<double>();
  }
  throw InputError(fmt::format("image depth {} has no numpy type here", depth));
}

std::string MatTypeName(int cv_type) {
  switch (CV_MAT_DEPTH(cv_type)) {
    case CV_8U:
      return "uint8";
    case CV_16U:
      return "uint16";
    case CV_32S:
      return "int32";
    case CV_32F:
      return "float32";
    case CV_64F:
      return "float64";
  }
  return "?";
}

}  // namespace

py::array MatToNumpy(const cv::Mat& mat, bool writeable) {
  F2F_CHECK(mat.dims == 2, "2-D matrices only");
  // A heap copy of the header shares the buffer and keeps it alive as long as the array.
  auto* owner = new cv::Mat(mat);
  py::capsule keep(owner, [](void* p) { delete static_cast<cv::Mat*>(p); });
  std::vector<py::ssize_t> shape = {mat.rows, mat.cols};
  std::vector<py::ssize_t> strides = {py::ssize_t(mat.step[0]), py::ssize_t(mat.step[1])};
  if (mat.channels() > 1) {
    shape.push_back(mat.channels());
    strides.push_back(py::ssize_t(mat.elemSize1()));
  }
  py::array out(DtypeOf(mat.depth()), shape, strides, owner->data, keep);
  if (!writeable) py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return out;
}

cv::Mat NumpyToMat(const py::handle& handle, int cv_type, const std::string& name) {
  if (!py::isinstance<py::array>(handle))
    throw InputError(fmt::format("{}: expected a numpy array, got {}", name, std::string(py::str(handle.get_type().attr("__name__")))));
  py::array a = py::reinterpret_borrow<py::array>(handle);
  if (a.ndim() != 2) throw InputError(fmt::format("{}: expected a 2-D array (rows x cols), got {} dimensions", name, a.ndim()));
  if (!a.dtype().is(DtypeOf(CV_MAT_DEPTH(cv_type))))
    throw InputError(fmt::format("{}: expected dtype {}, got {}", name, MatTypeName(cv_type), std::string(py::str(a.dtype()))));
  // A C-contiguous copy of whatever layout the caller has, then an owning cv::Mat.
  py::array c = py::array::ensure(a, py::array::c_style | py::array::forcecast);
  const cv::Mat view(int(c.shape(0)), int(c.shape(1)), cv_type, const_cast<void*>(c.data()));
  return view.clone();
}

py::array VectorToNumpy(std::vector<float>&& data, const std::vector<py::ssize_t>& shape) {
  auto* owner = new std::vector<float>(std::move(data));
  py::capsule keep(owner, [](void* p) { delete static_cast<std::vector<float>*>(p); });
  return py::array_t<float>(shape, owner->data(), keep);
}

py::array PointsToNumpy(const std::vector<Eigen::Vector2d>& points) {
  py::array_t<double> out({py::ssize_t(points.size()), py::ssize_t(2)});
  auto m = out.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    m(i, 0) = points[i].x();
    m(i, 1) = points[i].y();
  }
  return out;
}

py::object JsonToPython(const Json& json) { return py::module_::import("json").attr("loads")(json.dump()); }

py::array TransformToNumpy(const geometry::RigidTransform& X) {
  py::array_t<double> out({4, 4});
  auto m = out.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = X.matrix()(r, c);
  return out;
}

geometry::RigidTransform NumpyToTransform(const py::handle& handle, const std::string& name) {
  const py::array_t<double, py::array::c_style | py::array::forcecast> a =
      py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(handle);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw InputError(fmt::format("{}: expected a 4 x 4 array (a homogeneous transform)", name));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = a.at(r, c);
  if (!m.allFinite()) throw InputError(fmt::format("{}: must be finite", name));
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0 ||
      !m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)))
    throw InputError(fmt::format("{}: not a rigid transform (rotation must be orthonormal with determinant 1, last row 0 0 0 1)", name));
  geometry::RigidTransform X = geometry::RigidTransform::Identity();
  X.matrix() = m;
  return X;
}

py::dict ActionToPython(const robot::PickPlaceAction& a) {
  py::dict d;
  d["pick"] = py::make_tuple(a.p_W.x(), a.p_W.y(), a.p_W.z());
  d["place"] = py::make_tuple(a.q_W.x(), a.q_W.y(), a.q_W.z());
  d["theta"] = a.theta;
  return d;
}

robot::PickPlaceAction PythonToAction(const py::handle& handle) {
  if (!py::isinstance<py::dict>(handle))
    throw InputError("action: expected a dict with 'pick', 'place' (x, y, z metres) and 'theta' (radians)");
  const py::dict d = py::reinterpret_borrow<py::dict>(handle);
  auto point = [&](const char* key) {
    if (!d.contains(key)) throw InputError(fmt::format("action: '{}' is missing", key));
    const py::sequence s = py::reinterpret_borrow<py::sequence>(d[key]);
    if (!py::isinstance<py::sequence>(d[key]) || py::len(s) != 3)
      throw InputError(fmt::format("action.{}: expected (x, y, z) in metres", key));
    return Eigen::Vector3d(s[0].cast<double>(), s[1].cast<double>(), s[2].cast<double>());
  };
  robot::PickPlaceAction a;
  a.p_W = point("pick");
  a.q_W = point("place");
  if (!d.contains("theta")) throw InputError("action: 'theta' is missing");
  a.theta = d["theta"].cast<double>();
  return a;
}

py::array HeightmapGray(const perception::Heightmap& hm) { return MatToNumpy(hm.gray); }
py::array HeightmapHeight(const perception::Heightmap& hm) { return MatToNumpy(hm.height); }

void RegisterExceptions(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const MissingFileError& e) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
    } catch (const WriteError& e) {  // a full disk, a read-only folder
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}

}  // namespace form2fit::python
