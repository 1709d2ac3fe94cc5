"""granular: a 2D discrete element method for granular material cut, pushed and scooped by
tools, with the classical soil-mechanics predictions beside it.

The same library as the ``granular`` command-line tool::

    import granular
    sc = granular.load("scenarios/blade_push.toml")   # or granular.loads(toml_text)
    sim = sc.build(threads=2)                          # backend="gpu" for the GPU
    sim.step(1000)                                     # through the scenario's stages
    sim.positions, sim.radii, sim.energy, sim.state_hash()
    summary = granular.run("scenarios/blade_push.toml", out="runs/blade_push")
    r = granular.read_run("runs/blade_push")           # r.series["time"], r.frames[-1]["position"]
    granular.analyse("runs/blade_push")                # the rig's analyses, as `granular analyse`
    granular.soil.coulomb(phi_deg=30, delta_deg=15, depth=0.1)
    granular.validate(results="results")               # the thesis's claims, as validate.json
    granular.sweep("base.toml", [{"simulation.seed": s} for s in range(4)], out="sweep")

Units are SI; forces are those of the tool on the material (the thesis's convention). Bad
input raises :class:`InputError` (a ``ValueError``) with the CLI's ``FILE:LINE:COL: key: ...``
text; a failed run raises :class:`RunError`. Every array is a copy owned by numpy.
"""

from ._granular import (InputError, RunError, Scenario, Simulation, analyse, load, loads,
                        validate, __version__)
from ._granular import run as _run
from . import soil
from .runs import RunResult, read_run
from ._sweep import sweep

__all__ = [
    "InputError",
    "RunError",
    "RunResult",
    "analyse",
    "Scenario",
    "Simulation",
    "load",
    "loads",
    "read_run",
    "run",
    "soil",
    "sweep",
    "validate",
    "__version__",
]


def run(path, out=None, threads=None, backend=None, precision=None, force=False, overrides=(),
        progress=None):
    """Runs the scenario file ``path`` into the directory ``out`` exactly as ``granular run``
    does (the same files, the same state hash) and returns its ``summary.json`` as a dict (with
    ``run_dir`` added).

    ``overrides``: a dict of scenario keys to values, or ``KEY=VALUE`` strings as ``--set``.
    ``progress``: None (default) draws the CLI's bar when stderr is a terminal and a tqdm bar
    per stage in Jupyter (when tqdm is installed); True draws one of them always, False none; a
    callable is called as ``progress(stage, stages, name, steps_in_stage, stage_steps, time)``
    at each stage's start and at most every 0.2 s (an exception it raises stops the run, after
    its checkpoint, and is raised here). Ctrl-C writes a checkpoint and raises
    ``KeyboardInterrupt``; ``granular resume DIR`` continues.
    """
    bar, callback = _progress(progress)
    try:
        return _run(
            str(path),
            out=None if out is None else str(out),
            threads=threads,
            backend=backend,
            precision=precision,
            force=force,
            overrides=override_strings(overrides),
            progress=bar,
            callback=callback,
        )
    finally:
        if hasattr(callback, "close"):
            callback.close()


def _progress(progress):
    """(the CLI's bar on stderr, a callback) for :func:`run`'s ``progress``."""
    import sys

    if callable(progress):
        return False, progress
    if progress is False:
        return False, None
    if hasattr(sys.stderr, "isatty") and sys.stderr.isatty():
        return True, None
    if "ipykernel" in sys.modules:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            return False, None
        return False, _StageBars(tqdm)
    return bool(progress), None


class _StageBars:
    """A tqdm bar per stage (Jupyter): steps into the stage of its length."""

    def __init__(self, tqdm):
        self.tqdm, self.bar, self.stage = tqdm, None, None

    def __call__(self, stage, stages, name, steps, length, time):
        if stage != self.stage:
            self.close()
            self.stage = stage
            self.bar = self.tqdm(total=length, desc=f"{name} ({stage + 1}/{stages})", unit="step")
        self.bar.n = min(steps, length)
        self.bar.set_postfix_str(f"t = {time:.4f} s", refresh=False)
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def override_strings(overrides):
    """``KEY=VALUE`` strings (the CLI's ``--set``) from a dict of keys to Python values, or
    from such strings themselves."""
    if isinstance(overrides, dict):
        return [f"{k}={toml_value(v)}" for k, v in overrides.items()]
    out = []
    for o in overrides:
        if not isinstance(o, str) or "=" not in o:
            raise InputError(f"override {o!r} is invalid: expected a KEY=VALUE string or a dict")
        out.append(o)
    return out


def toml_value(v):
    """A Python value as TOML text."""
    import json
    import math

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"value {v!r} is invalid: expected a finite number")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise InputError(f"value {v!r} is invalid: expected a number, a string, a bool or a list")
