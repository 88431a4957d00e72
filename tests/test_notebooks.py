"""Execute the tutorial notebooks on small configs (fails on any cell error)."""

from pathlib import Path

import pytest

NB = Path(__file__).resolve().parents[1] / "notebooks"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "spectraquest-gfd"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["01_physics", "02_features", "03_train_and_review", "04_rig_validation"])
def test_notebook_runs(name, tmp_path, monkeypatch):
    if name == "04_rig_validation" and not SHARED.is_dir():
        pytest.skip(f"real recordings not found at {SHARED}")
    import nbformat
    from nbclient import NotebookClient
    monkeypatch.setenv("GEARML_NB_SMALL", "1")
    monkeypatch.setenv("GEARML_NB_WORK", str(tmp_path))
    nb = nbformat.read(NB / f"{name}.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "outputs must be stripped in git"
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()


def test_committed_notebooks_match_their_builder():
    import nbformat
    import importlib.util
    spec = importlib.util.spec_from_file_location("build_notebooks", NB / "build_notebooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name, cells in mod.NOTEBOOKS.items():
        nb = nbformat.read(NB / name, as_version=4)
        assert [c.source for c in nb.cells] == [src for _, src in cells], name
