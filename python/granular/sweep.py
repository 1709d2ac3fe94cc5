"""Parameter sweeps on Dask: every case a task that runs into its own directory.

Each case's run goes to a temporary directory beside its final one and is renamed when
complete, so a directory named ``case-NNN`` always holds a finished run; a case whose directory
exists is skipped (a sweep that was interrupted or extended is started again with the same
call). A failing case is retried ``retries`` times by Dask and then reported, without stopping
the others.
"""

import json
import os
import shutil
import uuid

__all__ = ["sweep", "run_case"]


def _case_name(k):
    return f"case-{k:03d}"


def run_case(base, overrides, final_dir, threads=1, backend=None):
    """One case (a Dask task): runs ``base`` with ``overrides`` (``KEY=VALUE`` strings) into a
    temporary directory and renames it to ``final_dir``; returns the summary."""
    from . import _run

    parent = os.path.dirname(final_dir)
    tmp = os.path.join(parent, f".{os.path.basename(final_dir)}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        summary = _run(base, out=tmp, threads=threads, backend=backend, overrides=list(overrides),
                       progress=False)
        os.replace(tmp, final_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary["run_dir"] = final_dir
    return summary


def _read_summary(d):
    with open(os.path.join(d, "summary.json"), encoding="utf-8") as f:
        return json.load(f)


def sweep(base, cases, out, client=None, threads=1, backend=None, retries=2):
    """Runs every case of a sweep on Dask and returns one dict per case, in order:
    ``case`` (its directory name), ``dir``, ``scenario``, ``overrides``, ``status`` ("ran",
    "skipped": complete already, or "failed"), ``summary`` (summary.json, None when failed)
    and ``error`` (the text, when failed).

    ``base``: a scenario file; ``cases``: a list of dicts of scenario keys to values (applied
    to ``base`` as ``--set`` does), or a list of scenario files (run as they are). ``client``: a
    ``dask.distributed.Client``; without one a local cluster in this process is started for
    the sweep. ``threads``: worker threads per run.
    """
    from . import InputError, override_strings

    from dask.distributed import Client, LocalCluster

    cases = list(cases)
    os.makedirs(out, exist_ok=True)
    plan = []
    for k, case in enumerate(cases):
        if isinstance(case, dict):
            scenario, overrides = os.fspath(base), override_strings(case)
        elif isinstance(case, (str, os.PathLike)):
            scenario, overrides = os.fspath(case), []
        else:
            raise InputError(
                f"cases[{k}] = {case!r} is invalid: expected a dict of scenario keys or a "
                "scenario file"
            )
        final = os.path.join(os.fspath(out), _case_name(k))
        plan.append((_case_name(k), scenario, overrides, final))
    results = []
    todo = []
    for name, scenario, overrides, final in plan:
        row = {"case": name, "dir": final, "scenario": scenario, "overrides": overrides,
               "status": None, "summary": None, "error": None}
        if os.path.exists(os.path.join(final, "summary.json")):
            row["status"], row["summary"] = "skipped", _read_summary(final)
        else:
            # A directory without a summary is not a finished case (e.g. removed by hand
            # mid-way): run it again.
            shutil.rmtree(final, ignore_errors=True)
            todo.append(row)
        results.append(row)
    if not todo:
        return results
    own = client is None
    if own:
        cluster = LocalCluster(n_workers=1, threads_per_worker=max(1, os.cpu_count() // threads),
                               processes=False, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [
            client.submit(run_case, r["scenario"], r["overrides"], r["dir"], threads, backend,
                          retries=retries, pure=False, key=f"granular-{r['case']}-{uuid.uuid4().hex[:8]}")
            for r in todo
        ]
        from dask.distributed import wait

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
    return results
