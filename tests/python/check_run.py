"""Reads a granular run directory back with h5py and VTK's own XML reader and checks it against
series.csv and summary.json. Usage: check_run.py RUN_DIR. Exits non-zero with a message on the
first mismatch; prints 'ok: ...' when everything agrees."""
import csv
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np
# Only VTK's XML readers: no rendering modules (and so no OpenGL libraries) are loaded.
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def read_vtp(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK reader error {r.GetErrorCode()}")
    return r.GetOutput()


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def main(run):
    run = Path(run)
    with open(run / "series.csv") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    if not data:
        fail("series.csv has no rows")
    summary = json.loads((run / "summary.json").read_text())
    scenario_text = (run / "scenario.toml").read_text()

    with h5py.File(run / "run.h5", "r") as h5:
        if h5.attrs["scenario"] != scenario_text:
            fail("run.h5 scenario attribute differs from scenario.toml")
        if int(h5.attrs["scenario_version"]) != 1:
            fail("scenario_version")
        cols = h5["series"].attrs["columns"].split(",")
        if cols != header:
            fail(f"run.h5 series columns differ from the CSV header: {cols[:5]} vs {header[:5]}")
        for k, c in enumerate(header):
            ds = h5["series"][c][:]
            if len(ds) != len(data):
                fail(f"series/{c}: {len(ds)} rows, CSV has {len(data)}")
            for i, v in enumerate(ds):
                if not same(float(v), data[i][k]):
                    fail(f"series/{c}[{i}] = {v!r}, CSV has {data[i][k]!r}")
        frames = sorted(h5["frames"].keys())
        if len(frames) != summary["frames"]:
            fail(f"{len(frames)} frames in run.h5, summary says {summary['frames']}")
        for name in frames:
            g = h5["frames"][name]
            pos, rad, vel = g["position"][:], g["radius"][:], g["velocity"][:]
            body = g["body_id"][:]
            if pos.shape != (len(rad), 2) or vel.shape != (len(rad), 2):
                fail(f"frame {name}: shapes {pos.shape} {vel.shape} {rad.shape}")
            pd = read_vtp(run / "frames" / f"particles_{name}.vtp")
            pts = vtk_to_numpy(pd.GetPoints().GetData())
            if pts.shape[0] != len(rad):
                fail(f"frame {name}: {pts.shape[0]} VTK points, {len(rad)} in run.h5")
            if not (np.array_equal(pts[:, 0], pos[:, 0]) and np.array_equal(pts[:, 1], pos[:, 1])):
                fail(f"frame {name}: VTK points differ from run.h5 positions")
            pdata = pd.GetPointData()
            if not np.array_equal(vtk_to_numpy(pdata.GetArray("radius")), rad):
                fail(f"frame {name}: VTK radius differs")
            if not np.array_equal(vtk_to_numpy(pdata.GetArray("body_id")), body):
                fail(f"frame {name}: VTK body_id differs")
            v3 = vtk_to_numpy(pdata.GetArray("velocity"))
            if not np.array_equal(v3[:, :2], vel):
                fail(f"frame {name}: VTK velocity differs")

        # The final frame and the final row are at the same step: the wall-contact forces of
        # the frame, summed per wall body (element -> body from the walls .vtp), must give the
        # body forces of the series.
        last = h5["frames"][frames[-1]]
        step = int(last.attrs["step"])
        row = data[-1]
        if int(row[header.index("step")]) != step or step != summary["steps"]:
            fail(f"final frame step {step}, final row step {row[header.index('step')]}, summary {summary['steps']}")
        walls = read_vtp(run / "frames" / f"walls_{frames[-1]}.vtp")
        elem_body = vtk_to_numpy(walls.GetCellData().GetArray("wall_body"))
        names = [t["name"] for t in summary["tools"]]
        elem = last["wall_contact_element"][:]
        force = last["wall_contact_force"][:]
        checked = 0
        for b, name in enumerate(names):
            sel = elem_body[elem] == b if len(elem) else np.zeros(0, bool)
            fx, fy = force[sel, 0].sum() if len(elem) else 0.0, force[sel, 1].sum() if len(elem) else 0.0
            sx, sy = row[header.index(f"{name}.fx")], row[header.index(f"{name}.fy")]
            scale = max(1e-9, abs(sx) + abs(sy))
            if abs(fx - sx) > 1e-9 * scale or abs(fy - sy) > 1e-9 * scale:
                fail(f"{name}: contact forces sum to ({fx}, {fy}), series has ({sx}, {sy})")
            if [sx, sy] != summary["tools"][b]["force"]:
                fail(f"{name}: summary force {summary['tools'][b]['force']} vs series ({sx}, {sy})")
            checked += 1
        if len(last["radius"]) != summary["pebbles"]:
            fail("pebble count")
        e = summary["energy"]
        for term in ["boundary", "body", "strain", "kinetic", "friction", "damping", "residual"]:
            if not same(e[term], row[header.index(f"energy.{term}")]):
                fail(f"energy.{term}: summary {e[term]} vs series {row[header.index('energy.' + term)]}")
    print(f"ok: {len(data)} rows x {len(header)} columns, {len(frames)} frames, {checked} wall bodies")


if __name__ == "__main__":
    main(sys.argv[1])
