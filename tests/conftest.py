"""Test helpers shared by every test file: where the shared datasets are.

The data lives beside the repository in ``../shared`` (see
``../shared/datasets/README.md``) and is never copied in. Tests that need it
skip with a reason when it is absent; CI always has it.
"""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def shared_path(*parts):
    """``SHARED / parts...``, or skip the calling test when that path is absent."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data absent: ../shared/{'/'.join(parts)} (CI always has it)")
    return path


@pytest.fixture
def shared_dir():
    """The ``../shared`` folder; skips the test when it is absent."""
    return shared_path()
