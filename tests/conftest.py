"""Fixtures shared by several test modules (plain helpers are in ``helpers.py``).

Markers (declared in pyproject.toml): ``slow`` is a full case (628 s simulated or more), a
subprocess (the entry point, the rerun CLI, ruff, a fresh interpreter, a worker pool), a
signal, a convergence study (one history at several step sizes) or dozens of
whole runs. ``python -m pytest -q`` runs everything; ``python -m pytest -q -m "not slow"`` is
the quick inner loop.

Parallel runs (pytest-xdist, ``-n auto --dist loadgroup`` in pyproject.toml): each test goes
to whichever worker is free, except that the tests sharing a costly fixture run on one worker,
so that the fixture is made once (:func:`pytest_collection_modifyitems`): the users of a
module-scoped fixture stay together per module, the users of a session-scoped one of this
folder (``case_run``) per fixture.

The suite leaves nothing in the checkout but pytest's own ``.pytest_cache/``: MuJoCo's
warnings raised outside a run (whose loop collects its own) become Python warnings instead
of lines appended to ``MUJOCO_LOG.TXT`` in the working folder, Hypothesis keeps its folder
(example database, caches) in the temporary folder, and pytest-benchmark (if installed; no
test uses it) is off (``pyproject.toml``), so it creates no ``.benchmarks/``.
"""

from __future__ import annotations

import hashlib
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest


def _mujoco_warning(message: str) -> None:
    warnings.warn(f"MuJoCo warning: {message}", RuntimeWarning, stacklevel=2)


def _keep_the_checkout_clean() -> None:
    import mujoco
    from hypothesis.configuration import set_hypothesis_home_dir

    mujoco.set_mju_user_warning(_mujoco_warning)
    root = hashlib.sha256(str(Path(__file__).resolve().parents[1]).encode()).hexdigest()[:12]
    set_hypothesis_home_dir(Path(tempfile.gettempdir()) / f"auv_mj_hypothesis_{root}")


_keep_the_checkout_clean()


@pytest.fixture(scope="session")
def case_run(tmp_path_factory) -> Callable[[str], Path]:
    """``case_run(name)``: the folder ``auv-mj run NAME --quiet`` wrote (full length, the
    defaults, with its recording), in a temporary folder; each case runs once per session,
    whichever modules ask for it. Treat the folder as read-only."""
    from auv_mj.cli import main

    root = tmp_path_factory.mktemp("cases")
    done: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in done:
            out = root / name
            assert main(["run", name, "--out", str(out), "--quiet"]) == 0
            done[name] = out
        return done[name]

    return get


def pytest_collection_modifyitems(config, items) -> None:
    """Under xdist, an ``xdist_group`` for every test that uses a module- or session-scoped
    fixture of the tests' own (``--dist loadgroup`` sends a group to one worker)."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        shared = [
            (fixturedef.scope, name)
            for name in info.names_closure
            for fixturedef in info.name2fixturedefs.get(name, ())
            if fixturedef.scope in ("module", "session") and fixturedef.baseid
        ]
        if any(scope == "session" for scope, _ in shared):
            group = min(name for scope, name in shared if scope == "session")
        elif shared:
            group = item.nodeid.split("::")[0]
        else:
            continue
        item.add_marker(pytest.mark.xdist_group(group))
