// hec._core: the pybind11 extension behind the Python package `hec` (python/hec/__init__.py).
// NumPy arrays in, the text of `hec calibrate --json` out (the package turns it into a Result),
// so that Python and the command line give the same fields and the same numbers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

import hec;

namespace py = pybind11;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// ValueError naming the argument unless `a` has shape (N, 4, 4).
void require_poses_shape(const Array& a, const char* name) {
  if (a.ndim() != 3 || a.shape(1) != 4 || a.shape(2) != 4)
    throw py::value_error(std::string(name) + ": expected an array of shape (N, 4, 4)");
}

/// Matrix i of an (N, 4, 4) array.
Eigen::Matrix4d matrix_at(const Array& a, std::size_t i) {
  Eigen::Matrix4d m;
  const double* d = a.data(static_cast<py::ssize_t>(i));
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = *d++;
  return m;
}

/// (N, 4, 4) -> N matrices; ValueError naming the argument for any other shape or a NaN/inf.
std::vector<Eigen::Matrix4d> matrices(const Array& a, const char* name) {
  require_poses_shape(a, name);
  std::vector<Eigen::Matrix4d> out(static_cast<std::size_t>(a.shape(0)));
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = matrix_at(a, i);
    if (!out[i].allFinite())
      throw py::value_error(std::string(name) + "[" + std::to_string(i) + "]: non-finite entries");
  }
  return out;
}

void require_length_unit(const std::string& length_unit) {
  if (length_unit != "m" && length_unit != "mm") throw py::value_error("length_unit: expected \"m\" or \"mm\"");
}

/// hec.CalibrationError(message, kind), or ValueError for input the library refused as invalid.
[[noreturn]] void raise(const hec::CalibrationError& e) {
  using Kind = hec::CalibrationError::Kind;
  if (e.kind() == Kind::invalid_input) throw py::value_error(e.what());
  const py::object cls = py::module_::import("hec").attr("CalibrationError");
  // The input doctor's findings (the likely cause) as the JSON of `hec calibrate --json`.
  PyErr_SetObject(cls.ptr(),
                  cls(e.what(), std::string(hec::to_string(e.kind())), hec::calibration_error_to_json(e)).ptr());
  throw py::error_already_set();
}

hec::Setup setup_of(const std::string& s) {
  const auto setup = hec::setup_from_string(s);
  if (!setup) throw py::value_error("setup: expected \"eye-in-hand\" or \"eye-to-hand\", not \"" + s + "\"");
  return *setup;
}

/// The keyword arguments (as JSON, python/hec/__init__.py) as a calibration request: the fields of
/// `hec calibrate` (hec.session's one reader). An unknown keyword is a TypeError, as Python's own.
hec::CalibrationRequest request_of(const std::string& options_json) {
  try {
    return hec::calibration_request_from_json(options_json);
  } catch (const hec::RequestError& e) {
    if (!hec::request_field(e.field()))
      throw py::type_error("calibrate() got an unexpected keyword argument '" + e.field() + "'");
    throw py::value_error(e.what());
  }
}

std::string calibrate_arrays(const Array& base_T_hand, const Array& camera_T_target, const std::string& setup,
                             const std::string& length_unit, const std::optional<std::vector<int>>& frame_index,
                             const std::string& options_json) {
  const auto hand = matrices(base_T_hand, "base_T_hand");
  const auto camera = matrices(camera_T_target, "camera_T_target");  // (unequal counts: hec::calibrate says so)
  require_length_unit(length_unit);
  const hec::CalibrationRequest request = request_of(options_json);
  // Poses without a session: no robot stream, no corners (the image criterion falls back, saying so).
  hec::Session shell;
  shell.length_unit = length_unit;
  shell.setup = setup_of(setup);
  if (request.stream.time_offset) throw py::value_error("time_offset: poses without a robot stream take no offset");
  hec::CalibrationOptions opt = hec::resolved_options(shell, request);
  std::string note;
  opt.image = hec::choose_criterion(shell, request.criterion, note, "criterion image");
  try {
    const std::vector<int> index = frame_index.value_or(std::vector<int>{});
    hec::CalibrationResult r;
    {
      py::gil_scoped_release release;
      r = hec::calibrate(hand, camera, shell.setup, opt, index);
    }
    if (!note.empty()) r.image_fallback = note;
    return hec::result_to_json(r, length_unit, opt, request.session_name);
  } catch (const hec::CalibrationError& e) {
    raise(e);
  }
}

/// The session file's text in, `hec calibrate --json`'s text out (robot streams included).
std::string calibrate_session_text(const std::string& text, const std::string& options_json) {
  hec::Session session;
  try {
    session = hec::parse_session(text);
  } catch (const std::exception& e) {
    throw py::value_error(e.what());
  }
  const hec::CalibrationRequest request = request_of(options_json);
  try {
    hec::CalibrationResult r;
    {
      py::gil_scoped_release release;
      r = hec::calibrate_session(session, request);
    }
    return hec::result_to_json(r, session, request);
  } catch (const hec::RequestError& e) {
    throw py::value_error(e.what());
  } catch (const hec::CalibrationError& e) {  // (the GIL is back: the release ended with its block)
    raise(e);
  }
}

/// The request's fields: key, flag, value, help, sample (the same table as `hec calibrate`'s options).
py::list request_fields() {
  py::list out;
  for (const auto& f : hec::calibration_request_fields()) {
    py::dict d;
    d["key"] = std::string(f.key);
    d["flag"] = std::string(f.flag);
    d["value"] = std::string(f.value);
    d["help"] = std::string(f.help);
    d["sample"] = std::string(f.sample);
    out.append(d);
  }
  return out;
}

/// A session's frames as arrays: a NaN matrix where a pose is missing.
py::dict read_session_text(const std::string& text) {
  hec::Session s;
  try {
    s = hec::parse_session(text);
  } catch (const std::exception& e) {
    throw py::value_error(e.what());
  }
  const auto n = static_cast<py::ssize_t>(s.frames.size());
  Array hand({n, py::ssize_t(4), py::ssize_t(4)}), camera({n, py::ssize_t(4), py::ssize_t(4)});
  std::vector<int> index;
  auto put = [](Array& a, py::ssize_t i, const std::optional<hec::Pose>& p) {
    const Eigen::Matrix4d m = p ? p->to_matrix() : Eigen::Matrix4d::Constant(std::nan(""));
    double* d = a.mutable_data(i);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) *d++ = m(r, c);
  };
  for (py::ssize_t i = 0; i < n; ++i) {
    const auto& f = s.frames[std::size_t(i)];
    index.push_back(f.index);
    put(hand, i, f.base_T_hand);
    put(camera, i, f.camera_T_target);
  }
  py::dict out;
  out["frame_index"] = index;
  out["base_T_hand"] = hand;
  out["camera_T_target"] = camera;
  out["setup"] = std::string(hec::to_string(s.setup));
  out["length_unit"] = s.length_unit;
  out["has_robot_stream"] = !s.robot_stream.empty();
  return out;
}

/// Arrays to a session document (a NaN camera_T_target: the pattern was not found).
std::string session_text(const Array& base_T_hand, const Array& camera_T_target, const std::string& setup,
                         const std::string& length_unit, const std::optional<std::vector<int>>& frame_index) {
  const auto hand = matrices(base_T_hand, "base_T_hand");
  require_poses_shape(camera_T_target, "camera_T_target");  // may hold NaN: read below
  if (camera_T_target.shape(0) != base_T_hand.shape(0))
    throw py::value_error("camera_T_target: expected an array of shape (N, 4, 4) with base_T_hand's N");
  require_length_unit(length_unit);
  const std::size_t n = hand.size();
  if (frame_index && frame_index->size() != n) throw py::value_error("frame_index: expected one index per frame");
  hec::Session s;
  s.setup = setup_of(setup);
  s.length_unit = length_unit;
  for (std::size_t i = 0; i < n; ++i) {
    hec::SessionFrame f;
    f.index = frame_index ? (*frame_index)[i] : static_cast<int>(i);
    f.base_T_hand = hec::Pose::from_matrix(hand[i]);
    const Eigen::Matrix4d c = matrix_at(camera_T_target, i);
    if (c.allFinite()) {
      f.camera_T_target = hec::Pose::from_matrix(c);
    } else if (!c.array().isNaN().all()) {
      throw py::value_error("camera_T_target[" + std::to_string(i) +
                            "]: non-finite entries (all NaN marks a frame without the pattern)");
    }
    s.frames.push_back(std::move(f));
  }
  const std::string text = hec::to_json(s);
  try {
    (void)hec::parse_session(text);  // the writer's own check: what it writes, hec reads
  } catch (const std::exception& e) {
    throw py::value_error(e.what());
  }
  return text;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "hec's calibration core (use the package `hec`)";
  m.def("calibrate_arrays", &calibrate_arrays, py::arg("base_T_hand"), py::arg("camera_T_target"), py::arg("setup"),
        py::arg("length_unit"), py::arg("frame_index"), py::arg("options"));
  m.def("calibrate_session_text", &calibrate_session_text, py::arg("text"), py::arg("options"));
  m.def("request_fields", &request_fields);
  m.def("read_session_text", &read_session_text, py::arg("text"));
  m.def("session_text", &session_text, py::arg("base_T_hand"), py::arg("camera_T_target"), py::arg("setup"),
        py::arg("length_unit"), py::arg("frame_index"));
}
