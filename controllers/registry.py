"""The controller registry: every controller is found here by its kind, never by a string
branch elsewhere.

Three ways in:

- the built-ins (:data:`BUILTIN_MODULES`) register themselves with :func:`register` when
  first looked up;
- a distribution may declare an entry point in the group :data:`ENTRY_POINT_GROUP`
  (``my_kind = "my_package.module:MyController"``);
- a scenario may name a class by import path, ``"module:Class"`` (the module next to the
  scenario file first, then on ``sys.path``) or ``"path/to/file.py:Class"`` (relative to the
  scenario file): :func:`get` imports it and checks the interface; it is known by that path
  (not added under its bare ``kind``, so two scenarios may bring classes of one name).

Errors are :class:`ControllerError` (a ValueError) with one line naming the problem.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import sys
from importlib import metadata
from pathlib import Path

from auv_mj.controllers.base import Controller, declared

from auv_mj.signals import Schema
from auv_mj.textio import suggest

ENTRY_POINT_GROUP = "auv_mj.controllers"
BUILTIN_MODULES = (
    "auv_mj.controllers.ct",
    "auv_mj.controllers.smc",
    "auv_mj.controllers.ct_aw",
    "auv_mj.controllers.ct_fins",
)

_REGISTRY: dict[str, type[Controller]] = {}
_BY_PATH: dict[str, tuple[str, type[Controller]]] = {}  # import path -> (canonical path, class)
_builtins_loaded = False


class ControllerError(ValueError):
    """A controller kind that cannot be found, imported or used."""


def register(cls: type[Controller]) -> type[Controller]:
    """Add ``cls`` under its ``kind`` (usable as a class decorator). Registering the same
    class twice is a no-op; another class under a taken kind is an error."""
    check_interface(cls, repr(cls))
    taken = _REGISTRY.get(cls.kind)
    if taken is not None and taken is not cls:
        if _qualname(taken) != _qualname(cls):
            raise ControllerError(
                f"controller kind {cls.kind!r} is taken by {_qualname(taken)}; "
                f"{_qualname(cls)} needs another kind"
            )
    _REGISTRY[cls.kind] = cls
    return cls


def _qualname(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def check_interface(obj: object, where: str) -> None:
    """Raise :class:`ControllerError` unless ``obj`` is a usable controller class."""
    if not isinstance(obj, type):
        raise ControllerError(f"{where} is not a controller class (got {type(obj).__name__})")
    missing = [
        name
        for name in ("kind", "Params", "step", "initial_state", "log", "signals")
        if not hasattr(obj, name)
    ]
    if missing:
        raise ControllerError(
            f"{where} does not implement the controller interface (no {', '.join(missing)}; "
            "derive it from auv_mj.controllers.Controller)"
        )
    if not (isinstance(obj.kind, str) and obj.kind.isidentifier()):
        raise ControllerError(f"{where}.kind must be an identifier string, got {obj.kind!r}")
    if not dataclasses.is_dataclass(obj.Params):
        raise ControllerError(f"{where}.Params must be a dataclass, got {obj.Params!r}")
    if obj.step is Controller.step:
        raise ControllerError(f"{where} does not implement step(meas, ref, state, params, dt)")
    try:
        Schema.of(obj.signals, obj.panels)
        declared(obj.Params)
        obj.keys()
    except (ValueError, TypeError) as exc:
        raise ControllerError(f"{where}: {exc}") from None


def _load_builtins() -> None:
    global _builtins_loaded
    if not _builtins_loaded:
        _builtins_loaded = True
        for module in BUILTIN_MODULES:
            importlib.import_module(module)


def registered() -> dict[str, type[Controller]]:
    """The controllers registered in this process, by kind (built-ins loaded); entry points
    are not loaded by this."""
    _load_builtins()
    return dict(_REGISTRY)


def builtin_kinds() -> list[str]:
    """The kinds this package ships (registered by :data:`BUILTIN_MODULES`)."""
    _load_builtins()
    return [k for k, cls in _REGISTRY.items() if cls.__module__ in BUILTIN_MODULES]


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def kinds() -> list[str]:
    """Every kind that :func:`get` finds by name: registered ones and entry points."""
    _load_builtins()
    return sorted(set(_REGISTRY) | set(_entry_points()))


def get(kind: str, base_dir: str | Path | None = None) -> type[Controller]:
    """The controller class of ``kind``: a registered name, an entry point, or an import
    path (``"module:Class"``, ``"file.py:Class"``; see the module docstring), resolved
    relative to ``base_dir`` (the scenario file's folder) first."""
    return resolve(kind, base_dir)[1]


def resolve(kind: str, base_dir: str | Path | None = None) -> tuple[str, type[Controller]]:
    """(canonical kind, class). The canonical kind is ``kind`` itself, but for a module found
    next to the scenario file, where it is ``"/absolute/path/module.py:Class"``, so that a
    resolved scenario written elsewhere still finds it."""
    if not isinstance(kind, str):
        raise ControllerError(f"'controller.kind' must be a string, got {kind!r}")
    if ":" in kind:
        return _from_path(kind, Path(base_dir) if base_dir is not None else None)
    _load_builtins()
    if kind in _REGISTRY:
        return kind, _REGISTRY[kind]
    ep = _entry_points().get(kind)
    if ep is not None:
        try:
            cls = ep.load()
        except (Exception, SystemExit) as exc:  # a plug-in's sys.exit() must not end auv-mj
            raise ControllerError(
                f"controller kind {kind!r}: entry point {ep.value!r} ({ENTRY_POINT_GROUP}) "
                f"failed to load: {type(exc).__name__}: {exc}"
            ) from None
        check_interface(cls, f"entry point {ep.value!r}")
        if cls.kind != kind:
            raise ControllerError(
                f"entry point {kind!r} ({ENTRY_POINT_GROUP}) loads {ep.value!r}, whose kind is "
                f"{cls.kind!r}: the two must be the same"
            )
        return kind, register(cls)
    known = kinds()
    raise ControllerError(
        f"'controller.kind' must be one of {', '.join(known)} or an import path "
        f"'module:Class'; got {kind!r}{suggest(kind, known)}"
    )


def _from_path(kind: str, base_dir: Path | None) -> tuple[str, type[Controller]]:
    key = f"{base_dir}|{kind}"
    if key in _BY_PATH:
        return _BY_PATH[key]
    module_part, _, attr = kind.rpartition(":")
    if not module_part or not attr.isidentifier():
        raise ControllerError(
            f"'controller.kind' = {kind!r}: an import path is 'module:Class' or "
            "'path/to/file.py:Class'"
        )
    canonical = kind
    if module_part.endswith(".py"):
        path = Path(module_part).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        module = _load_file(path.resolve(), kind)
        canonical = f"{path.resolve()}:{attr}"
    else:
        beside = None
        if base_dir is not None:
            stem = base_dir / Path(*module_part.split("."))
            for candidate in (stem.with_suffix(".py"), stem / "__init__.py"):
                if candidate.is_file():
                    beside = candidate
                    break
        if beside is not None:
            module = _load_file(beside.resolve(), kind)
            canonical = f"{beside.resolve()}:{attr}"
        else:
            try:
                module = importlib.import_module(module_part)
            except (Exception, SystemExit) as exc:  # a module's sys.exit() must not end auv-mj
                where = f"next to the scenario ({base_dir}) or " if base_dir else ""
                raise ControllerError(
                    f"'controller.kind' = {kind!r}: cannot import {module_part!r} (looked "
                    f"{where}on sys.path): {type(exc).__name__}: {exc}"
                ) from None
    try:
        cls = getattr(module, attr)
    except AttributeError:
        names = [n for n in dir(module) if not n.startswith("_")]
        raise ControllerError(
            f"'controller.kind' = {kind!r}: {module_part} has no {attr!r}{suggest(attr, names)}"
        ) from None
    check_interface(cls, f"'controller.kind' = {kind!r}")
    taken = registered().get(cls.kind)
    if taken is not None and taken is not cls:
        raise ControllerError(
            f"'controller.kind' = {kind!r}: controller kind {cls.kind!r} is taken by "
            f"{_qualname(taken)}; {_qualname(cls)} needs another kind"
        )
    # not registered by its bare kind: two scenarios may each bring a module of their own
    # under one kind name; the import path is what names it
    _BY_PATH[key] = (canonical, cls)
    return canonical, cls


def _load_file(path: Path, kind: str):
    """Import the file ``path`` as a module (once per path)."""
    if not path.is_file():
        raise ControllerError(f"'controller.kind' = {kind!r}: no file {path}")
    name = "auv_mj_user_" + "".join(c if c.isalnum() else "_" for c in str(path))
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ControllerError(f"'controller.kind' = {kind!r}: cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # a module's sys.exit() at import must not end auv-mj
        del sys.modules[name]
        raise ControllerError(
            f"'controller.kind' = {kind!r}: importing {path} failed: {type(exc).__name__}: {exc}"
        ) from None
    return module
