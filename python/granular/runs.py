"""Reading a run directory back: the summary, the series as numpy arrays (or a pandas
DataFrame) and the frames of ``run.h5`` (with h5py)."""

import csv
import json
import os

import numpy as np

from ._granular import InputError

__all__ = ["RunResult", "read_run"]


class RunResult:
    """A complete run directory, as ``granular run`` (or :func:`granular.run`) wrote it.

    ``summary`` (dict, summary.json), ``scenario`` (the TOML text the run recorded),
    ``columns`` (the series' column names, in order), ``series`` (dict: column -> 1-D numpy
    array, one value per record), ``stages`` (the stage logs), ``frames`` (list of dicts of
    numpy arrays from run.h5, read on first use; needs h5py), :meth:`dataframe` (pandas).
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        summary = os.path.join(self.path, "summary.json")
        if not os.path.isdir(self.path):
            raise InputError(f"{self.path}: is not a directory: expected a run directory")
        if not os.path.exists(summary):
            hint = (
                "it holds a checkpoint: continue it with `granular resume " + self.path + "`"
                if os.path.exists(os.path.join(self.path, "checkpoint.bin"))
                else "expected the directory of a finished run"
            )
            raise InputError(f"{self.path}: holds no complete run (no summary.json): {hint}")
        with open(summary, encoding="utf-8") as f:
            self.summary = json.load(f)
        with open(os.path.join(self.path, "scenario.toml"), encoding="utf-8") as f:
            self.scenario = f.read()
        self.columns, self.series = _read_series(os.path.join(self.path, "series.csv"))
        self.stages = self.summary.get("stages", [])
        self._frames = None

    @property
    def frames(self):
        """The frames of run.h5: each a dict of ``time``, ``step``, ``stage`` and the arrays
        ``position`` (n, 2), ``velocity`` (n, 2), ``angle``, ``omega``, ``radius``, ``body``,
        ``body_id``, ``material``, ``contact_pebbles`` (c, 2), ``contact_force`` (c, 2),
        ``contact_point`` (c, 2) and the ``wall_contact_*`` arrays."""
        if self._frames is None:
            try:
                import h5py
            except ImportError as e:
                raise ImportError(
                    "reading frames needs h5py: pip install h5py (or granular[frames])"
                ) from e
            frames = []
            with h5py.File(os.path.join(self.path, "run.h5"), "r") as f:
                for name in sorted(f["frames"].keys()):
                    g = f["frames"][name]
                    fr = {k: g.attrs[k].item() for k in ("time", "step", "stage")}
                    for k, ds in g.items():
                        fr[k] = ds[()]
                    frames.append(fr)
            self._frames = frames
        return self._frames

    def dataframe(self):
        """The series as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("dataframe() needs pandas: pip install pandas") from e
        return pd.DataFrame({c: self.series[c] for c in self.columns})

    def __repr__(self):
        return (
            f"<granular.RunResult {self.path}: {self.summary.get('steps')} steps, "
            f"{len(self.series[self.columns[0]]) if self.columns else 0} records>"
        )


def _read_series(path):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise InputError(f"{path}: is empty: expected a header line of column names")
    columns = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float).reshape(
        len(rows) - 1, len(columns)
    )
    return columns, {c: data[:, k].copy() for k, c in enumerate(columns)}


def read_run(path):
    """Reads a complete run directory back (see :class:`RunResult`)."""
    return RunResult(path)
