"""examples/results.ipynb runs from top to bottom (nbclient, its kernel the interpreter of
the suite) and draws its figure inline."""

from __future__ import annotations

import os
import warnings

import nbclient
import nbformat
import pytest

from conftest import REPO

NOTEBOOK = REPO / "examples" / "results.ipynb"


@pytest.mark.slow
def test_the_results_notebook_runs_and_draws_inline():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")   # stored clean
    os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")
    with warnings.catch_warnings():          # jupyter_client's own deprecations, not marc's
        warnings.simplefilter("ignore", DeprecationWarning)
        client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                         resources={"metadata": {"path": str(NOTEBOOK.parent)}})
        client.execute()
    nbformat.write(nb, os.environ.get("MARC_NOTEBOOK_OUT", os.devnull))
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)
    text = "".join(o.get("text", "") for o in outputs)
    assert "rad N m" in text                       # the units of error and u, from attrs
