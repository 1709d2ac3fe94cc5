#!/usr/bin/env python3
"""The stored thesis runs as Markdown tables: blades beside the theories, buckets' fill and shares.

    python3 scripts/thesis_runs.py [RESULTS/runs] [--granular PATH]

Reads each run directory named after a case of scenarios/thesis/ (the layout `granular
validate` reads: `granular run scenarios/thesis/CASE.toml --out RESULTS/runs/CASE`): its
summary.json, analysis/summary.json and, for blades, `granular compare DIR --json` (the DEM's
mean draft over the case's window beside Coulomb, the characteristics and the log-spiral).
Unfinished runs are listed as such. Standard library only.
"""
import json
import os
import subprocess
import sys


def get(d, path, default=None):
    for k in path.split("/"):
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def minutes(s):
    return "-" if s is None else f"{s / 60:.1f}"


def main():
    args = sys.argv[1:]
    exe = "target/release/granular"
    if "--granular" in args:
        k = args.index("--granular")
        exe = args[k + 1]
        del args[k:k + 2]
    runs = args[0] if args else "results/runs"
    cases = set(f[:-5] for f in os.listdir("scenarios/thesis") if f.endswith(".toml"))
    dirs = sorted(d for d in os.listdir(runs) if d in cases)
    blades, buckets = [], []
    for d in dirs:
        path = os.path.join(runs, d)
        try:
            s = json.load(open(os.path.join(path, "summary.json")))
        except (OSError, ValueError):
            print(f"{d}: no summary.json (running or interrupted)", file=sys.stderr)
            continue
        if not s.get("complete"):
            print(f"{d}: not finished", file=sys.stderr)
            continue
        a = json.load(open(os.path.join(path, "analysis", "summary.json")))
        row = dict(case=d, s=s, a=a)
        if d.startswith("blade"):
            out = subprocess.run([exe, "compare", path, "--json"], capture_output=True, text=True)
            row["c"] = json.loads(out.stdout) if out.returncode == 0 else None
            blades.append(row)
        else:
            buckets.append(row)

    print("| case | clumps | steps | wall [min] (threads) | draft 150-250 mm [N] | Coulomb / char. / log-spiral [N] | DEM / char. | app. point / h | body / friction / blade-friction share [%] | rupture angle: 2 % rule / moving zone / char. [deg] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in blades:
        s, a, c = r["s"], r["a"], r["c"]
        pred = {p["method"]: p for p in (c or {}).get("predictions", []) if p.get("valid")}
        fx = lambda m: pred.get(m, {}).get("Fx")
        draft = get(c, "dem/mean_fx")
        ratio = draft / fx("characteristics") if draft and fx("characteristics") else None
        sh = lambda k: None if get(a, f"energy/shares/{k}") is None else 100 * get(a, f"energy/shares/{k}")
        print(
            f"| {r['case']} | {s['particles']:,} | {s['steps']:,} | {minutes(s.get('wall_clock_s'))} ({s.get('threads')}) "
            f"| {fmt(draft, '.1f')} +/- {fmt(get(c, 'dem/std_fx'), '.1f')} "
            f"| {fmt(fx('coulomb'), '.1f')} / {fmt(fx('characteristics'), '.1f')} / {fmt(fx('logspiral'), '.1f')} "
            f"| {fmt(ratio, '.2f')} | {fmt(get(a, 'application_point/mean_height_over_depth_second_half'), '.2f')} "
            f"| {fmt(sh('body'), '.1f')} / {fmt(sh('friction'), '.1f')} / {fmt(sh('wall_share_of_friction'), '.1f')} "
            f"| {fmt(get(a, 'particles/rupture/angle_deg'), '.1f')} / {fmt(get(a, 'particles/rupture/moving_zone/angle_deg'), '.1f')} / "
            f"{fmt(get(a, 'particles/rupture/theories/characteristics/angle_deg'), '.1f')} |"
        )
    if buckets:
        print()
        print("| case | clumps | steps | wall [min] (threads) | full at [bucket lengths] | reduced fill at 2 L / end [%] | total fill at end [%] | BVR | damping + friction / potential / particle-wall friction [% of work] | x part [%] |")
        print("|---|---|---|---|---|---|---|---|---|---|")
    for r in buckets:
        s, a = r["s"], r["a"]
        sh = lambda k: get(a, f"energy/shares/{k}")
        dis = None if sh("damping") is None else 100 * (sh("damping") + sh("friction"))
        pct = lambda k: None if sh(k) is None else 100 * sh(k)
        x = get(a, "energy/x_share_of_tool_work")
        print(
            f"| {r['case']} | {s['particles']:,} | {s['steps']:,} | {minutes(s.get('wall_clock_s'))} ({s.get('threads')}) "
            f"| {fmt(get(a, 'fill_over_travel/full_at_bucket_lengths'), '.2f')} "
            f"| {fmt(get(a, 'fill_over_travel/two_lengths/reduced_percent'), '.1f')} / {fmt(get(a, 'fill/reduced_percent'), '.1f')} "
            f"| {fmt(get(a, 'fill/total_percent'), '.1f')} | {fmt(get(a, 'bvr/bvr'), '.3f')} "
            f"| {fmt(dis, '.1f')} / {fmt(pct('body'), '.1f')} / {fmt(pct('friction_particle_wall'), '.1f')} "
            f"| {fmt(None if x is None else 100 * x, '.1f')} |"
        )


if __name__ == "__main__":
    main()
