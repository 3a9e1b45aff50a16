// Importers: ViSP pose folders, MoveIt pose samples, ethz-asl CSV, TUM trajectories.
#include <nlohmann/json.hpp>
#include <fmt/core.h>
#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numbers>
#include <regex>
#include <sstream>

#include "importers.hpp"

namespace hec::cli {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void bad(const std::string& where, const std::string& what) {
  throw Failure(exit_bad_input, where + ": " + what);
}

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t\r\n"));
  const auto last = s.find_last_not_of(" \t\r\n");
  s.erase(last == std::string::npos ? 0 : last + 1);
  return s;
}

/// Parses a whole token as a finite double, or fails naming `where`.
double parse_number(const std::string& token, const std::string& where) {
  const std::string s = trim(token);
  if (s.empty()) bad(where, "empty number");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) bad(where, "not a number: \"" + s + "\"");
  if (!std::isfinite(v) || errno == ERANGE) bad(where, "non-finite number \"" + s + "\"");
  return v;
}

Pose checked_matrix_pose(const Eigen::Matrix4d& m, const std::string& where) {
  const NearestRotation n = nearest_rotation(m.topLeftCorner<3, 3>());
  if (!is_near_rotation(n))
    bad(where, fmt::format("rotation block is not a rotation (|R^T R - I| = {:.3g}, det {:.3g})", n.orthogonality_error,
                           n.determinant));
  if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1) > 1e-9)
    bad(where, "last row is not [0 0 0 1]");
  return {Quat::from_matrix(n.R), m.topRightCorner<3, 1>()};
}

std::string display(const fs::path& p) { return p.string(); }

/// A ViSP vpPoseVector YAML file: `rows: 6`, `cols: 1`, `data:` then six `- [v]` items (or one
/// inline list): translation in metres, then theta-u in radians.
Pose read_visp_pose(const fs::path& file) {
  const std::string text = read_file(display(file));
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool in_data = false;
  std::vector<double> v;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = fmt::format("{}:{}", display(file), line_no);
    std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (t.rfind("data:", 0) == 0) {
      in_data = true;
      t = trim(t.substr(5));
      if (t.empty()) continue;
    } else if (!in_data) {
      continue;  // rows:, cols:, ...
    } else if (t[0] == '-') {
      t = trim(t.substr(1));
    } else {
      bad(where, "unexpected line in data: \"" + t + "\"");
    }
    if (t.size() < 2 || t.front() != '[' || t.back() != ']') bad(where, "expected [number], got \"" + t + "\"");
    std::istringstream items(t.substr(1, t.size() - 2));
    std::string item;
    while (std::getline(items, item, ',')) v.push_back(parse_number(item, where));
  }
  if (!in_data) bad(display(file), "no data: list (not a ViSP pose file)");
  if (v.size() != 6) bad(display(file), fmt::format("expected 6 numbers [tx ty tz tux tuy tuz], got {}", v.size()));
  const Eigen::Vector3d theta_u(v[3], v[4], v[5]);
  // ViSP writes angles in [0, pi]; far beyond, the quaternion cannot be formed (the norm overflows).
  const double angle = theta_u.cwiseAbs().maxCoeff() > 1e100 ? HUGE_VAL : theta_u.norm();
  if (!(angle <= 2 * std::numbers::pi))
    bad(display(file), fmt::format("theta-u angle {:.3g} rad is not a rotation angle (expected at most pi)", angle));
  return Pose{Quat::from_rotation_vector(theta_u), Eigen::Vector3d(v[0], v[1], v[2])};
}

/// The text between <tag> and </tag>, as a number.
std::optional<double> xml_number(const std::string& xml, const std::string& tag, const std::string& where) {
  const auto a = xml.find("<" + tag + ">");
  if (a == std::string::npos) return std::nullopt;
  const auto start = a + tag.size() + 2;
  const auto b = xml.find("</" + tag + ">", start);
  if (b == std::string::npos) bad(where, "unterminated <" + tag + ">");
  return parse_number(xml.substr(start, b - start), where + " <" + tag + ">");
}

CameraInfo read_visp_camera(const fs::path& file) {
  const std::string where = display(file);
  const std::string xml = read_file(where);
  CameraInfo c;
  const auto need = [&](const char* tag) {
    const auto v = xml_number(xml, tag, where);
    if (!v) bad(where, std::string("missing <") + tag + ">");
    return *v;
  };
  const double w = need("image_width"), h = need("image_height");
  if (!(w >= 1 && w <= 100000 && h >= 1 && h <= 100000) || w != std::floor(w) || h != std::floor(h))
    bad(where, "image_width and image_height must be whole numbers of pixels");
  c.width = static_cast<int>(w);
  c.height = static_cast<int>(h);
  const double px = need("px"), py = need("py"), u0 = need("u0"), v0 = need("v0");
  if (!(px > 0 && py > 0)) bad(where, "focal lengths px, py must be positive");
  c.K = {px, 0, u0, 0, py, v0, 0, 0, 1};
  // ViSP's kud (undistorted -> distorted) is a first radial coefficient like OpenCV's k1.
  const double kud = xml_number(xml, "kud", where).value_or(0.0);
  if (kud != 0) c.distortion = {kud, 0, 0, 0, 0};
  return c;
}

/// chessboard-data.txt ("Chessboard / 9 x 6 / square size: 0.0236 m") or apriltag-data.txt
/// ("36h11 ... / size: 0.048 m").
TargetInfo read_visp_target(const fs::path& file, bool apriltag) {
  const std::string where = display(file);
  const std::string text = read_file(where);
  TargetInfo t;
  std::smatch m;
  if (apriltag) {
    t.type = "apriltag";
    static const std::regex size_re(R"(size:\s*([-+0-9.eE]+)\s*m)");
    if (!std::regex_search(text, m, size_re)) bad(where, "no \"size: <metres> m\" line");
    t.square = parse_number(m[1].str(), where);
  } else {
    t.type = "chessboard";
    static const std::regex dims_re(R"((\d{1,6})\s*x\s*(\d{1,6}))");
    static const std::regex square_re(R"(square size:\s*([-+0-9.eE]+)\s*m)");
    if (!std::regex_search(text, m, dims_re)) bad(where, "no \"<cols> x <rows>\" line");
    t.cols = std::stoi(m[1].str());
    t.rows = std::stoi(m[2].str());
    if (!std::regex_search(text, m, square_re)) bad(where, "no \"square size: <metres> m\" line");
    t.square = parse_number(m[1].str(), where);
  }
  if (!(t.square > 0)) bad(where, "size must be positive");
  return t;
}

std::string relative_to_output(const fs::path& file, const std::string& output_path) {
  std::error_code ec;
  const fs::path out_dir = fs::absolute(fs::path(output_path.empty() ? "session.json" : output_path), ec).parent_path();
  const fs::path rel = fs::relative(fs::absolute(file, ec), out_dir, ec);
  return ec || rel.empty() ? fs::absolute(file).string() : rel.string();
}

Session finish(Session s, const ImportOptions& o) {
  if (o.session_unit) s = with_length_unit(s, *o.session_unit);
  if (!o.camera_info_path.empty()) s.camera = read_camera_info(o.camera_info_path);
  if (!o.target.empty()) s.target = target_description(o.target, s.length_unit);
  return s;
}

/// One row of a pose file: its time (when the file has times) and the pose.
struct Stamped {
  std::optional<double> time;
  Pose pose;
};

/// Metres per unit of an input file's lengths.
double input_metres_per_unit(const std::string& unit, const std::string& option) {
  if (unit == "m") return 1;
  if (unit == "mm") return 1e-3;
  if (unit == "cm") return 1e-2;
  if (unit == "in") return 0.0254;
  throw Failure(exit_usage, option + ": expected m, mm, cm or in, got \"" + unit + "\"");
}

/// Reports, once per file, the rotation matrices that rounding took off the rotations.
struct Projections {
  std::size_t count = 0;
  double worst = 0;
  void note(const std::string& path) const {
    if (count)
      fmt::print(stderr,
                 "hec: {}: {} rotation matrices orthonormal only to rounding (|R^T R - I| up to {:.2g}): taken as the "
                 "nearest rotations\n",
                 path, count, worst);
  }
};

/// The pose of one row: x y z then the rotation's numbers, or the 16 numbers of a 4x4 matrix row
/// by row. Refuses what no rounding explains (a scale, a shear, a reflection), naming it.
Pose row_pose(const std::vector<double>& v, const RotationConvention& c, double to_session, const std::string& where,
              Projections& projections) {
  using Kind = RotationConvention::Kind;
  if (c.kind == Kind::matrix) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) m(r, k) = v[std::size_t(4 * r + k)];
    if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) > 1e-6 || std::abs(m(3, 3) - 1) > 1e-6)
      bad(where, "the matrix's last row is not 0 0 0 1");
    const NearestRotation n = nearest_rotation(m.topLeftCorner<3, 3>());
    if (!is_near_rotation(n))
      bad(where, n.determinant < 0
                     ? fmt::format("the rotation block is a reflection (determinant {:.3g})", n.determinant)
                     : fmt::format("the rotation block is not a rotation (|R^T R - I| = {:.3g}: a scale or a shear, "
                                   "more than rounding explains)",
                                   n.orthogonality_error));
    if (n.orthogonality_error > 1e-9) {
      ++projections.count;
      projections.worst = std::max(projections.worst, n.orthogonality_error);
    }
    return {Quat::from_matrix(n.R), m.topRightCorner<3, 1>() * to_session};
  }
  const std::vector<double> r(v.begin() + 3, v.end());
  if (c.kind == Kind::quat_wxyz || c.kind == Kind::quat_xyzw) {
    const Quat q = c.kind == Kind::quat_wxyz ? Quat{r[0], r[1], r[2], r[3]} : Quat{r[3], r[0], r[1], r[2]};
    if (!(std::abs(q.norm() - 1) <= quaternion_norm_tolerance))
      bad(where, fmt::format("quaternion norm {:.3g} outside [0.9, 1.1]", q.norm()));
  }
  if (c.kind == Kind::euler && !c.degrees)
    for (double a : r)
      if (std::abs(a) > 2 * std::numbers::pi + 1e-9)
        bad(where, fmt::format("angle {:g} is beyond 2 pi: are these degrees ({} reads radians)?", a, to_string(c)));
  if (c.kind == Kind::rotation_vector && Eigen::Vector3d(r[0], r[1], r[2]).norm() > 1e6)
    bad(where, "the rotation vector is too long to be an angle in radians");
  return {decode_rotation(r, c), Eigen::Vector3d(v[0], v[1], v[2]) * to_session};
}

/// Reads `[t] x y z <rotation>` rows (or `[t] m00 ... m33`), comma- (csv) or whitespace-separated
/// (tum); lengths multiplied by `to_session`. Every row has a time or none does.
std::vector<Stamped> read_pose_rows(const std::string& path, bool csv, const RotationConvention& c, double to_session) {
  const std::string text = read_file(path);
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool first = true;
  std::vector<Stamped> rows;
  const std::size_t pose_columns = c.kind == RotationConvention::Kind::matrix ? 16 : 3 + c.size();
  std::optional<bool> timed;
  Projections projections;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = fmt::format("{}:{}", path, line_no);
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#' || t[0] == '%') continue;
    std::vector<std::string> fields;
    std::istringstream ls(t);
    std::string f;
    if (csv)
      while (std::getline(ls, f, ',')) fields.push_back(f);
    else
      while (ls >> f) fields.push_back(f);
    if (first) {
      first = false;
      // A header line (e.g. "t, x, y, z, q_x, q_y, q_z, q_w") starts with a non-number.
      const std::string f0 = fields.empty() ? "" : trim(fields[0]);
      char* end = nullptr;
      std::strtod(f0.c_str(), &end);
      if (!f0.empty() && end == f0.c_str()) continue;
    }
    const bool has_time = fields.size() == pose_columns + 1;
    if (fields.size() != pose_columns && !has_time)
      bad(where, fmt::format("expected {} or {} {} values ([t] {}), got {}", pose_columns, pose_columns + 1,
                             csv ? "comma-separated" : "space-separated",
                             c.kind == RotationConvention::Kind::matrix ? "and the 16 of a 4x4 matrix row by row"
                                                                        : "x y z and " + to_string(c),
                             fields.size()));
    if (timed && *timed != has_time)
      bad(where, fmt::format("{} values where the rows before have {}: every row needs a time or none", fields.size(),
                             *timed ? pose_columns + 1 : pose_columns));
    timed = has_time;
    std::vector<double> v;
    for (std::size_t i = 0; i < fields.size(); ++i)
      v.push_back(parse_number(fields[i], fmt::format("{} column {}", where, i + 1)));
    Stamped row;
    if (has_time) {
      row.time = v.front();
      v.erase(v.begin());
    }
    row.pose = row_pose(v, c, to_session, where, projections);
    rows.push_back(row);
  }
  if (rows.empty()) bad(path, "no poses");
  projections.note(path);
  if (!*timed) return rows;
  // Logged streams arrive out of order or with repeated (rounded) time stamps: sorted by time,
  // the first of equal stamps kept, and said so.
  std::size_t unordered = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) unordered += *rows[i].time < *rows[i - 1].time ? 1 : 0;
  std::vector<std::size_t> order(rows.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return *rows[a].time < *rows[b].time || (*rows[a].time == *rows[b].time && a < b);
  });
  std::vector<Stamped> sorted;
  sorted.reserve(rows.size());
  for (std::size_t i : order) sorted.push_back(rows[i]);
  rows = std::move(sorted);
  const std::size_t before = rows.size();
  rows.erase(
      std::unique(rows.begin(), rows.end(), [](const Stamped& a, const Stamped& b) { return *a.time == *b.time; }),
      rows.end());
  if (unordered > 0 || rows.size() < before)
    fmt::print(stderr, "hec: {}: {} rows out of time order sorted, {} rows repeating a time stamp dropped\n", path,
               unordered, before - rows.size());
  return rows;
}

Session import_stamped(const std::string& hand_file, const std::string& camera_file, const ImportOptions& o, bool csv) {
  const std::string robot_unit = o.robot_unit.value_or(o.input_unit);
  const std::string camera_unit = o.camera_unit.value_or(o.input_unit);
  const double robot_m = input_metres_per_unit(robot_unit, "--robot-unit");
  const double camera_m = input_metres_per_unit(camera_unit, "--camera-unit");
  Session s;
  // The session's unit: asked for, or the robot file's when it is one a session can hold.
  s.length_unit = o.session_unit.value_or(robot_unit == "m" || robot_unit == "mm" ? robot_unit : "m");
  const double session_m = metres_per_unit(s.length_unit);
  auto hand = read_pose_rows(hand_file, csv, o.robot_rotation, robot_m / session_m);
  const auto cam = read_pose_rows(camera_file, csv, o.camera_rotation, camera_m / session_m);
  if (o.robot_files_hold_hand_T_base)
    for (auto& h : hand) h.pose = h.pose.inverse();
  s.setup = o.setup.value_or(Setup::eye_in_hand);
  const auto camera_pose = [&](const Pose& p) { return o.camera_files_hold_target_T_camera ? p.inverse() : p; };
  s.import = ImportRecord{
      csv ? "csv" : "tum",
      {hand_file, o.robot_rotation, robot_unit, o.robot_files_hold_hand_T_base ? "hand_T_base" : "base_T_hand"},
      {camera_file, o.camera_rotation, camera_unit,
       o.camera_files_hold_target_T_camera ? "target_T_camera" : "camera_T_target"}};
  const bool timed = hand.front().time && cam.front().time;
  Pairing pairing = o.pairing;
  if (!timed) {
    if (o.pairing_given && o.pairing != Pairing::index)
      bad(hand.front().time ? camera_file : hand_file,
          "no time column, so the rows can only be paired in order (--pairing index)");
    pairing = Pairing::index;
  }
  if (pairing == Pairing::index) {
    if (hand.size() != cam.size())
      bad(camera_file, fmt::format("{} poses, but {} has {}: pairing by index needs as many rows in both", cam.size(),
                                   hand_file, hand.size()));
    for (std::size_t i = 0; i < hand.size(); ++i) {
      SessionFrame f;
      f.index = static_cast<int>(i);
      f.time = hand[i].time;
      f.base_T_hand = hand[i].pose;
      f.camera_T_target = camera_pose(cam[i].pose);
      s.frames.push_back(std::move(f));
    }
    return finish(std::move(s), o);
  }
  if (pairing == Pairing::stream) {
    // Two streams on their own clocks: the hand poses are the robot stream, every camera pose a
    // frame at its time; hec calibrate interpolates and finds the time offset.
    if (hand.size() < 2) bad(hand_file, "a robot stream needs at least 2 poses, found 1");
    for (const Stamped& h : hand) s.robot_stream.push_back({*h.time, h.pose, {}});
    for (const Stamped& c : cam) {
      SessionFrame f;
      f.index = static_cast<int>(s.frames.size());
      f.time = c.time;
      f.camera_T_target = camera_pose(c.pose);
      s.frames.push_back(std::move(f));
    }
    return finish(std::move(s), o);
  }
  std::vector<bool> used(cam.size(), false);
  for (const Stamped& h : hand) {
    const auto it =
        std::lower_bound(cam.begin(), cam.end(), *h.time, [](const Stamped& c, double t) { return *c.time < t; });
    std::size_t best = cam.size();
    double best_dt = o.max_time_difference;
    for (auto c = (it == cam.begin() ? it : it - 1); c != cam.end() && c <= it; ++c) {
      const double dt = std::abs(*c->time - *h.time);
      if (dt <= best_dt) {
        best_dt = dt;
        best = static_cast<std::size_t>(c - cam.begin());
      }
    }
    if (best == cam.size() || used[best]) continue;
    used[best] = true;
    SessionFrame f;
    f.index = static_cast<int>(s.frames.size());
    f.time = h.time;
    f.base_T_hand = h.pose;
    f.camera_T_target = camera_pose(cam[best].pose);
    s.frames.push_back(std::move(f));
  }
  if (s.frames.empty())
    bad(camera_file, fmt::format("no timestamp within {} s of one in {}", o.max_time_difference, hand_file));
  return finish(std::move(s), o);
}

}  // namespace

TargetInfo target_description(const std::string& text, const std::string& length_unit) {
  const bool from_file = !text.empty() && text[0] == '@';
  const std::string where = from_file ? "--target " + text.substr(1) : std::string("--target");
  const std::string body = from_file ? read_file(text.substr(1)) : text;
  nlohmann::json target;
  try {
    target = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {
    throw Failure(exit_usage, where + ": not JSON (" + std::string(e.what()) + "); expected e.g. {\"type\": " +
                                  "\"charuco\", \"squares_x\": 5, \"squares_y\": 7, \"square\": 0.036, " +
                                  "\"marker\": 0.018, \"dictionary\": \"DICT_6X6_250\"} or @FILE");
  }
  // Checked by the session reader itself, as the target of a session of one still frame.
  const nlohmann::json frame = {{"index", 0}, {"base_T_hand", {{"q", {1, 0, 0, 0}}, {"t", {0, 0, 0}}}}};
  const nlohmann::json session = {{"format", "hec-session"}, {"version", 1},     {"length_unit", length_unit},
                                  {"setup", "eye-in-hand"},  {"target", target}, {"frames", {frame}}};
  Session s;
  try {
    s = parse_session(session.dump());
  } catch (const SessionError& e) {
    throw Failure(exit_usage, where + ": " + e.what());
  }
  if (s.target && (s.target->type == "chessboard" || s.target->type == "apriltag") && !(s.target->square > 0))
    throw Failure(exit_usage, where + ": target.square: missing (the side of a " +
                                  (s.target->type == "apriltag" ? "tag" : "square") + ", " + length_unit + ")");
  if (!s.target || target_point_count(*s.target) == 0)
    throw Failure(exit_usage, where + ": type \"" + (s.target ? s.target->type : std::string()) +
                                  "\" describes no points (chessboard, charuco, aprilgrid, circles or apriltag)");
  return *s.target;
}

Session import_visp(const std::string& folder, const ImportOptions& o) {
  const fs::path dir(folder);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Failure(exit_io, folder + ": not a folder");
  static const std::regex fpe_re(R"(pose_fPe_(\d{1,9})\.yaml)"), cpo_re(R"(pose_cPo_(\d{1,9})\.yaml)");
  static const std::regex rpe_re(R"((.*)_pose_rPe_(\d{1,9})\.yaml)");
  std::map<int, fs::path> fpe, cpo, rpe;
  std::string prefix;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::smatch m;
    if (std::regex_match(name, m, fpe_re))
      fpe[std::stoi(m[1].str())] = entry.path();
    else if (std::regex_match(name, m, cpo_re))
      cpo[std::stoi(m[1].str())] = entry.path();
    else if (std::regex_match(name, m, rpe_re)) {
      prefix = m[1].str();
      rpe[std::stoi(m[2].str())] = entry.path();
    }
  }
  if (ec) throw Failure(exit_io, folder + ": cannot list (" + ec.message() + ")");
  Session s;
  s.length_unit = "m";
  s.setup = o.setup.value_or(Setup::eye_in_hand);
  const RotationConvention theta_u{RotationConvention::Kind::rotation_vector};
  s.import = ImportRecord{"visp", {folder, theta_u, "m", "base_T_hand"}, {folder, theta_u, "m", "camera_T_target"}};
  if (!fpe.empty()) {
    // Poses only: fPe = base_T_hand, cPo = camera_T_target.
    for (const auto& [n, path] : fpe) {
      SessionFrame f;
      f.index = n;
      f.base_T_hand = read_visp_pose(path);
      const auto c = cpo.find(n);
      if (c != cpo.end()) f.camera_T_target = read_visp_pose(c->second);
      s.frames.push_back(std::move(f));
    }
    for (const auto& [n, path] : cpo)
      if (!fpe.count(n)) bad(display(path), fmt::format("no matching pose_fPe_{}.yaml", n));
  } else if (!rpe.empty()) {
    // Robot poses with images: camera poses are left for `hec detect`.
    for (const auto& [n, path] : rpe) {
      SessionFrame f;
      f.index = n;
      f.base_T_hand = read_visp_pose(path);
      const fs::path image = dir / fmt::format("{}_image-{}.png", prefix, n);
      if (fs::exists(image, ec)) f.image = relative_to_output(image, o.output_path);
      s.frames.push_back(std::move(f));
    }
    const fs::path camera = dir / (prefix + "_camera.xml");
    if (fs::exists(camera, ec)) s.camera = read_visp_camera(camera);
    if (fs::exists(dir / "chessboard-data.txt", ec))
      s.target = read_visp_target(dir / "chessboard-data.txt", false);
    else if (fs::exists(dir / "apriltag-data.txt", ec))
      s.target = read_visp_target(dir / "apriltag-data.txt", true);
  } else {
    bad(folder, "no ViSP pose files (pose_fPe_N.yaml or *_pose_rPe_N.yaml)");
  }
  return finish(std::move(s), o);
}

Session import_moveit(const std::string& file, const ImportOptions& o) {
  const std::string text = read_file(file);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    bad(file, fmt::format("invalid JSON at byte {}", e.byte > 0 ? e.byte - 1 : 0));
  } catch (const nlohmann::json::exception& e) {
    bad(file, std::string("invalid JSON: ") + e.what());
  }
  if (!doc.is_array() || doc.empty()) bad(file, "expected a non-empty list of [base_T_hand, camera_T_target] samples");
  Session s;
  s.length_unit = "m";
  s.setup = o.setup.value_or(Setup::eye_to_hand);
  const RotationConvention matrix{RotationConvention::Kind::matrix};
  s.import = ImportRecord{"moveit", {file, matrix, "m", "base_T_hand"}, {file, matrix, "m", "camera_T_target"}};
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const auto& sample = doc[i];
    const std::string where = fmt::format("{}: sample {}", file, i);
    if (!sample.is_array() || sample.size() != 2) bad(where, "expected [eef_wrt_world, obj_wrt_sensor]");
    Pose poses[2];
    for (std::size_t k = 0; k < 2; ++k) {
      const std::string w = where + (k == 0 ? " eef_wrt_world" : " obj_wrt_sensor");
      const auto& m = sample[k];
      if (!m.is_array() || m.size() != 4) bad(w, "expected a 4x4 matrix (4 rows)");
      Eigen::Matrix4d mat;
      for (std::size_t r = 0; r < 4; ++r) {
        if (!m[r].is_array() || m[r].size() != 4) bad(w, fmt::format("row {}: expected 4 numbers", r));
        for (std::size_t c = 0; c < 4; ++c) {
          const auto& x = m[r][c];
          if (!x.is_number()) bad(w, fmt::format("row {} column {}: expected a number", r, c));
          const double v = x.get<double>();
          if (!std::isfinite(v)) bad(w, fmt::format("row {} column {}: non-finite number", r, c));
          mat(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = v;
        }
      }
      poses[k] = checked_matrix_pose(mat, w);
    }
    SessionFrame f;
    f.index = static_cast<int>(i);
    f.base_T_hand = poses[0];
    f.camera_T_target = poses[1];
    s.frames.push_back(std::move(f));
  }
  return finish(std::move(s), o);
}

Session import_csv(const std::string& hand_file, const std::string& camera_file, const ImportOptions& o) {
  return import_stamped(hand_file, camera_file, o, true);
}

Session import_tum(const std::string& hand_file, const std::string& camera_file, const ImportOptions& o) {
  return import_stamped(hand_file, camera_file, o, false);
}

}  // namespace hec::cli
