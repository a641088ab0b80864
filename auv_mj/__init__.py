"""auv-mj: a MuJoCo sandbox for underactuated AUVs.

Import what you need from the submodules; this package file imports nothing heavy, so the
pure modules (:mod:`auv_mj.params`, :mod:`auv_mj.dynamics`) load without MuJoCo.

Two subpackages live at the repository's top level, beside this folder: ``controllers/``
(pure control laws) and ``viz/`` (figures and recordings). They are imported as
:mod:`auv_mj.controllers` and :mod:`auv_mj.viz` and never under their bare names, which
clash with other distributions: an installed wheel carries them as ``auv_mj/controllers``
and ``auv_mj/viz`` (``[tool.hatch.build.targets.wheel.force-include]`` in pyproject.toml),
and in a source checkout (editable install, tests) a finder maps exactly those two names to
the top-level folders, so the package is the same in both: nothing else of the repository
(``tests``, ``bench``, ``docs``) is importable under ``auv_mj``.
"""

import sys as _sys
from importlib.util import spec_from_file_location as _spec_from_file_location
from pathlib import Path as _Path

__version__ = "0.1.0"


class _CheckoutFinder:
    """In a source checkout: ``auv_mj.controllers`` and ``auv_mj.viz`` are the repository's
    top-level ``controllers/`` and ``viz/`` packages (a wheel carries them inside
    ``auv_mj/``); their submodules then load from those folders as usual."""

    def __init__(self, folders: dict[str, _Path]):
        self.folders = folders

    def find_spec(self, name, path=None, target=None):
        folder = self.folders.get(name)
        if folder is None:
            return None
        return _spec_from_file_location(
            name, folder / "__init__.py", submodule_search_locations=[str(folder)]
        )


_HERE = _Path(__file__).resolve().parent
_TOP = {f"{__name__}.{n}": _HERE.parent / n for n in ("controllers", "viz")}
if not (_HERE / "controllers").is_dir() and all(
    (f / "__init__.py").is_file() for f in _TOP.values()
):
    _sys.meta_path.append(_CheckoutFinder(_TOP))
del _Path, _HERE, _TOP

_PUBLIC = {
    "Controller": "auv_mj.controllers.base",
    "param": "auv_mj.controllers.base",
    "context": "auv_mj.controllers.base",
    "register_controller": "auv_mj.controllers.registry",
    "Signal": "auv_mj.signals",
    "Panel": "auv_mj.signals",
}
"""What a user's own controller needs, importable from ``auv_mj`` itself (loaded on first use:
``import auv_mj`` stays light)."""


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib

        module = importlib.import_module(_PUBLIC[name])
        return getattr(module, "register" if name == "register_controller" else name)
    raise AttributeError(f"module 'auv_mj' has no attribute {name!r}")
