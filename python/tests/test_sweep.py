"""Sweeps on Dask: each case once, in its own directory, retried, skipped when complete."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

import granular
from conftest import ROOT, TINY_PUSH


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_a_sweep_survives_a_worker_killed_mid_run_and_a_rerun_skips_it(tmp_path, client):
    cases = [{"simulation.seed": s} for s in (1, 2, 3, 4)]
    out = tmp_path / "sweep"
    got, killed = {}, {}

    def kill_a_busy_worker():
        # Once both workers are inside a run (two temporaries), SIGKILL one of them: its task is
        # lost mid-run and the scheduler gives it to a worker again.
        deadline = time.time() + 60
        while time.time() < deadline:
            if out.exists() and sum(".tmp-" in n for n in os.listdir(out)) >= 2:
                pids = client.run(os.getpid)
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed["pid"] = victim
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    got["rows"] = granular.sweep(TINY_PUSH, cases, out=out, client=client, retries=1)
    killer.join()
    assert "pid" in killed, "both workers were never busy at once"
    rows = got["rows"]
    assert [r["status"] for r in rows] == ["ran"] * 4, [r["error"] for r in rows]
    assert sorted(os.listdir(out)) == ["case-000", "case-001", "case-002", "case-003"]
    assert killed["pid"] not in client.run(os.getpid).values()  # the nanny restarted it
    # Each case is the run its overrides make, whichever worker (and attempt) ran it.
    hashes = [r["summary"]["state_hash"] for r in rows]
    assert len(set(hashes)) == 4
    alone = granular.run(TINY_PUSH, out=tmp_path / "alone", overrides={"simulation.seed": 3})
    assert hashes[2] == alone["state_hash"]
    again = granular.sweep(TINY_PUSH, cases + [{"simulation.seed": 5}], out=out, client=client)
    assert [r["status"] for r in again] == ["skipped"] * 4 + ["ran"]
    assert [r["summary"]["state_hash"] for r in again[:4]] == hashes


def test_a_failing_case_is_reported_and_the_others_run(tmp_path, client):
    cases = [{"simulation.seed": 1}, {"simulation.time_step": -1.0}]
    rows = granular.sweep(TINY_PUSH, cases, out=tmp_path / "s", client=client, retries=1)
    assert [r["status"] for r in rows] == ["ran", "failed"]
    assert "time_step" in rows[1]["error"] and rows[1]["summary"] is None
    assert sorted(os.listdir(tmp_path / "s")) == ["case-000"]  # no temporaries left
    with pytest.raises(granular.InputError, match=r"cases\[0\] = 3 is invalid"):
        granular.sweep(TINY_PUSH, [3], out=tmp_path / "s")


def test_the_command_line_sweeps_scenario_files(tmp_path):
    files = tmp_path / "cases"
    files.mkdir()
    for seed in (1, 2):
        text = TINY_PUSH.read_text().replace("seed = 7", f"seed = {seed}")
        (files / f"push_{seed}.toml").write_text(text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "granular.sweep", str(files), "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert "RuntimeWarning" not in p.stderr
    rows = json.loads((out / "sweep.json").read_text())
    assert [(r["case"], r["status"]) for r in rows] == [("push_1", "ran"), ("push_2", "ran")]
    direct = granular.run(files / "push_2.toml", out=tmp_path / "direct")
    assert rows[1]["summary"]["state_hash"] == direct["state_hash"]
    assert f"push_2: ran: {direct['state_hash']}" in p.stdout
    p = subprocess.run([sys.executable, "-m", "granular.sweep", str(tmp_path / "nope"), "--out",
                        str(out)], capture_output=True, text=True)
    assert p.returncode == 2 and "no such file or directory" in p.stderr
