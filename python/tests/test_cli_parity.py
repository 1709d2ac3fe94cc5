"""What the package shares with the CLI: the error texts, the run directory, the soil numbers;
reading a run back."""

import json
import pathlib

import numpy as np
import pytest

import granular
from conftest import ROOT, TINY_PUSH, cli

BAD = sorted((ROOT / "tests" / "bad").glob("*.toml"))


@pytest.mark.parametrize("path", BAD[:12], ids=lambda p: p.stem)
def test_a_bad_scenario_raises_the_cli_s_located_message(path, granular_bin):
    code, _, err = cli(granular_bin, "check", path, "--no-timing")
    assert code == 2
    with pytest.raises(granular.InputError) as e:
        granular.load(path).build()
    # The CLI prints "error: " and the message; the exception carries the same text.
    assert str(e.value) in err, (str(e.value), err)
    assert str(e.value).startswith(str(path))


def test_a_scenario_from_text_is_located_in_its_name():
    text = TINY_PUSH.read_text().replace("kn = 9.0e5", "kn = -9.0e5")
    with pytest.raises(granular.InputError, match=r"^mine\.toml:\d+:\d+: .*kn"):
        granular.loads(text, name="mine.toml")
    over = granular.loads(TINY_PUSH.read_text(), overrides=["simulation.seed=8"])
    assert "seed = 8" in over.text


def test_run_writes_what_granular_run_writes(tmp_path, granular_bin):
    # A shipped scenario (the benchmark bed at 1,000 disks, frames every 5,000 steps).
    shipped = ROOT / "scenarios" / "settle_box.toml"
    summary = granular.run(shipped, out=tmp_path / "py", threads=2)
    code, _, err = cli(granular_bin, "run", shipped, "--out", tmp_path / "cli", "--quiet",
                       "--threads", "2")
    assert code == 0, err
    files = lambda d: sorted(str(p.relative_to(d)) for p in pathlib.Path(d).rglob("*") if p.is_file())
    assert files(tmp_path / "py") == files(tmp_path / "cli")
    assert "frames/particles_00004.vtp" in files(tmp_path / "py")
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert summary["state_hash"] == cli_summary["state_hash"]
    # The state the test suite recorded for this scenario (tests/recorded_runs.txt).
    recorded = dict(line.split()[:2] for line in (ROOT / "tests" / "recorded_runs.txt").read_text().splitlines()
                    if line.strip() and not line.startswith("#"))
    assert summary["state_hash"] == recorded["scenarios/settle_box.toml"]
    assert summary["run_dir"] == str(tmp_path / "py")
    assert (tmp_path / "py" / "series.csv").read_text() == (tmp_path / "cli" / "series.csv").read_text()
    with pytest.raises(granular.InputError, match="already holds a run"):
        granular.run(shipped, out=tmp_path / "py")
    # Overrides as a dict are the CLI's --set.
    a = granular.run(TINY_PUSH, out=tmp_path / "a", overrides={"simulation.seed": 3})
    code, _, err = cli(granular_bin, "run", TINY_PUSH, "--out", tmp_path / "b", "--quiet",
                       "--set", "simulation.seed=3")
    assert code == 0, err
    assert a["state_hash"] == json.loads((tmp_path / "b" / "summary.json").read_text())["state_hash"]


def test_stage_bars_draw_one_bar_per_stage(tmp_path):
    made = []

    class Bar:  # tqdm's interface as _StageBars uses it
        def __init__(self, total, desc, unit):
            self.total, self.desc, self.n, self.closed = total, desc, 0, False
            made.append(self)

        def set_postfix_str(self, text, refresh):
            self.postfix = text

        def refresh(self):
            assert self.n <= self.total

        def close(self):
            self.closed = True

    granular.run(TINY_PUSH, out=tmp_path / "r", progress=granular._StageBars(Bar))
    assert [b.desc for b in made] == ["fill (1/2)", "push (2/2)"]
    assert all(b.closed for b in made)
    assert made[1].total == 3000


def test_read_run_gives_the_series_and_frames(tmp_path):
    calls = []
    granular.run(TINY_PUSH, out=tmp_path / "r", progress=lambda *a: calls.append(a))
    # The progress callback saw both stages in order, each from its start, time advancing.
    assert [c[2] for c in calls][0] == "fill" and calls[-1][2] == "push"
    assert {c[2] for c in calls} == {"fill", "push"}
    assert all(c[1] == 2 and 0 <= c[3] <= c[4] for c in calls)
    assert all(b[5] >= a[5] for a, b in zip(calls, calls[1:]))
    r = granular.read_run(tmp_path / "r")
    assert r.summary["complete"] is True
    n = r.summary["rows"]
    assert all(len(r.series[c]) == n for c in r.columns)
    assert r.columns[:3] == ["time", "step", "stage"]
    assert np.all(np.diff(r.series["time"]) > 0)
    # The blade's x displacement in the series is its prescribed motion, 0.2 m/s in the push.
    push = r.series["stage"] == 1
    dx = np.diff(r.series["blade.dx"][push]) / np.diff(r.series["time"][push])
    np.testing.assert_allclose(dx, 0.2, rtol=1e-9)
    assert len(r.frames) == r.summary["frames"]
    last = r.frames[-1]
    assert last["step"] == r.summary["steps"]
    assert last["position"].shape == (r.summary["pebbles"], 2)
    with pytest.raises(granular.InputError, match="holds no complete run"):
        granular.read_run(tmp_path)


@pytest.mark.parametrize("model", granular.soil.MODELS)
def test_soil_models_give_the_cli_s_numbers(model, granular_bin):
    delta = 0 if model == "rankine" else 15  # Rankine's wall is smooth
    code, out, err = cli(granular_bin, "soil", model, "--phi", 30, "--delta", delta, "--depth",
                         0.1, "--velocity", 0.5, "--json")
    assert code == 0, err
    want = json.loads(out)
    got = getattr(granular.soil, model)(phi_deg=30, delta_deg=delta, depth=0.1, velocity=0.5)
    assert got == want


def test_rankine_is_the_passive_earth_pressure():
    # Kp = (1 + sin phi) / (1 - sin phi) = 3 at phi = 30 deg; F = Kp gamma h^2 B / 2.
    got = granular.soil.rankine(phi_deg=30, delta_deg=0, depth=0.1, width=0.2, density=1000)
    assert got["Kp"] == pytest.approx(3.0, rel=1e-12)
    assert got["Fx"] == pytest.approx(0.5 * 3.0 * 1000 * 9.81 * 0.1**2 * 0.2, rel=1e-12)
    with pytest.raises(granular.InputError, match="phi"):
        granular.soil.coulomb(phi_deg=95)
    with pytest.raises(granular.InputError, match="depht is not a parameter"):
        granular.soil.coulomb(depht=0.1)
    with pytest.raises(granular.InputError, match="density = 'heavy' is invalid"):
        granular.soil.coulomb(density="heavy")


def test_analyse_gives_the_cli_s_analyses(tmp_path, granular_bin):
    scenario = ROOT / "tests" / "good" / "analysis_blade.toml"
    granular.run(scenario, out=tmp_path / "a")
    got = granular.analyse(tmp_path / "a")
    code, out, err = cli(granular_bin, "analyse", tmp_path / "a", "--json")
    assert code == 0, err
    assert got == json.loads(out)
    assert got["tool"] == "blade"
    # The summary carries the analysis the run wrote, as read back.
    assert granular.read_run(tmp_path / "a").summary["analysis"]["tool"] == "blade"
    with pytest.raises(granular.InputError, match="nothing to analyse"):
        granular.run(TINY_PUSH, out=tmp_path / "t")
        granular.analyse(tmp_path / "t")


def test_an_error_in_the_progress_callback_stops_the_run_and_is_raised(tmp_path):
    def fail(*_):
        raise ZeroDivisionError("in the callback")

    with pytest.raises(ZeroDivisionError, match="in the callback"):
        granular.run(TINY_PUSH, out=tmp_path / "x", progress=fail)
    # Stopped after its checkpoint, as Ctrl-C stops it: resumable, not complete.
    assert (tmp_path / "x" / "checkpoint.bin").exists()
    assert not (tmp_path / "x" / "summary.json").exists()


def test_validate_lists_the_thesis_claims_missing_without_results(tmp_path):
    claims = granular.validate(results=tmp_path, scenarios=ROOT / "scenarios" / "thesis",
                               materials=ROOT / "materials")
    assert len(claims) >= 60
    for c in claims:
        assert {"claim", "source", "thesis", "measured", "status"} <= set(c)
        if not c["group"].startswith("Soil mechanics"):
            assert c["status"] == "missing" and c["measured"] is None, c
    (rankine,) = [c for c in claims if "gives Rankine's force" in c["claim"]]
    assert rankine["status"] == "pass" and abs(rankine["measured"] - 1.0) < 1e-6
    with pytest.raises(granular.InputError, match="results = .*expected a directory"):
        granular.validate(results=TINY_PUSH)
