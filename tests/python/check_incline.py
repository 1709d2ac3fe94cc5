"""Reads the frames of scenarios/verification/incline_roll.toml from run.h5 (h5py) and checks the
rolling disk: x(t) = x0 + a t^2 / 2 with a = (2/3) g sin(theta), and omega = -v / r.
Usage: check_incline.py RUN_DIR."""
import sys

import h5py
import numpy as np

with h5py.File(f"{sys.argv[1]}/run.h5", "r") as f:
    frames = [f["frames"][k] for k in sorted(f["frames"].keys())]
    t = np.array([g.attrs["time"] for g in frames])
    x = np.array([g["position"][0, 0] for g in frames])
    vx = np.array([g["velocity"][0, 0] for g in frames])
    om = np.array([g["omega"][0] for g in frames])
    r = frames[0]["radius"][0]
# The disk lands within 0.09 s; fit the rolling part.
sel = t >= 0.09
a = 2.0 * np.polyfit(t[sel], x[sel], 2)[0]
expected = 2.0 / 3.0 * 9.81 * np.sin(0.2)
if abs(a - expected) > 0.01 * expected:
    print(f"FAIL: a = {a}, expected {expected}")
    sys.exit(1)
slip = np.max(np.abs(vx[sel] + om[sel] * r))
if slip > 2e-2 * np.max(np.abs(vx[sel])):
    print(f"FAIL: slip velocity {slip}")
    sys.exit(1)
print(f"ok: a = {a:.5f} m/s^2 (expected {expected:.5f}), slip below 2 % of the speed")
