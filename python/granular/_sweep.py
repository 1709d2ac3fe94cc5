"""Parameter sweeps on Dask: every case a task that runs into its own directory.

Each case's run goes to a temporary directory beside its final one and is renamed when
complete, so a case's directory always holds a finished run; a case whose directory exists is
skipped (an interrupted or extended sweep is started again with the same call). A failing case
is retried ``retries`` times by Dask (a worker that dies mid-run has its task rescheduled by the
scheduler) and then reported, without stopping the others. One sweep per output directory at a
time: it removes the temporaries it finds there.

From the command line, e.g. the thesis matrix on a local cluster or a scheduler::

    python -m granular.sweep scenarios/thesis --out runs/thesis [--scheduler tcp://host:8786]
"""

import json
import os
import shutil
import sys
import uuid

__all__ = ["sweep", "run_case", "main"]

TMP_MARK = ".tmp-"


def run_case(scenario, overrides, final_dir, threads=1, backend=None):
    """One case (a Dask task): runs ``scenario`` with ``overrides`` (``KEY=VALUE`` strings)
    into a temporary directory and renames it to ``final_dir``; returns the summary."""
    from . import _run

    parent = os.path.dirname(final_dir)
    tmp = os.path.join(parent, f".{os.path.basename(final_dir)}{TMP_MARK}{uuid.uuid4().hex[:8]}")
    try:
        summary = _run(scenario, out=tmp, threads=threads, backend=backend,
                       overrides=list(overrides), progress=False)
        os.replace(tmp, final_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary["run_dir"] = final_dir
    return summary


def _read_summary(d):
    with open(os.path.join(d, "summary.json"), encoding="utf-8") as f:
        return json.load(f)


def _remove_temporaries(out):
    for name in os.listdir(out):
        if name.startswith(".") and TMP_MARK in name:
            shutil.rmtree(os.path.join(out, name), ignore_errors=True)


def _plan(base, cases, out):
    """(name, scenario, overrides, final dir) per case: dicts are ``case-NNN``, files their
    stem."""
    from . import InputError, override_strings

    plan, taken = [], set()
    for k, case in enumerate(cases):
        if isinstance(case, dict):
            if base is None:
                raise InputError(f"cases[{k}] is a dict of overrides: expected a base scenario")
            scenario, overrides, name = os.fspath(base), override_strings(case), f"case-{k:03d}"
        elif isinstance(case, (str, os.PathLike)):
            scenario, overrides = os.fspath(case), []
            name = os.path.splitext(os.path.basename(scenario))[0]
        else:
            raise InputError(
                f"cases[{k}] = {case!r} is invalid: expected a dict of scenario keys or a "
                "scenario file"
            )
        if name in taken:
            name = f"{name}-{k:03d}"
        taken.add(name)
        plan.append((name, scenario, overrides, os.path.join(os.fspath(out), name)))
    return plan


def sweep(base, cases, out, client=None, threads=1, backend=None, retries=2):
    """Runs every case of a sweep on Dask and returns the table of cases, one dict per case in
    order: ``case`` (its directory's name), ``dir``, ``scenario``, ``overrides``, ``status``
    ("ran"; "skipped": complete already; "failed"), ``summary`` (summary.json; None when
    failed) and ``error`` (the text, when failed).

    ``base``: a scenario file; ``cases``: dicts of scenario keys to values (applied to
    ``base`` as ``--set`` does; directories ``case-NNN``), or scenario files (run as they are;
    directories named by the file's stem; ``base`` may then be None). ``client``: any
    ``dask.distributed.Client`` (e.g. of a ``dask_jobqueue.SLURMCluster``); without one a
    ``LocalCluster`` of one single-threaded worker process a core (``threads`` per run: a worker
    per ``threads`` cores) is started for the sweep and closed after it.
    """
    from dask.distributed import Client, LocalCluster, wait

    plan = _plan(base, list(cases), out)
    os.makedirs(out, exist_ok=True)
    _remove_temporaries(out)
    results, todo = [], []
    for name, scenario, overrides, final in plan:
        row = {"case": name, "dir": final, "scenario": scenario, "overrides": overrides,
               "status": None, "summary": None, "error": None}
        if os.path.exists(os.path.join(final, "summary.json")):
            row["status"], row["summary"] = "skipped", _read_summary(final)
        else:
            # A directory without a summary is no finished case (e.g. emptied by hand): run it.
            shutil.rmtree(final, ignore_errors=True)
            todo.append(row)
        results.append(row)
    if not todo:
        return results
    own = client is None
    if own:
        workers = max(1, (os.cpu_count() or 1) // max(1, threads))
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [
            client.submit(run_case, r["scenario"], r["overrides"], r["dir"], threads, backend,
                          retries=retries, pure=False,
                          key=f"granular-{r['case']}-{uuid.uuid4().hex[:8]}")
            for r in todo
        ]
        wait(futures)
        for r, f in zip(todo, futures):
            if f.status == "finished":
                r["status"], r["summary"] = "ran", f.result()
            else:
                r["status"], r["error"] = "failed", str(f.exception())
    finally:
        if own:
            client.close()
            cluster.close()
        _remove_temporaries(out)
    return results


def main(argv=None):
    """``python -m granular.sweep SCENARIO... --out DIR``: runs scenario files (or every
    ``*.toml`` of a directory, e.g. ``scenarios/thesis``) as a sweep, prints one line per case
    and writes the table to ``DIR/sweep.json``. Exit code 2 for bad input, 1 when a case
    failed."""
    import argparse

    from . import InputError

    ap = argparse.ArgumentParser(prog="python -m granular.sweep", description=main.__doc__)
    ap.add_argument("scenarios", nargs="+", help="scenario files or directories of them")
    ap.add_argument("--out", required=True, help="the sweep's directory (a run directory a case)")
    ap.add_argument("--base", help="a base scenario for --case overrides")
    ap.add_argument("--scheduler", help="a Dask scheduler's address (default: a local cluster)")
    ap.add_argument("--threads", type=int, default=1, help="worker threads per run (default 1)")
    ap.add_argument("--retries", type=int, default=2, help="retries of a failing case (default 2)")
    args = ap.parse_args(argv)
    files = []
    for s in args.scenarios:
        if os.path.isdir(s):
            files += sorted(os.path.join(s, f) for f in os.listdir(s) if f.endswith(".toml"))
        elif os.path.isfile(s):
            files.append(s)
        else:
            print(f"error: {s}: no such file or directory: expected a scenario file or a "
                  "directory of them", file=sys.stderr)
            return 2
    if args.threads < 1:
        print(f"error: --threads {args.threads} is invalid: expected >= 1", file=sys.stderr)
        return 2
    client = None
    if args.scheduler:
        from dask.distributed import Client

        client = Client(args.scheduler)
    try:
        rows = sweep(args.base, files, args.out, client=client, threads=args.threads,
                     retries=args.retries)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for r in rows:
        tail = r["summary"]["state_hash"] if r["summary"] else r["error"]
        print(f"{r['case']}: {r['status']}: {tail}")
    table = os.path.join(args.out, "sweep.json")
    with open(table + ".tmp", "w", encoding="utf-8") as f:
        json.dump(rows, f, indent=1)
    os.replace(table + ".tmp", table)
    return 1 if any(r["status"] == "failed" for r in rows) else 0

