"""The Python module against independent references: the command line on the same session,
OpenCV's cv2.calibrateHandEye on the same poses, and the transform the poses were made from."""
import json
import os
import subprocess

import numpy as np
import pytest

import hec

CLI = os.environ.get("HEC_CLI", "hec")


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def transform(R, t):
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = t
    return m


def angle_deg(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def poses(n, seed, noise_rad=0.0, noise_m=0.0, spikes=()):
    """n eye-in-hand frames from a known X = hand_T_camera and Y = base_T_target (metres)."""
    rng = np.random.default_rng(seed)
    X = transform(rotation([0.3, -0.5, 0.8], 0.7), [0.02, -0.01, 0.05])
    Y = transform(rotation([0, 0, 1], 0.2), [0.6, 0.1, 0.0])
    hand, camera = [], []
    for i in range(n):
        H = transform(rotation(rng.normal(size=3), rng.uniform(0.3, 1.2)), rng.uniform(-0.2, 0.2, 3) + [0.4, 0, 0.3])
        C = np.linalg.inv(H @ X) @ Y
        C = C @ transform(rotation(rng.normal(size=3), noise_rad * rng.normal()), noise_m * rng.normal(size=3))
        if i in spikes:
            H = H @ transform(rotation(rng.normal(size=3), np.radians(2)), [0.005, 0, 0])
        hand.append(H)
        camera.append(C)
    return np.array(hand), np.array(camera), X


def test_results_equal_the_command_line_on_the_same_session(tmp_path):
    session = tmp_path / "s.json"
    subprocess.run([CLI, "simulate", "--frames", "40", "--seed", "3", "--spike-fraction", "0.1", "-o", str(session)],
                   check=True, capture_output=True)
    cli = json.loads(subprocess.run([CLI, "calibrate", str(session), "--json"], check=True, capture_output=True,
                                    text=True).stdout)
    from_file = hec.calibrate_session(session)
    s = hec.read_session(session)
    from_arrays = hec.calibrate(s.base_T_hand, s.camera_T_target, s.setup, s.length_unit, s.frame_index)
    for r in (from_file, from_arrays):
        for key in ("q", "t"):
            np.testing.assert_allclose(r.hand_T_camera[key], cli["hand_T_camera"][key], rtol=1e-9, atol=1e-12)
        assert r.frames_rejected == cli["frames_rejected"]
        assert r.frames_used_indices == cli["frames_used_indices"]
        assert r.condition_number == pytest.approx(cli["condition_number"], rel=1e-9)
        assert r.uncertainty["rotation_deg"] == pytest.approx(cli["uncertainty"]["rotation_deg"], rel=1e-9)
        assert r.quality["verdict"] == cli["quality"]["verdict"]
    # X as a matrix is the same transform as the JSON's quaternion and translation.
    assert np.allclose(from_file.X[:3, 3], cli["hand_T_camera"]["t"])
    assert np.allclose(from_file.X[:3, :3].T @ from_file.X[:3, :3], np.eye(3))


def test_session_round_trip(tmp_path):
    hand, camera, _ = poses(12, 1, 1e-4, 1e-4)
    camera[5] = np.nan  # the pattern was not found in frame 5
    path = tmp_path / "written.json"
    hec.write_session(path, hand, camera, frame_index=range(100, 112))
    s = hec.read_session(path)
    assert list(s.frame_index) == list(range(100, 112))
    np.testing.assert_allclose(s.base_T_hand, hand, atol=1e-12)
    assert np.isnan(s.camera_T_target[5]).all()
    np.testing.assert_allclose(np.delete(s.camera_T_target, 5, 0), np.delete(camera, 5, 0), atol=1e-12)
    r = hec.calibrate_session(path)
    assert r.frames_skipped == [105] and 105 not in r.frames_used_indices
    assert [p.name for p in tmp_path.iterdir()] == ["written.json"]  # no temporary file left


def cv2_inputs(hand, camera):
    return ([h[:3, :3] for h in hand], [h[:3, 3:4] for h in hand], [c[:3, :3] for c in camera],
            [c[:3, 3:4] for c in camera])


def test_drop_in_for_opencv_on_clean_and_on_spiky_data():
    cv2 = pytest.importorskip("cv2")
    clean_hec, clean_park, spiky_hec, spiky_park = [], [], [], []
    for seed in range(12):
        for spikes, hec_err, park_err in (((), clean_hec, clean_park), ((3, 9, 14), spiky_hec, spiky_park)):
            hand, camera, X = poses(20, seed, 2e-4, 2e-4, spikes)
            args = cv2_inputs(hand, camera)
            R, t = hec.calibrate_hand_eye(*args)
            assert R.shape == (3, 3) and t.shape == (3, 1)  # OpenCV's return convention
            Rp, tp = cv2.calibrateHandEye(*args, method=cv2.CALIB_HAND_EYE_PARK)
            hec_err.append(angle_deg(R, X[:3, :3]))
            park_err.append(angle_deg(Rp, X[:3, :3]))
    # Clean data: within the noise of Park (medians over 12 seeds). Spikes: far better.
    assert np.median(clean_hec) <= 1.5 * np.median(clean_park) + 1e-3
    assert np.median(spiky_hec) * 5 < np.median(spiky_park)
    # Rotation vectors are accepted as by OpenCV.
    hand, camera, X = poses(15, 99, 1e-4, 1e-4)
    Rg, tg, Rc, tc = cv2_inputs(hand, camera)
    rv = [cv2.Rodrigues(r)[0] for r in Rg]
    R, _ = hec.calibrate_hand_eye(rv, tg, Rc, tc)
    assert angle_deg(R, X[:3, :3]) < 0.05


def test_bad_shapes_and_non_finite_input_raise_value_error():
    hand, camera, _ = poses(10, 2)
    with pytest.raises(ValueError, match="shape"):
        hec.calibrate(hand[:, :3, :], camera)
    with pytest.raises(ValueError, match="9 poses|10 poses"):
        hec.calibrate(hand, camera[:9])
    bad = hand.copy()
    bad[4, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"base_T_hand\[4\]: non-finite"):
        hec.calibrate(bad, camera)
    sheared = camera.copy()
    sheared[2, 0, 1] += 0.05
    with pytest.raises(ValueError, match=r"camera_T_target\[2\]: the upper-left 3x3 block is not a rotation"):
        hec.calibrate(hand, sheared)
    with pytest.raises(ValueError, match="setup"):
        hec.calibrate(hand, camera, setup="eye-on-shoulder")
    with pytest.raises(TypeError, match="unexpected keyword"):
        hec.calibrate(hand, camera, thresold=1)
    with pytest.raises(ValueError, match=r"t_gripper2base\[0\]"):
        hec.calibrate_hand_eye([np.eye(3)] * 3, [np.zeros(2)] * 3, [np.eye(3)] * 3, [np.zeros(3)] * 3)


def test_degenerate_data_raise_calibration_error_with_its_kind():
    # Every robot rotation about one axis: the rotation about it is undetermined.
    X = transform(rotation([0.3, -0.5, 0.8], 0.7), [0.02, -0.01, 0.05])
    Y = transform(np.eye(3), [0.6, 0.1, 0.0])
    hand = np.array([transform(rotation([0, 0, 1], 0.3 * i), [0.1 * i, 0.05 * i * i, 0.2]) for i in range(8)])
    camera = np.array([np.linalg.inv(H @ X) @ Y for H in hand])
    with pytest.raises(hec.CalibrationError) as e:
        hec.calibrate(hand, camera)
    assert e.value.kind == "degenerate"
    assert "parallel" in str(e.value)
    with pytest.raises(hec.CalibrationError) as e:
        hec.calibrate(hand[:2], camera[:2])
    assert e.value.kind == "too_few_frames"


def test_rotations_rounded_as_exports_print_them_are_taken_and_said_so_once():
    # Poses printed with 6 decimals (as OpenCV's own calibrateHandEye regression data): not exactly
    # orthonormal. cv2 takes them; so does hec, with a note, and the result is as accurate.
    hand, camera, X = poses(12, 4)
    r_exact = hec.calibrate(hand, camera)
    r = hec.calibrate(np.round(hand, 6), np.round(camera, 6))
    notes = [f for f in r.quality["findings"] if f["code"] == "rotations_projected"]
    assert len(notes) == 1 and not notes[0]["alarming"]
    assert angle_deg(r.X[:3, :3], r_exact.X[:3, :3]) < 1e-3
    R, t = hec.calibrate_hand_eye(list(np.round(hand[:, :3, :3], 6)), list(np.round(hand[:, :3, 3], 6)),
                                  list(np.round(camera[:, :3, :3], 6)), list(np.round(camera[:, :3, 3], 6)))
    assert angle_deg(R, X[:3, :3]) < 1e-3
    # What no rounding explains is refused, named.
    scaled = camera.copy()
    scaled[3, :3, :3] *= 1.01
    with pytest.raises(ValueError, match=r"camera_T_target\[3\]: .*not a rotation .*a scale or a shear"):
        hec.calibrate(hand, scaled)
    mirrored = hand.copy()
    mirrored[5, :3, 0] *= -1
    with pytest.raises(ValueError, match=r"base_T_hand\[5\]: .*reflection"):
        hec.calibrate(mirrored, camera)


def test_the_input_doctor_names_inverted_poses_from_python_too():
    hand, camera, X = poses(15, 6, noise_rad=1e-4, noise_m=1e-4)
    inverted = np.linalg.inv(camera)
    try:
        r = hec.calibrate(hand, inverted)
        findings = r.quality["findings"]
    except hec.CalibrationError as e:
        findings = e.findings
    alarms = [f for f in findings if f["alarming"]]
    assert alarms and alarms[0]["code"] in ("camera_poses_inverted", "robot_poses_inverted", "setup_mismatch")
    assert alarms[0]["fix"].startswith("hec fix ")
    # The correct poses: no alarm.
    assert not [f for f in hec.calibrate(hand, camera).quality["findings"] if f["alarming"]]


def _cli_word(sample):
    """A field's sample value as the command line writes it."""
    v = json.loads(sample)
    return v if isinstance(v, str) else json.dumps(v)


def test_one_request_for_every_front_end_python_and_the_command_line_take_the_same_fields(tmp_path):
    # The same table behind `hec calibrate`'s options, the page's options object and these keywords.
    fields = hec.request_fields()
    keys = [f["key"] for f in fields]
    assert len(keys) == len(set(keys)) >= 19
    help_text = subprocess.run([CLI, "calibrate", "--help"], capture_output=True, text=True).stdout
    for f in fields:
        if f["flag"]:
            assert f["flag"] in help_text, f["flag"]
    # Sessions that take every field: frames with corners (the image criterion's), a robot stream.
    images = tmp_path / "visp.json"
    data = os.path.join(os.path.dirname(__file__), "..", "data", "visp-franka-eye-in-hand")
    assert subprocess.run([CLI, "import", "visp", data, "-o", str(tmp_path / "raw.json")]).returncode == 0
    assert subprocess.run([CLI, "detect", str(tmp_path / "raw.json"), "-o", str(images)]).returncode == 0
    stream = tmp_path / "stream.json"
    assert subprocess.run([CLI, "simulate", "--stream", "--duration", "10", "--seed", "3", "-o", str(stream)]).returncode == 0
    stream_fields = {"time_offset", "max_offset", "max_gap"}
    compared = 0
    for f in fields:
        if not f["flag"]:
            continue
        session = stream if f["key"] in stream_fields else images
        value = json.loads(f["sample"])
        flags = [f["flag"]] if f["value"] == "" else [f["flag"], _cli_word(f["sample"])]
        if f["key"] in ("robot_accuracy", "refine_intrinsics"):
            flags += ["--criterion", "image"]
        extra = {"criterion": "image"} if f["key"] in ("robot_accuracy", "refine_intrinsics") else {}
        if f["key"] == "point_tolerance":  # a tolerance at the working points needs a point
            flags += ["--point", "0,0,200", "--point", "10,0,150"]
            extra = {"point": ["0,0,200", [10, 0, 150]]}
        cli = subprocess.run([CLI, "calibrate", str(session), "--json", *flags], capture_output=True, text=True)
        assert cli.returncode == 0, (f["key"], cli.stderr)
        py = hec.calibrate_session(str(session), **{f["key"]: value}, **extra)
        assert json.loads(cli.stdout) == py.as_dict(), f["key"]
        compared += 1
    assert compared == sum(1 for f in fields if f["flag"])
    # An unknown keyword is refused by name, as Python refuses one; a bad value names the field.
    with pytest.raises(TypeError, match="unexpected keyword argument 'min_angle'"):
        hec.calibrate_session(str(images), min_angle=5)
    with pytest.raises(ValueError, match="max_angle_deg: must lie in 0..180"):
        hec.calibrate_session(str(images), max_angle_deg=200)
