"""Summarises scripts/calibration_study.sh's runs: the packing, E' and the 2 kPa shear secants
(on the shear plane's normal stress and on the lid's nominal one, as the thesis and BS 1377
take it), each variant's mean and standard deviation over its seeds."""
import json
import math
import pathlib
import re
import statistics
import sys

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "calibration/study")
groups = {}
for f in sorted(out.glob("*.json")):
    name = f.stem
    key = re.sub(r"_seed\d+$", "", name)
    groups.setdefault(key, []).append(json.loads(f.read_text()))


def stat(xs, fmt):
    if len(xs) == 1:
        return fmt.format(xs[0])
    return (fmt + " +/- " + fmt + " (n={})").format(statistics.mean(xs), statistics.stdev(xs), len(xs))


for key, runs in groups.items():
    if key.startswith("density"):
        r = [x["rounds"][-1] for x in runs]
        print(f"{key:28s} porosity {stat([x['porosity'] for x in r], '{:.4f}')}, "
              f"coordination {stat([x['coordination'] for x in r], '{:.2f}')} "
              f"(grains {stat([x['coordination_grains'] for x in r], '{:.2f}')}), "
              f"bulk density {stat([x['bulk_density'] for x in r], '{:.1f}')} kg/m^3")
    elif key.startswith("oedometer"):
        print(f"{key:28s} E' {stat([x['confined_modulus'] / 1e6 for x in runs], '{:.3f}')} MPa, "
              f"loops {[[round(m / 1e6, 3) for m in x['loop_moduli']] for x in runs]}, "
              f"E'A/L0 {stat([x['global_over_kn'] for x in runs], '{:.2f}')} kn")
    elif key.startswith("shear"):
        tests = [t for x in runs for t in x["tests"]]
        plane = [t["peak_angle_deg"] for t in tests]
        nominal = [math.degrees(math.atan(t["peak_shear_stress"] / t["normal_stress"])) for t in tests]
        print(f"{key:28s} secant on the plane {stat(plane, '{:.1f}')} deg, "
              f"on the lid (nominal) {stat(nominal, '{:.1f}')} deg, "
              f"plane stress {stat([t['plane_normal_stress'] for t in tests], '{:.0f}')} Pa")
