"""What the Python package costs, measured side by side on this machine in one run:

1. stepping from Python (``sim.step(CHUNK)`` in a loop, timed around the loop) against the CLI
   (``granular run``, its summary's stepping time) on the benchmark bed at 10,000 disks
   (``scenarios/settle_box.toml`` scaled as ``granular bench --preset settle-10k``: a 0.25 m
   box, 10,000 disks), the same steps, frames and checkpoints off in both;
2. a 4-case sweep (``tests/good/tiny_push.toml``, seeds 1-4) on a LocalCluster of two
   single-threaded workers against the same four runs one after another.

Medians of ``--reps`` repetitions; prints one JSON object.
Usage: .venv/bin/python python/benches/python_cost.py [--reps 3] [--threads 2] [--chunk 100]
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import granular

ROOT = pathlib.Path(__file__).resolve().parents[2]


def bed_10k(steps):
    text = (ROOT / "scenarios" / "settle_box.toml").read_text()
    text = text.replace("0.07905694150420949", "0.25").replace("0.1333", "0.42")
    text = text.replace("count = 1000\n", "count = 10000\n").replace("steps = 20000", f"steps = {steps}")
    text = text.replace("frame_every = 5000", "frame_every = 0")
    return text.replace("checkpoint_every = 5000", f"checkpoint_every = {steps}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--steps", type=int, default=10000)
    args = ap.parse_args()
    binary = ROOT / "target" / "release" / "granular"
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="granular-pycost-"))
    scenario = tmp / "bed_10k.toml"
    scenario.write_text(bed_10k(args.steps))
    py, cli, hashes = [], [], set()
    for rep in range(args.reps):
        sim = granular.load(scenario).build(threads=args.threads)
        disks = len(sim.radii)
        t0 = time.perf_counter()
        while sim.step(args.chunk) != "finished":
            pass
        py.append(time.perf_counter() - t0)
        hashes.add(sim.state_hash())
        out = tmp / f"cli{rep}"
        subprocess.run([str(binary), "run", str(scenario), "--out", str(out), "--quiet",
                        "--threads", str(args.threads)], check=True)
        summary = json.loads((out / "summary.json").read_text())
        cli.append(summary["wall_clock_s"])
        hashes.add(summary["state_hash"])
    steps = args.steps
    seq, swp = [], []
    cases = [{"simulation.seed": s} for s in (1, 2, 3, 4)]
    from dask.distributed import Client, LocalCluster

    for rep in range(args.reps):
        t0 = time.perf_counter()
        for k, c in enumerate(cases):
            granular.run(ROOT / "tests" / "good" / "tiny_push.toml", out=tmp / f"seq{rep}_{k}",
                         overrides=c, threads=1)
        seq.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        t1 = time.perf_counter()
        rows = granular.sweep(ROOT / "tests" / "good" / "tiny_push.toml", cases,
                              out=tmp / f"sweep{rep}", client=client)
        t2 = time.perf_counter()
        client.close()
        cluster.close()
        assert all(r["status"] == "ran" for r in rows)
        swp.append((t2 - t1, t1 - t0))
    med = statistics.median
    print(json.dumps({
        "date": time.strftime("%Y-%m-%d"),
        "threads": args.threads,
        "disks": disks,
        "steps": steps,
        "chunk": args.chunk,
        "same_state_hash": len(hashes) == 1,
        "python_s": med(py),
        "cli_s": med(cli),
        "python_over_cli": med(py) / med(cli),
        "python_disk_steps_per_s": disks * steps / med(py),
        "sweep_4_cases_s": med(s for s, _ in swp),
        "cluster_start_s": med(c for _, c in swp),
        "sequential_4_cases_s": med(seq),
        "sequential_over_sweep": med(seq) / med(s for s, _ in swp),
    }, indent=1))


if __name__ == "__main__":
    main()
