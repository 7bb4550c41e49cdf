"""The notebooks of notebooks/ (jupytext percent scripts) run top to bottom, small, and write their figures.

Each notebook is converted with jupytext and executed by nbclient in a kernel of this interpreter (a
kernelspec written for the test, so neither a system-wide nor a stale user kernelspec is used), in
notebooks/ as Jupyter and ``jupytext --execute`` run it, with ``INVRECON_NOTEBOOK_SIZE=small`` and its
figures sent to a temporary folder. A new notebook of notebooks/ is picked up by the glob.
"""

import json
import os
import sys
from pathlib import Path

import jupytext
import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
KERNEL = "invrecon-notebook-test"
CELL_TIMEOUT = 300
"""Seconds a cell may run: the longest small cell compiles a batched spin-out and its derivative."""


def _kernel_manager(folder: Path) -> KernelManager:
    """A kernel manager whose only kernelspec runs ipykernel with ``sys.executable``."""
    spec = folder / KERNEL
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    text = {"argv": argv, "display_name": "invrecon tests", "language": "python"}
    (spec / "kernel.json").write_text(json.dumps(text), encoding="utf-8")
    specs = KernelSpecManager(kernel_dirs=[str(folder)], ensure_native_kernel=False)
    return KernelManager(kernel_name=KERNEL, kernel_spec_manager=specs)


def _parameters_cell(notebook) -> str:
    cells = [c for c in notebook.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(cells) == 1, 'a notebook has one cell tagged parameters (# %% tags=["parameters"])'
    return cells[0].source


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("*.py")), ids=lambda p: p.stem)
def test_notebook_runs_small(path: Path, tmp_path: Path):
    notebook = jupytext.read(path)
    parameters = _parameters_cell(notebook)
    for variable in ("INVRECON_NOTEBOOK_SIZE", "INVRECON_NOTEBOOK_FIGURES"):
        assert variable in parameters, f"{path.name}: the parameters cell does not read {variable}"
    notebook.cells.append(nbformat.v4.new_code_cell("import sys\nprint(sys.executable, end='')"))
    figures = tmp_path / "figures"
    env = {**os.environ, "INVRECON_NOTEBOOK_SIZE": "small", "INVRECON_NOTEBOOK_FIGURES": str(figures)}
    client = NotebookClient(
        notebook,
        km=_kernel_manager(tmp_path / "kernels"),
        timeout=CELL_TIMEOUT,
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    try:
        client.execute(env=env)
    finally:
        nbformat.write(notebook, tmp_path / f"{path.stem}.ipynb")  # kept for a look after a failure

    errors = [
        output
        for cell in notebook.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if output.output_type == "error"
    ]
    assert not errors, f"{path.name}: {errors[0].ename}: {errors[0].evalue}"
    interpreter = notebook.cells.pop().outputs[0].text
    assert Path(interpreter) == Path(sys.executable), f"the kernel ran {interpreter}, not {sys.executable}"
    written = sorted(figures.glob("*.png"))
    assert written, f"{path.name} saved no PNG figure in INVRECON_NOTEBOOK_FIGURES"
    empty = [p.name for p in written if p.stat().st_size == 0]
    assert not empty, f"{path.name}: empty figure files {empty}"
    inline = sum(
        "image/png" in output.get("data", {})
        for cell in notebook.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
    )
    assert inline >= len(written), f"{path.name}: {len(written)} figures saved, {inline} shown inline"
