"""docs/quickstart.ipynb: kept without outputs in git, and executed from top to bottom."""

import os
import pathlib

import pytest

NOTEBOOK = pathlib.Path(__file__).resolve().parents[2] / "docs" / "quickstart.ipynb"


def test_the_quickstart_notebook_is_stripped_and_runs():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 5
    for c in code:
        assert c.outputs == [] and c.execution_count is None, "outputs must be stripped before committing"
    os.environ.pop("MPLBACKEND", None)  # the kernel draws inline (PNG outputs)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
    text = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    assert "designs on the front" in text
    figures = [o for c in code for o in c.outputs if o.output_type == "display_data" and "image/png" in o.get("data", {})]
    assert len(figures) >= 4, f"{len(figures)} figures"
