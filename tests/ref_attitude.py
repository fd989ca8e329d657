#!/usr/bin/env python3
"""Reference lever arms for src/align/attitude.rs from scipy's rotations.

scipy.spatial.transform.Rotation.from_euler('ZYX', [heading, pitch, roll])
is the intrinsic Z-Y-X (yaw, pitch, roll) sequence; applied to a body vector
(forward, starboard, down) it gives North-East-Down, written here as ENU.

Run:  pip install scipy && python3 tests/ref_attitude.py
Writes tests/data/attitude_ref.json (committed; cargo test never runs Python).
"""
import json
import os
import random

from scipy.spatial.transform import Rotation

random.seed(16)
cases = []
for _ in range(40):
    lever = [random.uniform(-3, 3), random.uniform(-3, 3), random.uniform(0, 8)]
    h, p, r = random.uniform(0, 360), random.uniform(-20, 20), random.uniform(-30, 30)
    n, e, d = Rotation.from_euler("ZYX", [h, p, r], degrees=True).apply(lever)
    cases.append({"lever_arm_m": lever, "heading_deg": h, "pitch_deg": p, "roll_deg": r,
                  "enu_m": [e, n, -d]})
path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "attitude_ref.json")
with open(path, "w") as f:
    json.dump(cases, f, indent=1)
    f.write("\n")
print(f"wrote {len(cases)} cases to {path}")
