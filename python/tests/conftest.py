import pytest


@pytest.fixture
def tmp_run(tmp_path):
    """A fresh folder for a run (it must not exist yet)."""
    return tmp_path / "run"
