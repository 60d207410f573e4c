"""Shared fixtures. Real mocap lives in ../shared/mocap (CI has it; a user's machine may not)."""
import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
MOCAP_DIR = ROOT.parent / "shared" / "mocap" / "bandai-namco-2"
ASSETS = ROOT / "assets"

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


INSTALL_CHECK = pytest.StashKey()
WHEEL_TEST = "test_install.py::test_the_wheel_installed_in_a_fresh_venv_runs_from_another_folder"


def pytest_collection_modifyitems(items):
    """The wheel test first: under pytest-xdist (the suite's default, `-n auto`) it runs the
    install check in its worker while the other workers run the rest, so it must not start
    last and leave them waiting."""
    items.sort(key=lambda item: not item.nodeid.endswith(WHEEL_TEST))


def pytest_collection_finish(session):
    """Without workers (`-n 0`), when the wheel test is selected, start its
    install check now, in the background (tests/install_check.py: a minute or more of pip and
    a cold compile in child processes, on the second core): the test then waits for it."""
    if not (os.environ.get("LOCOMOTION_INSTALL_CHECKED") or session.config.option.collectonly
            or os.environ.get("PYTEST_XDIST_WORKER")) \
            and any(item.nodeid.endswith(WHEEL_TEST) for item in session.items):
        import install_check
        session.config.stash[INSTALL_CHECK] = install_check.Background()


def pytest_unconfigure(config):
    started = config.stash.get(INSTALL_CHECK, None)
    if started is not None:   # also when the test never ran (-x): leave nothing behind
        started.thread.join()
        shutil.rmtree(started.work, ignore_errors=True)


def mocap_files(pattern="*.bvh"):
    return sorted(MOCAP_DIR.glob(pattern)) if MOCAP_DIR.is_dir() else []


needs_mocap = pytest.mark.skipif(not MOCAP_DIR.is_dir(),
                                 reason="../shared/mocap is absent (only CI and developers have it)")


@pytest.fixture(scope="session")
def mocap_dir():
    if not MOCAP_DIR.is_dir():
        pytest.skip("../shared/mocap is absent (only CI and developers have it)")
    return MOCAP_DIR


@pytest.fixture(scope="session")
def walk_file(mocap_dir):
    return mocap_dir / "dataset-2_walk_normal_001.bvh"


@pytest.fixture(scope="session")
def run_file(mocap_dir):
    return mocap_dir / "dataset-2_run_normal_001.bvh"


# Libraries are frozen after loading, so one instance per session serves every test.
@pytest.fixture(scope="session")
def builtin_library():
    from locomotion.library import ClipLibrary
    return ClipLibrary.builtin()


@pytest.fixture(scope="session")
def mocap_library(mocap_dir):
    from locomotion.library import ClipLibrary
    return ClipLibrary.load(mocap_dir)


@pytest.fixture(scope="session")
def library(builtin_library):
    """The built-in library; modules that test both override this with a parametrised one."""
    return builtin_library
