"""The package installs like any other: a wheel built from the sdist, in a fresh venv outside
the checkout, loads its built-in clips and machines, steps a controller, runs the README's
embedding example and `python -m locomotion simulate` (tests/install_check.py)."""
import os

import pytest

import conftest
import install_check


def test_the_wheel_installed_in_a_fresh_venv_runs_from_another_folder(tmp_path, request):
    if os.environ.get("LOCOMOTION_INSTALL_CHECKED"):
        pytest.skip("tests/install_check.py ran already in this run")
    started = request.config.stash.get(conftest.INSTALL_CHECK, None)   # conftest started it
    try:
        lines = started.lines() if started else install_check.check(tmp_path)
    except install_check.Unavailable as e:
        pytest.skip(str(e))
    version = next(line for line in lines if line.startswith("locomotion "))
    from locomotion import __version__
    assert version == f"locomotion {__version__}"
    assert any(line.startswith("simulate (120, 22, 3)") for line in lines), lines


def test_version_flag_prints_the_version(capsys):
    from locomotion import __version__, cli
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"locomotion {__version__}"
