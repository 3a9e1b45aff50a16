#!/usr/bin/env python3
"""Writes session.json (hec-session version 1) from the published cal_data.yaml and poses/N.yaml:
the robot's wrist pose per frame (metres, quaternion), the images, the nominal intrinsics and
the modified circle grid the target finder describes (its one larger dot marks the origin). Run from this folder: python3 make_session.py"""
import json
import yaml

cal = yaml.safe_load(open("cal_data.yaml"))
k = cal["intrinsics"]
t = cal["target_finder"]
frames = []
# Frame index: the number in the files' names (poses/N.yaml, images/N.jpg), in that order.
entries = sorted(cal["data"], key=lambda e: int(e["pose"].split("/")[-1].split(".")[0]))
for entry in entries:
    i = int(entry["pose"].split("/")[-1].split(".")[0])
    p = yaml.safe_load(open(entry["pose"]))
    frames.append({
        "index": i,
        "base_T_hand": {"q": [p["qw"], p["qx"], p["qy"], p["qz"]], "t": [p["x"], p["y"], p["z"]]},
        "camera_T_target": None,
        "image": entry["image"],
    })
session = {
    "format": "hec-session",
    "version": 1,
    "length_unit": "m",
    "setup": "eye-in-hand",
    "robot": {"model": "industrial_calibration test_set_10x10 (robot of the ROS-Industrial example)"},
    "camera": {"width": 640, "height": 480,
               "K": [k["fx"], 0, k["cx"], 0, k["fy"], k["cy"], 0, 0, 1], "distortion": [0, 0, 0, 0, 0]},
    "target": {"type": "circles", "cols": t["cols"], "rows": t["rows"], "spacing": t["spacing"],
               "asymmetric": False, "marked_origin": True},
    "frames": frames,
}
json.dump(session, open("session.json", "w"), indent=2)
print("wrote session.json:", len(frames), "frames")
