"""The example notebook runs from top to bottom (nbclient) and draws what it says."""


import nbformat
from nbclient import NotebookClient

from conftest import ROOT


def test_the_blade_notebook_runs():
    path = ROOT / "examples" / "blade.ipynb"
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.get("outputs", []))
    assert "pushed 10.0 mm" in text
    assert "Coulomb" in text and "grains moving more than 2 % of the blade" in text
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
