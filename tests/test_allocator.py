"""`segmap.allocator`: the C allocator keeps freed memory; the results do not change."""

import ctypes
import subprocess
import sys

import pytest

from segmap.allocator import keep_freed_memory

from conftest import REPO

GLIBC = sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None), "gnu_get_libc_version")

# Segments a sample map and prints a digest of its labels, with the allocator as given.
DIGEST = """
import hashlib, sys
from segmap.allocator import keep_freed_memory
if sys.argv[1] == "keep":
    print(keep_freed_memory())
from segmap.api import segment
from segmap.io import load_map
result = segment(load_map(sys.argv[2]))
print(hashlib.sha1(result.labels.tobytes() + result.basin_labels.tobytes()).hexdigest())
"""


def _digest(mode, map_path):
    out = subprocess.run([sys.executable, "-c", DIGEST, mode, str(map_path)], check=True,
                         capture_output=True, text=True, cwd=REPO)
    return out.stdout.split()


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_glibc_takes_the_settings_and_takes_them_again():
    assert keep_freed_memory() is True
    assert keep_freed_memory() is True


def test_the_labels_are_the_same_either_way():
    kept = _digest("keep", REPO / "maps" / "rubble.yaml")
    assert kept[0] == str(GLIBC)
    assert kept[1] == _digest("system", REPO / "maps" / "rubble.yaml")[0]
