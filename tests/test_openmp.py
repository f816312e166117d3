"""`segmap.openmp`: idle OpenMP workers spin less in a segmap process, unless the user chose."""

import os
import subprocess
import sys

from segmap.openmp import IDLE_SPINS, shorten_idle_spin

from conftest import REPO


def test_the_spin_is_set_where_the_user_set_no_wait_policy(monkeypatch):
    monkeypatch.delenv("GOMP_SPINCOUNT", raising=False)
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    assert shorten_idle_spin() is True
    assert os.environ["GOMP_SPINCOUNT"] == str(IDLE_SPINS)


def test_a_users_wait_policy_is_left_alone(monkeypatch):
    monkeypatch.delenv("GOMP_SPINCOUNT", raising=False)
    monkeypatch.setenv("OMP_WAIT_POLICY", "active")
    assert shorten_idle_spin() is False
    assert "GOMP_SPINCOUNT" not in os.environ
    monkeypatch.setenv("GOMP_SPINCOUNT", "5")
    assert shorten_idle_spin() is False
    assert os.environ["GOMP_SPINCOUNT"] == "5"


def test_the_command_sets_it_before_numba_is_loaded():
    # The OpenMP library reads the variable once, when numba first loads it: the command's
    # entry point sets it, and nothing it imports before has loaded numba.
    code = ("import os, sys\n"
            "sys.argv = ['segmap', '--version']\n"
            "from segmap.cli import main\n"
            "loaded = 'numba' in sys.modules\n"
            "try:\n    main()\n"
            "except SystemExit:\n    pass\n"
            "print(loaded, os.environ.get('GOMP_SPINCOUNT'))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")}
    out = subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO, env=env,
                         capture_output=True, text=True)
    assert out.stdout.split()[-2:] == ["False", str(IDLE_SPINS)]
