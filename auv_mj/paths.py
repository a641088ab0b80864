"""Where the package's data files live, in a source checkout and in an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent  # the directory of auv_mj/__init__.py


def models_dir() -> Path:
    """Return the folder holding the MJCF models and their assets.

    An installed wheel carries the repository's ``models/`` as ``auv_mj/_models`` (see
    ``[tool.hatch.build.targets.wheel.force-include]`` in pyproject.toml); a source checkout
    has it beside the package, at ``<repo>/models``.
    """
    bundled = _PACKAGE_DIR / "_models"
    if bundled.exists():
        return bundled
    return _PACKAGE_DIR.parent / "models"
