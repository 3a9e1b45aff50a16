#!/usr/bin/env python3
"""Writes DIR/session.json (hec-session version 1) from a ROS-Industrial industrial_calibration
test set in DIR (cal_data.yaml and poses/N.yaml): the robot's wrist pose per frame (metres,
quaternion), the images, the intrinsics and the target its target finder describes (a ChArUco
board or the modified circle grid). Frame index: the number in the files' names.
Usage: python3 tests/data/ros_industrial_session.py tests/data/ros-industrial-charuco"""
import json
import os
import sys

import yaml

folder = sys.argv[1]
cal = yaml.safe_load(open(os.path.join(folder, "cal_data.yaml")))
k = cal["intrinsics"]
t = cal["target_finder"]
if t["type"] == "CharucoGridTargetFinder":
    # OpenCV's CharucoBoard_create(cols, rows, ...); dictionary 10 = DICT_6X6_250.
    assert t["dictionary"] == 10
    target = {"type": "charuco", "squares_x": t["cols"], "squares_y": t["rows"], "square": t["chessboard_dim"],
              "marker": t["aruco_marker_dim"], "dictionary": "DICT_6X6_250"}
    size = (1600, 1200)
elif t["type"] == "ModifiedCircleGridTargetFinder":
    # One larger dot marks the origin.
    target = {"type": "circles", "cols": t["cols"], "rows": t["rows"], "spacing": t["spacing"],
              "asymmetric": False, "marked_origin": True}
    size = (640, 480)
else:
    sys.exit("unknown target finder " + t["type"])


def number(path):
    return int(os.path.basename(path).split(".")[0])


frames = []
for entry in sorted(cal["data"], key=lambda e: number(e["pose"])):
    p = yaml.safe_load(open(os.path.join(folder, entry["pose"])))
    frames.append({
        "index": number(entry["pose"]),
        "base_T_hand": {"q": [p["qw"], p["qx"], p["qy"], p["qz"]], "t": [p["x"], p["y"], p["z"]]},
        "camera_T_target": None,
        "image": entry["image"],
    })
name = "test_set_charuco" if target["type"] == "charuco" else "test_set_10x10"
session = {
    "format": "hec-session",
    "version": 1,
    "length_unit": "m",
    "setup": "eye-in-hand" if not cal["static_camera"] else "eye-to-hand",
    "robot": {"model": "industrial_calibration " + name + " (robot of the ROS-Industrial example)"},
    "camera": {"width": size[0], "height": size[1],
               "K": [k["fx"], 0, k["cx"], 0, k["fy"], k["cy"], 0, 0, 1], "distortion": [0, 0, 0, 0, 0]},
    "target": target,
    "frames": frames,
}
json.dump(session, open(os.path.join(folder, "session.json"), "w"), indent=2)
print("wrote", os.path.join(folder, "session.json") + ":", len(frames), "frames")
