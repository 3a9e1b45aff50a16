// The input doctor (hec.diagnose) on simulated sessions with known mistakes: each mistake is
// applied here by the test's own arithmetic (not by hec's corrections), the doctor must name it,
// its fix must restore the frames, and the fixed frames must calibrate to the truth. Correct
// sessions of every kind must raise no alarm.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::mm_options;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

namespace {

/// A session as users record one: the camera looks at a planar target from 350-650 mm, tilted by
/// up to 35 degrees and turned about its optical axis by up to 60; the target's z axis points
/// away from the camera (OpenCV's chessboard). Eye-in-hand: the camera on the hand 60-120 mm from
/// the flange, the target fixed 500-900 mm from the base; eye-to-hand: the camera fixed about 1 m
/// from the base, the target 50-100 mm from the flange. Noise as on a good arm and camera.
struct Viewing {
  std::vector<Observation> frames;
  Pose X, Y;  // truth
  Setup setup;
};

Viewing viewing_session(Setup setup, int n, unsigned seed, double rotation_noise_deg = 0.05, double noise_mm = 0.2) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 1);
  auto random_axis = [&] { return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized(); };
  Viewing v;
  v.setup = setup;
  const Pose hand_side{Quat::from_axis_angle(random_axis(), std::abs(u(rng)) * 3),
                       random_axis() * (60 + 30 * (1 + u(rng)))};
  const Pose base_side{Quat::from_axis_angle(random_axis(), std::abs(u(rng)) * 3),
                       random_axis() * (700 + 200 * u(rng))};
  if (setup == Setup::eye_in_hand) {
    v.X = hand_side;  // hand_T_camera
    v.Y = base_side;  // base_T_target
  } else {
    v.X = base_side;  // base_T_camera
    v.Y = hand_side;  // hand_T_target
  }
  for (int i = 0; i < n; ++i) {
    // camera_T_target: the target's origin 350-650 mm in front, its normal tilted off the view.
    const double distance = 500 + 150 * u(rng);
    const Eigen::Vector3d off_centre(60 * u(rng), 60 * u(rng), 0);
    const Quat tilt = Quat::from_axis_angle(Eigen::Vector3d(u(rng), u(rng), 0).normalized(), 35 * deg * u(rng));
    const Quat roll = Quat::from_axis_angle(Eigen::Vector3d::UnitZ(), 60 * deg * u(rng));
    const Pose C{tilt * roll, off_centre + Eigen::Vector3d(0, 0, distance)};
    // base_T_hand from the chain: eye-in-hand Y = H X C; eye-to-hand X C = H Y.
    const Pose H = setup == Setup::eye_in_hand ? v.Y * C.inverse() * v.X.inverse() : v.X * C * v.Y.inverse();
    const Pose noise_c{Quat::from_rotation_vector(random_axis() * (rotation_noise_deg * deg * g(rng))),
                       Eigen::Vector3d(g(rng), g(rng), g(rng)) * noise_mm};
    const Pose noise_h{Quat::from_rotation_vector(random_axis() * (rotation_noise_deg * deg * g(rng))),
                       Eigen::Vector3d(g(rng), g(rng), g(rng)) * noise_mm};
    v.frames.push_back({i, H * noise_h, C * noise_c});
  }
  return v;
}

DiagnosisOptions mm_diagnosis() {
  DiagnosisOptions o;
  o.metres_per_unit = 0.001;
  o.length_unit = "mm";
  return o;
}

const InputFinding* first_alarm(const InputDiagnosis& d) { return d.most_likely_cause(); }

std::size_t alarms(const InputDiagnosis& d) {
  return std::size_t(
      std::count_if(d.findings.begin(), d.findings.end(), [](const InputFinding& f) { return f.alarming; }));
}

// ---- The mistakes, by the test's own arithmetic ----

using Mutation = std::function<void(std::vector<Observation>&)>;

void each_robot(std::vector<Observation>& f, const std::function<Pose(const Pose&)>& m) {
  for (auto& o : f) o.base_T_hand = m(o.base_T_hand);
}
void each_camera(std::vector<Observation>& f, const std::function<Pose(const Pose&)>& m) {
  for (auto& o : f)
    if (o.camera_T_target) o.camera_T_target = m(*o.camera_T_target);
}
Pose inverted(const Pose& p) {
  const Eigen::Matrix4d m = p.to_matrix();
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = m.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -(m.topLeftCorner<3, 3>().transpose() * m.topRightCorner<3, 1>());
  return Pose::from_matrix(inv);
}

/// R_axis(angle), written out.
Eigen::Matrix3d about(int axis, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;
  R(i, i) = c;
  R(j, j) = c;
  R(i, j) = -s;
  R(j, i) = s;
  return R;
}
Pose transposed(const Pose& p) {
  Eigen::Matrix4d m = p.to_matrix();
  m.topLeftCorner<3, 3>().transposeInPlace();
  return Pose::from_matrix(m);
}
/// Written x y z w, read as w x y z.
Pose xyzw_as_wxyz(const Pose& p) { return {Quat{p.q.x, p.q.y, p.q.z, p.q.w}, p.t}; }
Pose scaled(const Pose& p, double k) { return {p.q, p.t * k}; }

struct Mistake {
  const char* name;
  Mutation apply;
  const char* code;          // what the doctor must say
  bool other_setup = false;  // the mutated session is given with the other setup
};

std::vector<Mistake> mistakes() {
  return {
      {"robot poses inverted", [](auto& f) { each_robot(f, inverted); }, "robot_poses_inverted"},
      {"camera poses inverted", [](auto& f) { each_camera(f, inverted); }, "camera_poses_inverted"},
      {"the other setup", [](auto&) {}, "setup_mismatch", true},
      {"robot rotations transposed", [](auto& f) { each_robot(f, transposed); }, "robot_rotation_convention"},
      {"camera rotations transposed", [](auto& f) { each_camera(f, transposed); }, "camera_rotation_convention"},
      {"robot quaternions x y z w", [](auto& f) { each_robot(f, xyzw_as_wxyz); }, "robot_rotation_convention"},
      {"camera quaternions x y z w", [](auto& f) { each_camera(f, xyzw_as_wxyz); }, "camera_rotation_convention"},
      {"camera in metres, robot in mm", [](auto& f) { each_camera(f, [](const Pose& p) { return scaled(p, 0.001); }); },
       "length_scale_mismatch"},
      {"robot in metres, camera in mm", [](auto& f) { each_robot(f, [](const Pose& p) { return scaled(p, 0.001); }); },
       "length_scale_mismatch"},
      {"camera in inches", [](auto& f) { each_camera(f, [](const Pose& p) { return scaled(p, 1 / 25.4); }); },
       "length_scale_mismatch"},
      {"square size 0.8 times the real one",
       [](auto& f) { each_camera(f, [](const Pose& p) { return scaled(p, 0.8); }); }, "length_scale_mismatch"},
  };
}

/// Frames equal up to rounding (rotations compared as rotations).
bool same_frames(const std::vector<Observation>& a, const std::vector<Observation>& b, double tol) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (angle_between(a[i].base_T_hand.q, b[i].base_T_hand.q) > tol) return false;
    if ((a[i].base_T_hand.t - b[i].base_T_hand.t).norm() > tol * (1 + b[i].base_T_hand.t.norm())) return false;
    if (bool(a[i].camera_T_target) != bool(b[i].camera_T_target)) return false;
    if (a[i].camera_T_target &&
        (angle_between(a[i].camera_T_target->q, b[i].camera_T_target->q) > tol ||
         (a[i].camera_T_target->t - b[i].camera_T_target->t).norm() > tol * (1 + b[i].camera_T_target->t.norm())))
      return false;
  }
  return true;
}

}  // namespace

TEST_CASE("every mistake on sessions of both setups: named, its fix restores the frames and the truth") {
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand})
    for (unsigned seed = 1; seed <= 6; ++seed)
      for (const Mistake& m : mistakes()) {
        CAPTURE(to_string(setup));
        CAPTURE(seed);
        const std::string name = m.name;
        CAPTURE(name);
        const Viewing v = viewing_session(setup, 20, seed);
        std::vector<Observation> bad = v.frames;
        m.apply(bad);
        const Setup given = m.other_setup ? other_setup(setup) : setup;
        const InputDiagnosis d = diagnose_input(bad, given, mm_diagnosis());
        const InputFinding* f = first_alarm(d);
        REQUIRE(f != nullptr);
        CHECK(f->code == m.code);
        CHECK(!f->text.empty());
        // Its fix gives back the frames as they were (the setup with them), and they calibrate to the truth.
        const std::vector<Observation> fixed = apply_correction(bad, f->fix, {});
        const Setup fixed_setup = f->fix.setup.value_or(given);
        CHECK(fixed_setup == setup);
        const bool scale_only = std::string(m.code) == "length_scale_mismatch";
        if (!scale_only || std::string(m.name).find("square") == std::string::npos)
          CHECK(same_frames(fixed, v.frames, 1e-9));
        const CalibrationResult r = calibrate(fixed, fixed_setup, mm_options());
        CHECK(rotation_error_deg(r.X, v.X) < 0.1);
        CHECK(translation_error(r.X, v.X) < (scale_only ? 2.0 : 1.0));
        CHECK(!std::any_of(r.quality.findings.begin(), r.quality.findings.end(),
                           [](const QualityFinding& q) { return q.alarming && q.fix; }));
      }
}

TEST_CASE("a length factor is reported within 2 % and a unit ratio exactly") {
  for (unsigned seed = 1; seed <= 10; ++seed)
    for (double k : {1000.0, 0.001, 25.4, 0.8, 1.25, 1.07}) {
      CAPTURE(seed);
      CAPTURE(k);
      const Viewing v = viewing_session(Setup::eye_in_hand, 15, seed);
      std::vector<Observation> bad = v.frames;
      each_camera(bad, [k](const Pose& p) { return scaled(p, k); });
      const InputDiagnosis d = diagnose_input(bad, v.setup, mm_diagnosis());
      const InputFinding* f = first_alarm(d);
      REQUIRE(f != nullptr);
      CHECK(f->code == "length_scale_mismatch");
      REQUIRE(f->factor);
      CHECK(std::abs(*f->factor / k - 1) < 0.02);
      // Unit ratios are applied exactly; other factors as estimated.
      const double applied =
          f->fix.camera_length_scale != 1 ? 1 / f->fix.camera_length_scale : f->fix.robot_length_scale;
      if (k == 1000 || k == 0.001 || k == 25.4) CHECK(applied == doctest::Approx(k).epsilon(1e-12));
    }
}

TEST_CASE("a small significant scale is a note, no scale at all nothing") {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    CAPTURE(seed);
    const Viewing v = viewing_session(Setup::eye_in_hand, 40, seed, 0.02, 0.05);
    std::vector<Observation> bad = v.frames;
    each_camera(bad, [](const Pose& p) { return scaled(p, 1.03); });
    const InputDiagnosis d = diagnose_input(bad, v.setup, mm_diagnosis());
    CHECK(alarms(d) == 0);
    const auto note = std::find_if(d.findings.begin(), d.findings.end(),
                                   [](const InputFinding& f) { return f.code == "length_scale_mismatch"; });
    REQUIRE(note != d.findings.end());
    CHECK(!note->alarming);
    CHECK(*note->factor == doctest::Approx(1.03).epsilon(0.01));
    const InputDiagnosis clean = diagnose_input(v.frames, v.setup, mm_diagnosis());
    CHECK(clean.findings.empty());
  }
}

TEST_CASE("camera poses paired with the wrong robot poses: the shift is found, up to 5 frames either way") {
  for (unsigned seed = 1; seed <= 4; ++seed)
    for (int k : {-5, -3, -1, 1, 2, 4, 5}) {
      CAPTURE(seed);
      CAPTURE(k);
      const Viewing v = viewing_session(Setup::eye_in_hand, 30, seed);
      // Frame i holds the camera pose of frame i + k; the last (or first) |k| have none.
      std::vector<Observation> bad = v.frames;
      for (int i = 0; i < int(bad.size()); ++i) {
        const int j = i + k;
        bad[std::size_t(i)].camera_T_target =
            j >= 0 && j < int(bad.size()) ? v.frames[std::size_t(j)].camera_T_target : std::nullopt;
      }
      const InputDiagnosis d = diagnose_input(bad, v.setup, mm_diagnosis());
      const InputFinding* f = first_alarm(d);
      REQUIRE(f != nullptr);
      CHECK(f->code == "pairing_shift");
      REQUIRE(f->shift);
      CHECK(*f->shift == -k);
      const auto fixed = apply_correction(bad, f->fix, {});
      for (std::size_t i = 0; i < fixed.size(); ++i)
        if (fixed[i].camera_T_target)
          CHECK(angle_between(fixed[i].camera_T_target->q, v.frames[i].camera_T_target->q) < 1e-12);
    }
}

TEST_CASE("Euler angles read in the wrong order: the convention they were written in is found") {
  // The robot wrote KUKA's A B C (R = Rz(A) Ry(B) Rx(C)); the import read the three numbers as
  // fixed-axis roll pitch yaw (R = Rz(3rd) Ry(2nd) Rx(1st)).
  const auto kuka_abc = [](const Eigen::Matrix3d& R) {
    return Eigen::Vector3d(std::atan2(R(1, 0), R(0, 0)), std::asin(-R(2, 0)), std::atan2(R(2, 1), R(2, 2)));
  };
  const auto rpy_matrix = [](const Eigen::Vector3d& v) {
    return Eigen::Matrix3d(about(2, v[2]) * about(1, v[1]) * about(0, v[0]));
  };
  for (unsigned seed = 1; seed <= 6; ++seed) {
    CAPTURE(seed);
    const Viewing v = viewing_session(Setup::eye_in_hand, 20, seed);
    std::vector<Observation> bad = v.frames;
    each_robot(bad,
               [&](const Pose& p) { return Pose{Quat::from_matrix(rpy_matrix(kuka_abc(p.rotation_matrix()))), p.t}; });
    DiagnosisOptions o = mm_diagnosis();
    o.read.robot = *rotation_convention_from_string("fixed-xyz-deg");
    const InputDiagnosis d = diagnose_input(bad, v.setup, o);
    const InputFinding* f = first_alarm(d);
    REQUIRE(f != nullptr);
    CHECK(f->code == "robot_rotation_convention");
    REQUIRE(f->fix.robot_rotation);
    CHECK(to_string(f->fix.robot_rotation->as) == "euler-zyx-deg");
    CHECK(same_frames(apply_correction(bad, f->fix, o.read), v.frames, 1e-9));
  }
}

TEST_CASE("no alarm on correct sessions: many seeds, spikes, narrow cones, noise, few frames" *
          doctest::test_suite("study")) {
  std::size_t sessions = 0, false_alarms = 0;
  auto check = [&](const std::vector<Observation>& frames, Setup setup, const char* kind) {
    ++sessions;
    const InputDiagnosis d = diagnose_input(frames, setup, mm_diagnosis());
    if (alarms(d) > 0) {
      ++false_alarms;
      MESSAGE(kind << ": " << first_alarm(d)->code << ": " << first_alarm(d)->text);
    }
  };
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
      for (int n : {3, 4, 6, 10, 30}) check(viewing_session(setup, n, unsigned(seed)).frames, setup, "viewing");
      check(viewing_session(setup, 20, unsigned(seed), 0.5, 2).frames, setup, "noisy viewing");
    }
    SimulationOptions endo;
    endo.seed = seed;
    endo.frames = 60;
    check(simulate(endo).frames, Setup::eye_in_hand, "endoscope");
    endo.spike_fraction = 0.25;
    check(simulate(endo).frames, Setup::eye_in_hand, "endoscope with 25 % spikes");
    endo.spike_fraction = 0;
    endo.camera_rotation_noise_deg = 1;
    endo.camera_translation_noise = 3;
    check(simulate(endo).frames, Setup::eye_in_hand, "noisy endoscope");
    for (double cone : {0.0, 2.0, 5.0})
      for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
        SimulationOptions c;
        c.mode = SimulationMode::cone;
        c.cone_half_angle_deg = cone;
        c.frames = 15;
        c.setup = setup;
        c.seed = seed;
        check(simulate(c).frames, setup, "cone");
      }
    for (auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar})
      check(hec::testing::start_frames(guidance_scenario(kind, seed, 6, 3)), Setup::eye_in_hand, "guidance start");
  }
  MESSAGE(sessions << " correct sessions, " << false_alarms << " alarms");
  CHECK(false_alarms == 0);
}

TEST_CASE("a robot stream: no alarm as recorded; inverted robot poses are named") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    CAPTURE(seed);
    StreamSimulationOptions o;
    o.seed = seed;
    o.duration = 20;
    o.time_offset = 0.03;
    const SimulatedStream s = simulate_stream(o);
    const CalibrationResult r = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand, mm_options());
    CHECK(!r.input.alarming());
    std::vector<StreamSample> inverted_stream = s.robot_stream;
    for (auto& sample : inverted_stream) sample.base_T_hand = inverted(sample.base_T_hand);
    std::vector<InputFinding> findings;
    try {
      findings = calibrate_stream(inverted_stream, s.frames, Setup::eye_in_hand, mm_options()).input.findings;
    } catch (const CalibrationError& e) {
      findings = e.findings();
    }
    REQUIRE(!findings.empty());
    CHECK(findings.front().alarming);
    CHECK(findings.front().code == "robot_poses_inverted");
  }
}

TEST_CASE("too few frames to tell: a note, no alarm") {
  const Viewing v = viewing_session(Setup::eye_in_hand, 3, 1);
  std::vector<Observation> bad = v.frames;
  each_robot(bad, inverted);
  for (const std::vector<Observation>* frames : {&v.frames, static_cast<const std::vector<Observation>*>(&bad)}) {
    const InputDiagnosis d = diagnose_input(*frames, v.setup, mm_diagnosis());
    CHECK(!d.checked);
    CHECK(alarms(d) == 0);
    REQUIRE(!d.findings.empty());
    CHECK(d.findings.front().code == "input_unchecked");
  }
}

TEST_CASE("a misread session: the doctor's finding leads the verdict and no motion advice is given") {
  const Viewing v = viewing_session(Setup::eye_in_hand, 20, 3);
  std::vector<Observation> bad = v.frames;
  each_robot(bad, inverted);
  CalibrationOptions o = mm_options();
  o.diagnosis = mm_diagnosis();
  try {
    const CalibrationResult r = calibrate(bad, v.setup, o);
    REQUIRE(!r.quality.findings.empty());
    CHECK(r.quality.findings.front().code == "robot_poses_inverted");
    CHECK(r.quality.verdict == Verdict::weak);
    for (const auto& f : r.quality.findings)
      for (const char* advice : {"parallel_axes", "rotation_uncertain", "translation_uncertain", "pose_spikes"})
        CHECK(f.code != advice);
    const auto reasons = r.quality.reasons();
    CHECK(std::none_of(reasons.begin(), reasons.end(),
                       [](const std::string& t) { return t.find("record") != std::string::npos; }));
  } catch (const CalibrationError& e) {
    REQUIRE(e.most_likely_cause() != nullptr);
    CHECK(e.most_likely_cause()->code == "robot_poses_inverted");
  }
  // Off: nothing found, nothing said.
  o.diagnosis.enabled = false;
  try {
    CHECK(calibrate(bad, v.setup, o).input.findings.empty());
  } catch (const CalibrationError& e) {
    CHECK(e.findings().empty());
  }
}

TEST_CASE("rotation conventions: every one writes and reads back, Euler angles as their products say") {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<RotationConvention> all{RotationConvention{RotationConvention::Kind::quat_wxyz},
                                      RotationConvention{RotationConvention::Kind::quat_xyzw},
                                      RotationConvention{RotationConvention::Kind::rotation_vector},
                                      RotationConvention{RotationConvention::Kind::matrix}};
  for (bool degrees : {true, false})
    for (const auto& c : euler_conventions(degrees)) all.push_back(c);
  CHECK(all.size() == 28);
  for (const auto& c : all) {
    CAPTURE(to_string(c));
    const auto parsed = rotation_convention_from_string(to_string(c));
    REQUIRE(parsed);
    CHECK(*parsed == c);
    for (int k = 0; k < 50; ++k) {
      const Quat q = Quat::from_rotation_vector(Eigen::Vector3d(g(rng), g(rng), g(rng)));
      const auto numbers = encode_rotation(q, c);
      CHECK(numbers.size() == c.size());
      CHECK(angle_between(decode_rotation(numbers, c), q) < 1e-10);
      CHECK(angle_between(reread_rotation(q, c, c), q) < 1e-10);
    }
  }
  // The products, spelled out: euler-zyx (KUKA A B C) and fixed-xyz (roll pitch yaw) agree on
  // reversed columns, and the angle of a single axis is that axis's rotation.
  const double a = 0.3, b = -0.7, cc = 1.1;
  const Eigen::Matrix3d kuka = about(2, a) * about(1, b) * about(0, cc);
  const std::vector<double> abc{a, b, cc}, cba{cc, b, a};
  CHECK(angle_between(decode_rotation(abc, *rotation_convention_from_string("euler-zyx-rad")),
                      Quat::from_matrix(kuka)) < 1e-12);
  CHECK(angle_between(decode_rotation(cba, *rotation_convention_from_string("fixed-xyz-rad")),
                      Quat::from_matrix(kuka)) < 1e-12);
  CHECK(angle_between(decode_rotation(cba, *rotation_convention_from_string("rpy-rad")),
                      Quat::from_euler_rpy(cc, b, a)) < 1e-12);
  CHECK(!rotation_convention_from_string("euler-xxy-deg"));
  CHECK(!rotation_convention_from_string("euler-zyx"));
  CHECK(!rotation_convention_from_string("quat"));
}

TEST_CASE("near-rotations that rounding explains are projected; scales and reflections are not rotations") {
  const Eigen::Matrix3d R = Quat::from_rotation_vector(Eigen::Vector3d(0.3, -1.2, 0.4)).to_matrix();
  Eigen::Matrix3d printed = R;
  for (int i = 0; i < 9; ++i) printed.data()[i] = std::round(printed.data()[i] * 1e6) / 1e6;  // 6 decimals
  const NearestRotation n = nearest_rotation(printed);
  CHECK(is_near_rotation(n));
  CHECK(n.orthogonality_error > 0);
  CHECK((n.R - R).cwiseAbs().maxCoeff() < 2e-6);
  CHECK(!is_near_rotation(nearest_rotation(R * 1.01)));
  Eigen::Matrix3d mirror = R;
  mirror.col(0) = -mirror.col(0);
  CHECK(!is_near_rotation(nearest_rotation(mirror)));
}
