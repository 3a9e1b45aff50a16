// hec.convention: the ways robots and tools write a rotation down (quaternions in either
// component order, rotation vectors, matrices, Euler and fixed angles in any axis order), so
// that an importer reads them and the input doctor (hec.diagnose) can re-read a rotation as if
// its numbers had been written in another convention.
module;
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>
export module hec.convention;

export import hec.quat;
import hec.check;
import hec.linalg;

export namespace hec {

/// How the numbers of one rotation are written.
///  - quat_wxyz, quat_xyzw: the four components of a unit quaternion in that order;
///  - rotation_vector: theta * u (radians), as UR controllers and OpenCV's Rodrigues write it;
///  - matrix: nine numbers of the rotation matrix, row by row;
///  - euler: three angles, the k-th about axis axes[k] (0 x, 1 y, 2 z), either about the moving
///    axes (intrinsic: R = R_a0(a) R_a1(b) R_a2(c), "euler-zyx" is KUKA's A B C) or about the
///    fixed axes in the order written (extrinsic: R = R_a2(c) R_a1(b) R_a0(a), "fixed-xyz" is
///    roll pitch yaw: UR's RPY, Fanuc's W P R). Tait-Bryan axis orders only (three different axes).
struct RotationConvention {
  enum class Kind { quat_wxyz, quat_xyzw, rotation_vector, matrix, euler };
  Kind kind = Kind::quat_wxyz;
  std::array<int, 3> axes{0, 1, 2};  ///< euler: the axis of each angle, in the order written
  bool intrinsic = true;             ///< euler: about the moving axes (true) or the fixed ones
  bool degrees = true;               ///< euler: angles in degrees (true) or radians

  /// How many numbers the rotation takes.
  std::size_t size() const;
  friend bool operator==(const RotationConvention&, const RotationConvention&) = default;
};

/// hec's own files: quaternions scalar first.
inline constexpr RotationConvention session_rotation_convention{};

/// "quat-wxyz", "quat-xyzw", "rotvec", "matrix", "euler-zyx-deg", "fixed-xyz-rad", ...
std::string to_string(const RotationConvention& c);

/// The convention named by `name` (to_string's spellings; "xyzw" and "wxyz" are accepted for the
/// quaternion orders, "rpy-deg" / "rpy-rad" for fixed-xyz); empty when it names none.
std::optional<RotationConvention> rotation_convention_from_string(std::string_view name);

/// Every Euler convention with the given angle unit: six axis orders, intrinsic and extrinsic.
std::vector<RotationConvention> euler_conventions(bool degrees);

/// The rotation written by `numbers` (size() of them) in convention `c`. Quaternions are
/// normalised (the caller checks their norm first), matrices taken as they are (the caller
/// projects near-rotations first, nearest_rotation).
Quat decode_rotation(std::span<const double> numbers, const RotationConvention& c);

/// The numbers convention `c` writes for rotation `q`: quaternion components as they are (the
/// sign of q kept), angles of Euler conventions on the principal branch (the middle angle within
/// +-90 degrees, the others within +-180), the rotation vector with its angle in [0, pi].
std::vector<double> encode_rotation(const Quat& q, const RotationConvention& c);

/// The rotation that was read as `q` with convention `as_read`, read again as if its numbers had
/// been written in `actual`: decode(encode(q, as_read), actual).
Quat reread_rotation(const Quat& q, const RotationConvention& as_read, const RotationConvention& actual);

/// The rotation nearest to a 3x3 matrix that rounding may have taken off the rotations
/// (polar decomposition by SVD) and how far it was: the largest entry of |M^T M - I| and the
/// determinant. A matrix whose determinant is negative (a reflection) or far from a rotation is
/// for the caller to refuse (is_near_rotation).
struct NearestRotation {
  Matrix3<double> R = Matrix3<double>::Identity();
  double orthogonality_error = 0;  ///< max |M^T M - I|
  double determinant = 1;
};
NearestRotation nearest_rotation(const Matrix3<double>& m);

/// Rotation matrices printed with 3 or more decimals are within this of orthonormal; a larger
/// error is a scale, a shear or not a rotation at all.
inline constexpr double rounding_orthogonality_tolerance = 1e-3;

/// True when `m` is a rotation up to rounding: orthogonal within rounding_orthogonality_tolerance
/// and not a reflection.
bool is_near_rotation(const NearestRotation& m);

}  // namespace hec

namespace hec {

namespace {

const char* axis_letters = "xyz";

/// R_axis(angle) as a quaternion.
Quat about_axis(int axis, double angle) {
  Vector3<double> u = Vector3<double>::Zero();
  u[axis] = 1;
  return Quat::from_axis_angle(u, angle);
}

bool is_permutation(const std::array<int, 3>& a) {
  return a[0] != a[1] && a[1] != a[2] && a[0] != a[2] && a[0] >= 0 && a[1] >= 0 && a[2] >= 0 && a[0] < 3 && a[1] < 3 &&
         a[2] < 3;
}

/// Intrinsic Tait-Bryan angles (a, b, c) with R = R_i(a) R_j(b) R_k(c), b in [-pi/2, pi/2]
/// (Shoemake, "Euler angle conversion", Graphics Gems IV): with s the parity of (i, j, k),
/// b = asin(s R_ik), a = atan2(-s R_jk, R_kk), c = atan2(-s R_ij, R_ii).
std::array<double, 3> intrinsic_angles(const Matrix3<double>& R, const std::array<int, 3>& ax) {
  const int i = ax[0], j = ax[1], k = ax[2];
  const double s = (j - i + 3) % 3 == 1 ? 1.0 : -1.0;  // +1 for the cyclic orders xyz, yzx, zxy
  const double sb = std::clamp(s * R(i, k), -1.0, 1.0);
  const double b = std::asin(sb);
  // Gimbal lock (|b| = pi/2): only a + c (or a - c) is defined; all of it goes to a.
  if (std::abs(sb) > 1 - 16 * std::numeric_limits<double>::epsilon()) {
    return {std::atan2(s * R(k, j), R(j, j)), b, 0.0};
  }
  return {std::atan2(-s * R(j, k), R(k, k)), b, std::atan2(-s * R(i, j), R(i, i))};
}

}  // namespace

std::size_t RotationConvention::size() const {
  switch (kind) {
    case Kind::quat_wxyz:
    case Kind::quat_xyzw:
      return 4;
    case Kind::matrix:
      return 9;
    case Kind::rotation_vector:
    case Kind::euler:
      return 3;
  }
  return 3;
}

std::string to_string(const RotationConvention& c) {
  using Kind = RotationConvention::Kind;
  switch (c.kind) {
    case Kind::quat_wxyz:
      return "quat-wxyz";
    case Kind::quat_xyzw:
      return "quat-xyzw";
    case Kind::rotation_vector:
      return "rotvec";
    case Kind::matrix:
      return "matrix";
    case Kind::euler: {
      std::string s = c.intrinsic ? "euler-" : "fixed-";
      for (int a : c.axes) s += axis_letters[a];
      return s + (c.degrees ? "-deg" : "-rad");
    }
  }
  return "quat-wxyz";
}

std::optional<RotationConvention> rotation_convention_from_string(std::string_view name) {
  using Kind = RotationConvention::Kind;
  RotationConvention c;
  if (name == "quat-wxyz" || name == "wxyz") return RotationConvention{Kind::quat_wxyz};
  if (name == "quat-xyzw" || name == "xyzw") return RotationConvention{Kind::quat_xyzw};
  if (name == "rotvec") return RotationConvention{Kind::rotation_vector};
  if (name == "matrix") return RotationConvention{Kind::matrix};
  if (name == "rpy-deg") name = "fixed-xyz-deg";
  if (name == "rpy-rad") name = "fixed-xyz-rad";
  // euler-abc-deg | euler-abc-rad | fixed-abc-deg | fixed-abc-rad
  if (name.size() != 13) return std::nullopt;
  const std::string_view head = name.substr(0, 6), tail = name.substr(9);
  if (head != "euler-" && head != "fixed-") return std::nullopt;
  if (tail != "-deg" && tail != "-rad") return std::nullopt;
  c.kind = Kind::euler;
  c.intrinsic = head == "euler-";
  c.degrees = tail == "-deg";
  for (int k = 0; k < 3; ++k) {
    const char l = name[std::size_t(6 + k)];
    if (l < 'x' || l > 'z') return std::nullopt;
    c.axes[std::size_t(k)] = l - 'x';
  }
  if (!is_permutation(c.axes)) return std::nullopt;
  return c;
}

std::vector<RotationConvention> euler_conventions(bool degrees) {
  std::vector<RotationConvention> out;
  const std::array<std::array<int, 3>, 6> orders{{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (bool intrinsic : {true, false})
    for (const auto& o : orders) out.push_back({RotationConvention::Kind::euler, o, intrinsic, degrees});
  return out;
}

Quat decode_rotation(std::span<const double> v, const RotationConvention& c) {
  using Kind = RotationConvention::Kind;
  ensure(v.size() == c.size(), "decode_rotation: as many numbers as the convention takes");
  switch (c.kind) {
    case Kind::quat_wxyz:
      return Quat{v[0], v[1], v[2], v[3]}.normalized();
    case Kind::quat_xyzw:
      return Quat{v[3], v[0], v[1], v[2]}.normalized();
    case Kind::rotation_vector:
      return Quat::from_rotation_vector(Vector3<double>(v[0], v[1], v[2]));
    case Kind::matrix: {
      Matrix3<double> R;
      R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
      return Quat::from_matrix(R);
    }
    case Kind::euler: {
      ensure(is_permutation(c.axes), "decode_rotation: three different Euler axes");
      const double k = c.degrees ? std::numbers::pi / 180 : 1.0;
      const Quat r0 = about_axis(c.axes[0], v[0] * k), r1 = about_axis(c.axes[1], v[1] * k),
                 r2 = about_axis(c.axes[2], v[2] * k);
      return (c.intrinsic ? r0 * r1 * r2 : r2 * r1 * r0).normalized();
    }
  }
  return Quat::identity();
}

std::vector<double> encode_rotation(const Quat& q, const RotationConvention& c) {
  using Kind = RotationConvention::Kind;
  switch (c.kind) {
    case Kind::quat_wxyz:
      return {q.w, q.x, q.y, q.z};
    case Kind::quat_xyzw:
      return {q.x, q.y, q.z, q.w};
    case Kind::rotation_vector: {
      const Vector3<double> r = q.to_rotation_vector();
      return {r.x(), r.y(), r.z()};
    }
    case Kind::matrix: {
      const Matrix3<double> R = q.to_matrix();
      return {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
    }
    case Kind::euler: {
      ensure(is_permutation(c.axes), "encode_rotation: three different Euler axes");
      const Matrix3<double> R = q.to_matrix();
      const double k = c.degrees ? 180 / std::numbers::pi : 1.0;
      if (c.intrinsic) {
        const auto a = intrinsic_angles(R, c.axes);
        return {a[0] * k, a[1] * k, a[2] * k};
      }
      // Fixed axes (i, j, k) with angles (a, b, c) are the moving axes (k, j, i) with (c, b, a).
      const auto a = intrinsic_angles(R, {c.axes[2], c.axes[1], c.axes[0]});
      return {a[2] * k, a[1] * k, a[0] * k};
    }
  }
  return {};
}

Quat reread_rotation(const Quat& q, const RotationConvention& as_read, const RotationConvention& actual) {
  const std::vector<double> numbers = encode_rotation(q, as_read);
  if (numbers.size() != actual.size()) return q;  // (no re-reading between conventions of other sizes)
  return decode_rotation(numbers, actual);
}

NearestRotation nearest_rotation(const Matrix3<double>& m) {
  NearestRotation out;
  out.orthogonality_error = (m.transpose() * m - Matrix3<double>::Identity()).cwiseAbs().maxCoeff();
  out.determinant = m.determinant();
  if (!m.allFinite()) {
    out.orthogonality_error = std::numeric_limits<double>::infinity();
    return out;
  }
  // The polar factor; with a reflection (det < 0) there is no nearby rotation.
  out.R = orthogonal_polar_factor(m);
  if (out.R.determinant() < 0) out.R = Matrix3<double>::Identity();
  return out;
}

bool is_near_rotation(const NearestRotation& m) {
  return m.orthogonality_error <= rounding_orthogonality_tolerance && m.determinant > 0;
}

}  // namespace hec
