"""How the ``segmap`` process collects garbage and ends: its imports and,
at the end, its whole heap frozen out of the collector's reach, with its
exit code, output and atexit handlers intact; and the collector left alone
when the command line is run in-process with arguments."""

import gc
import subprocess
import sys

from click.testing import CliRunner

from conftest import REPO
from segmap.cli import main

SAMPLE = REPO / "maps" / "office.yaml"

# Runs the command line as the console script does: main() reads sys.argv.
ENTRY = """
import atexit, gc, sys
from segmap.cli import main
atexit.register(lambda: print("atexit ran", flush=True))
sys.argv = ["segmap"] + sys.argv[1:]
try:
    main()
except SystemExit as end:
    print("frozen", gc.get_freeze_count() > 0, "collecting", gc.isenabled(), "code", end.code,
          flush=True)
    raise
"""


def _entry(*args):
    return subprocess.run([sys.executable, "-c", ENTRY, *map(str, args)], capture_output=True,
                          text=True, cwd=REPO)


def test_entry_point_freezes_the_heap_and_keeps_exit_code_output_and_atexit(tmp_path):
    done = _entry("segment", SAMPLE, "--no-timings", "-o", tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith(f"{SAMPLE}: ") and "regions" in lines[0]
    assert lines[1:] == ["frozen True collecting True code 0", "atexit ran"]
    assert (tmp_path / "office" / "segmentation.json").is_file()


def test_entry_point_error_keeps_its_exit_code_and_one_line(tmp_path):
    done = _entry("segment", tmp_path / "missing.yaml", "-o", tmp_path)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "segmap: error:" in done.stderr
    assert done.stdout.splitlines() == ["frozen True collecting True code 2", "atexit ran"]


def test_python_m_segmap_cli_exit_codes(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "segmap.cli", "info", SAMPLE], capture_output=True,
                        text=True, cwd=REPO)
    bad = subprocess.run([sys.executable, "-m", "segmap.cli", "segment", tmp_path / "missing.yaml",
                          "-o", tmp_path], capture_output=True, text=True, cwd=REPO)
    assert (ok.returncode, bad.returncode) == (0, 2), (ok.stderr, bad.stderr)
    assert ok.stdout.strip()


def test_in_process_runs_with_arguments_leave_the_collector_alone():
    before = gc.get_freeze_count()
    result = CliRunner().invoke(main, ["info", str(SAMPLE)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert gc.get_freeze_count() == before and gc.isenabled()
