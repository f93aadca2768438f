"""Each notebook executes end to end and ends in a figure; the committed notebooks carry their outputs.

Executing them here uses shortened runs (TILTROTOR_NOTEBOOK_SHORT=1) and the kernel's own
matplotlib backend (the inline one): a library module that chose a backend would leave
the notebook without images, and this test would fail.
"""

import base64
import os
import pathlib

import pytest

NOTEBOOKS = sorted((pathlib.Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))
#: A committed figure stays small (bytes of PNG), so that the notebooks read on a code host.
MAX_PNG_BYTES = 150_000
#: The notebooks whose committed progress bars are collapsed to their last state (a few stream outputs a
#: cell, no carriage-return redraws): executing leaves one output per redraw, which is collapsed before
#: committing.
COLLAPSED = ("02", "04")


def _images(cell) -> list[bytes]:
    return [base64.b64decode(o["data"]["image/png"]) for o in cell.get("outputs", [])
            if "image/png" in o.get("data", {})]


def _check_outputs(nb, name: str) -> None:
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, f"{name}: {errors[0].get('ename')}: {errors[0].get('evalue')}"
    images = [png for c in code for png in _images(c)]
    assert images, f"{name}: no figure in the outputs"
    assert _images(code[-1]), f"{name}: the last cell shows no figure"
    for png in images:
        assert png.startswith(b"\x89PNG") and len(png) < MAX_PNG_BYTES, f"{name}: a figure of {len(png)} bytes"


def test_notebooks_exist():
    assert [p.name[:2] for p in NOTEBOOKS] == ["01", "02", "03", "04"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_committed_notebook_has_its_outputs(path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.get("execution_count") for c in code), f"{path.name}: not executed before committing"
    _check_outputs(nb, path.name)
    if path.name[:2] in COLLAPSED:
        for c in code:
            streams = [o for o in c.get("outputs", []) if o.get("output_type") == "stream"]
            assert len(streams) <= 4, f"{path.name}: {len(streams)} stream outputs in a cell"
            assert not any("\r" in o["text"] for o in streams), f"{path.name}: a progress bar's redraws are stored"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("TILTROTOR_NOTEBOOK_SHORT", "1")
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", os.environ.get("DRAKE_ALLOW_NETWORK", "none"))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel picks its inline backend, as in Jupyter
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:  # judge this execution, not the committed outputs
        if cell.cell_type == "code":
            cell.outputs = []
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    _check_outputs(nb, path.name)
