"""hec: robust hand-eye calibration (Schmidt, Vogt & Niemann 2003) for Python.

    import hec
    r = hec.calibrate(base_T_hand, camera_T_target)   # (N, 4, 4) arrays, eye-in-hand
    print(r.X, r.frames_rejected, r.uncertainty, r.quality["verdict"])

    R, t = hec.calibrate_hand_eye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam)
    # the arguments and results of cv2.calibrateHandEye, computed by hec's robust method

A Result carries every field of `hec calibrate --json` (docs/session-format.md) as an attribute,
with the transforms also as 4x4 arrays (X, Y).
"""
import json
import os
import tempfile

import numpy as np

__all__ = ["calibrate", "calibrate_session", "calibrate_hand_eye", "read_session", "write_session",
           "request_fields", "Result", "Session", "CalibrationError"]


class CalibrationError(Exception):
    """The data cannot determine the transform; `kind` says why: "degenerate" (e.g. parallel
    rotation axes), "too_few_frames" or "too_few_motions". `findings` holds what the input
    doctor found before the solve (as in `hec calibrate --json`: code, alarming, text, fix, ...),
    the likely cause first."""

    def __init__(self, message, kind, error_json=None):
        super().__init__(message)
        self.kind = kind
        self.findings = json.loads(error_json)["findings"] if error_json else []


from . import _core  # noqa: E402  (after CalibrationError, which it raises)


def _matrix(pose):
    """A {"q": [w, x, y, z], "t": [x, y, z]} of the JSON as a 4x4 array."""
    w, x, y, z = pose["q"]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = pose["t"]
    return m


class Result:
    """The result of a calibration: every field of `hec calibrate --json` as an attribute
    (hand_T_camera or base_T_camera, frames_rejected, uncertainty, condition_number, quality,
    frame_errors, ...), plus X and Y as 4x4 arrays and `json`, the text itself."""

    def __init__(self, text):
        self.json = text
        self._fields = json.loads(text)
        eye_in_hand = self._fields["setup"] == "eye-in-hand"
        self.X = _matrix(self._fields["hand_T_camera" if eye_in_hand else "base_T_camera"])
        self.Y = _matrix(self._fields["base_T_target" if eye_in_hand else "hand_T_target"])

    def __getattr__(self, name):
        fields = self.__dict__.get("_fields", {})
        if name in fields:
            return fields[name]
        raise AttributeError(f"Result has no field '{name}'")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self._fields))

    def as_dict(self):
        return json.loads(self.json)

    def __repr__(self):
        return (f"<hec.Result {self._fields['setup']}: {len(self._fields['frames_used_indices'])} frames used, "
                f"rejected {self._fields['frames_rejected']}, verdict {self._fields['quality']['verdict']}>")


def _stack(poses, name):
    a = np.asarray(poses, dtype=float)
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected N 4x4 matrices (an array of shape (N, 4, 4)), got shape {a.shape}")
    return a


def _options_json(options):
    """Keyword arguments as the request's JSON object (tuples become lists)."""
    return json.dumps({k: list(v) if isinstance(v, tuple) else v for k, v in options.items()})


def request_fields():
    """The options every front end takes (`hec calibrate`'s, the page's, these keyword arguments):
    a list of {key, flag, value, help, sample}."""
    return _core.request_fields()


def calibrate(base_T_hand, camera_T_target, setup="eye-in-hand", length_unit="m", frame_index=None, **options):
    """Calibrates from N robot poses base_T_hand and N camera poses camera_T_target ((N, 4, 4)
    arrays or lists of 4x4 matrices). Options: every option of `hec calibrate` by its key
    (request_fields(): method, min_angle_deg, max_angle_deg, pair_fraction, pair_count,
    ransac_rotation_threshold_deg, ransac_translation_threshold, ransac_confidence, seed, refine,
    input_check, tolerance=(degrees, length) or "0.1,1mm", criterion, robot_accuracy,
    refine_intrinsics, session_name). length_unit ("m" or "mm") is the translations' unit, for
    the tolerance's default and the report. Raises ValueError for bad input, TypeError for an
    unknown option, CalibrationError for data that cannot determine the transform."""
    hand = _stack(base_T_hand, "base_T_hand")
    camera = _stack(camera_T_target, "camera_T_target")
    index = None if frame_index is None else [int(i) for i in frame_index]
    return Result(_core.calibrate_arrays(hand, camera, setup, length_unit, index, _options_json(options)))


def calibrate_session(path, **options):
    """Calibrates a session file as `hec calibrate PATH --json` does (robot streams, the image
    criterion, the time offset: every option of request_fields())."""
    with open(path, "r", encoding="utf-8") as f:
        text = f.read()
    options.setdefault("session_name", os.fspath(path))
    return Result(_core.calibrate_session_text(text, _options_json(options)))


class Session:
    """A session's frames as arrays: frame_index (N,), base_T_hand and camera_T_target (N, 4, 4)
    with NaN where a pose is missing (pattern not found), setup, length_unit."""

    def __init__(self, frame_index, base_T_hand, camera_T_target, setup="eye-in-hand", length_unit="m",
                 has_robot_stream=False):
        self.frame_index = np.asarray(frame_index, dtype=int)
        self.base_T_hand = np.asarray(base_T_hand, dtype=float)
        self.camera_T_target = np.asarray(camera_T_target, dtype=float)
        self.setup = setup
        self.length_unit = length_unit
        self.has_robot_stream = has_robot_stream

    def __repr__(self):
        return f"<hec.Session {self.setup}, {len(self.frame_index)} frames, lengths in {self.length_unit}>"


def read_session(path):
    """Reads a session file (docs/session-format.md) into a Session."""
    with open(path, "r", encoding="utf-8") as f:
        d = _core.read_session_text(f.read())
    return Session(**d)


def write_session(path, base_T_hand, camera_T_target, setup="eye-in-hand", length_unit="m", frame_index=None):
    """Writes a session file atomically (a temporary file renamed over `path`). A camera_T_target
    of all NaN marks a frame where the pattern was not found."""
    hand = _stack(base_T_hand, "base_T_hand")
    camera = _stack(camera_T_target, "camera_T_target")
    index = None if frame_index is None else [int(i) for i in frame_index]
    text = _core.session_text(hand, camera, setup, length_unit, index)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".hec-", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _rotation(r, name, i):
    r = np.asarray(r, dtype=float)
    if r.shape == (3, 3):
        return r
    if r.size == 3:  # a rotation vector, as cv2.calibrateHandEye also accepts
        v = r.reshape(3)
        angle = float(np.linalg.norm(v))
        if angle == 0:
            return np.eye(3)
        k = v / angle
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    raise ValueError(f"{name}[{i}]: expected a 3x3 rotation matrix or a rotation vector, got shape {r.shape}")


def _poses(R_list, t_list, R_name, t_name):
    if len(R_list) != len(t_list):
        raise ValueError(f"{R_name} has {len(R_list)} entries but {t_name} {len(t_list)}")
    out = np.zeros((len(R_list), 4, 4))
    for i, (R, t) in enumerate(zip(R_list, t_list)):
        t = np.asarray(t, dtype=float)
        if t.size != 3:
            raise ValueError(f"{t_name}[{i}]: expected 3 numbers (3x1), got shape {t.shape}")
        out[i, :3, :3] = _rotation(R, R_name, i)
        out[i, :3, 3] = t.reshape(3)
        out[i, 3, 3] = 1
    return out


def calibrate_hand_eye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, **options):
    """A drop-in for cv2.calibrateHandEye: the same arguments (lists of 3x3 rotations or rotation
    vectors and of 3x1 translations; gripper2base is base_T_gripper, target2cam is
    camera_T_target) and the same return, (R_cam2gripper 3x3, t_cam2gripper 3x1), computed by
    hec's robust method (options as calibrate's). Translations in metres, as OpenCV's examples
    use them. For the eye-to-hand case pass base2gripper instead of gripper2base, as with OpenCV."""
    hand = _poses(R_gripper2base, t_gripper2base, "R_gripper2base", "t_gripper2base")
    camera = _poses(R_target2cam, t_target2cam, "R_target2cam", "t_target2cam")
    r = calibrate(hand, camera, "eye-in-hand", "m", None, **options)
    return r.X[:3, :3].copy(), r.X[:3, 3].reshape(3, 1).copy()
