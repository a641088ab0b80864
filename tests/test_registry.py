"""The controller registry's contract (``auv_mj.controllers.registry``): the built-ins,
``register``, the three ways a scenario names a controller that is not built in (an import
path beside the scenario file or on ``sys.path``, a ``file.py:Class`` path, an entry point of
an installed distribution), and the errors as a user meets them through ``auv-mj run``: exit
status 2 and one line on stderr naming the problem, nothing written.

Every test runs on a copy of the registry (restored afterwards), and every controller it
writes has a kind and a module name of its own, so that no test sees another's controllers.
"""

from __future__ import annotations

import itertools
import json
import sys
import textwrap
from dataclasses import dataclass
from importlib import metadata

import pytest
from auv_mj.controllers import (
    Controller,
    ControllerError,
    get,
    kinds,
    param,
    register,
    registry,
    resolve,
)
from helpers import ROOT

from auv_mj.cli import main

EXAMPLE = ROOT / "examples" / "los_pid.toml"
SHORT = ["--set", "t_end=2.0", "--quiet", "--no-record"]
_ids = itertools.count()


@pytest.fixture(autouse=True)
def isolated_registry(monkeypatch):
    """This test's registrations are dropped when it ends."""
    kinds()  # the built-ins are in before the copy
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(registry, "_BY_PATH", dict(registry._BY_PATH))


def unique(prefix: str) -> str:
    """A kind / module name no other test (nor an earlier run in this process) uses."""
    return f"{prefix}_{next(_ids)}_{id(object()) % 10**6}"


def controller_source(kind: str, cls: str = "Tiny", checked: bool = True) -> str:
    """A minimal controller module: a surge speed P law, one logged signal; ``checked``:
    its parameters call ``check_params`` (as ``auv_mj.controllers.base`` asks)."""
    check = "\n    def __post_init__(self):\n        check_params(self)\n" if checked else ""
    return (
        textwrap.dedent(
            """\
        from dataclasses import dataclass

        from auv_mj.controllers import Controller, check_params, param
        from auv_mj.signals import Signal


        @dataclass(frozen=True)
        class TinyParams:
            gain: float = param(20.0, unit="N s/m", doc="surge speed gain")
        """
        )
        + check
        + textwrap.dedent(
            f'''


        class {cls}(Controller):
            kind = "{kind}"
            Params = TinyParams
            signals = (Signal("{kind}_e_u", "m/s", "surge speed error u - 0.5", "controller"),)

            def step(self, meas, ref, state, params, dt):
                e_u = meas[3] - 0.5
                return (-params.gain * e_u, 0.0), state, e_u

            def log(self, info, params, ctx):
                return (info,)
        '''
        )
    )


def scenario(path, kind: str, name: str = "user") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'name = "{name}"\n[controller]\nkind = "{kind}"\n')


def run_ok(source, out) -> dict:
    """``auv-mj run SOURCE`` (short); exit 0; its metrics."""
    assert main(["run", str(source), "--out", str(out), *SHORT]) == 0
    return json.loads((out / "metrics.json").read_text())


def resolved_kind(out) -> str:
    import tomllib

    return tomllib.loads((out / "scenario.toml").read_text())["controller"]["kind"]


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("auv-mj: error: "), err
    return err


# --------------------------------------------------------------------------- by name


def test_the_builtins_are_listed_by_kinds():
    from auv_mj.controllers.ct import CT
    from auv_mj.controllers.smc import SMC

    assert {"ct", "smc"} <= set(kinds())
    assert get("ct") is CT and get("smc") is SMC
    assert resolve("ct") == ("ct", CT)  # a registered name is its own canonical kind


def test_register_as_a_decorator_once_per_kind():
    KIND = unique("reg")

    @dataclass(frozen=True)
    class P:
        gain: float = param(1.0, unit="-", doc="a gain")

    @register
    class A(Controller):
        kind = KIND
        Params = P

        def step(self, meas, ref, state, params, dt):
            return (0.0, 0.0), state, None

    assert isinstance(A, type) and issubclass(A, Controller)  # the decorator returns it
    assert KIND in kinds() and get(KIND) is A
    assert register(A) is A  # the same class again: a no-op
    assert get(KIND) is A

    class B(A):  # another class under the taken kind
        pass

    with pytest.raises(ControllerError, match=f"kind '{KIND}' is taken by .*A; .*B needs"):
        register(B)
    assert get(KIND) is A


def test_register_checks_the_interface():
    def not_a_class():
        pass

    with pytest.raises(ControllerError, match="is not a controller class"):
        register(not_a_class)

    class NoStep(Controller):
        kind = unique("nostep")
        Params = dataclass(frozen=True)(type("P", (), {}))

    with pytest.raises(ControllerError, match="does not implement step"):
        register(NoStep)
    assert NoStep.kind not in kinds()


# --------------------------------------------------------------------------- import paths


def test_an_import_path_is_found_next_to_the_scenario_file(tmp_path, monkeypatch):
    kind, module = unique("beside"), unique("beside_mod")
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / f"{module}.py").write_text(controller_source(kind))
    scenario(folder / "user.toml", f"{module}:Tiny")
    monkeypatch.chdir(tmp_path)  # not the scenario's folder, and not on sys.path
    out = tmp_path / "run"
    metrics = run_ok("scenarios/user.toml", out)
    assert metrics["controller"] == kind
    # the resolved scenario names the file itself, so that it runs from anywhere
    assert resolved_kind(out) == f"{(folder / f'{module}.py').resolve()}:Tiny"
    assert f"{kind}_e_u" in (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert module not in sys.modules  # loaded from its file, not imported by name


def test_an_import_path_is_found_on_sys_path(tmp_path, monkeypatch):
    kind, module = unique("onpath"), unique("onpath_mod")
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / f"{module}.py").write_text(controller_source(kind))
    scenario(tmp_path / "scenarios" / "user.toml", f"{module}:Tiny")
    monkeypatch.syspath_prepend(str(lib))
    out = tmp_path / "run"
    assert run_ok(tmp_path / "scenarios" / "user.toml", out)["controller"] == kind
    assert resolved_kind(out) == f"{module}:Tiny"  # importable by name: kept as written
    assert sys.modules[module].Tiny is get(f"{module}:Tiny")  # known by its path, not its kind


def test_next_to_the_scenario_comes_before_sys_path(tmp_path, monkeypatch):
    module = unique("both_mod")
    beside_kind, path_kind = unique("beside"), unique("onpath")
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / f"{module}.py").write_text(controller_source(path_kind))
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / f"{module}.py").write_text(controller_source(beside_kind))
    scenario(tmp_path / "scen" / "user.toml", f"{module}:Tiny")
    monkeypatch.syspath_prepend(str(tmp_path / "lib"))
    assert run_ok(tmp_path / "scen" / "user.toml", tmp_path / "run")["controller"] == beside_kind


def test_a_file_path_names_a_controller(tmp_path, monkeypatch):
    kind = unique("file")
    (tmp_path / "scen" / "lib").mkdir(parents=True)
    code = tmp_path / "scen" / "lib" / "my controller.py"  # any file name, spaces too
    code.write_text(controller_source(kind, cls="Mine"))
    monkeypatch.chdir(tmp_path)
    # relative to the scenario file, not to the working directory
    scenario(tmp_path / "scen" / "relative.toml", "lib/my controller.py:Mine")
    out = tmp_path / "rel"
    assert run_ok("scen/relative.toml", out)["controller"] == kind
    assert resolved_kind(out) == f"{code.resolve()}:Mine"
    # absolute
    scenario(tmp_path / "elsewhere" / "absolute.toml", f"{code.resolve()}:Mine")
    assert run_ok(tmp_path / "elsewhere" / "absolute.toml", tmp_path / "abs")["controller"] == kind


def fake_distribution(root, entry_points: str, name: str = "fake") -> None:
    """An installed distribution as importlib.metadata finds it: ``<name>-0.1.dist-info``
    with METADATA and entry_points.txt, in the folder ``root`` (put it on sys.path)."""
    info = root / f"{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[auv_mj.controllers]\n{entry_points}\n")


def test_an_entry_point_of_an_installed_distribution(tmp_path, monkeypatch):
    kind, module = unique("plugin"), unique("plugin_mod")
    site = tmp_path / "site"
    site.mkdir()
    (site / f"{module}.py").write_text(controller_source(kind, cls="Plugin"))
    fake_distribution(site, f"{kind} = {module}:Plugin")
    monkeypatch.syspath_prepend(str(site))
    assert metadata.distribution("fake").version == "0.1"
    assert kind in metadata.entry_points(group=registry.ENTRY_POINT_GROUP).names
    assert kind in kinds()  # listed before it is loaded
    assert module not in sys.modules
    # a scenario names it by its kind, like a built-in
    scenario(tmp_path / "user.toml", kind)
    out = tmp_path / "run"
    assert run_ok(tmp_path / "user.toml", out)["controller"] == kind
    assert resolved_kind(out) == kind
    assert get(kind) is sys.modules[module].Plugin


# --------------------------------------------------------------------------- errors


BAD_MODULE = """from dataclasses import dataclass

from auv_mj.controllers import Controller


def function(meas, ref, state, params, dt):
    return (0.0, 0.0), state, None


@dataclass(frozen=True)
class P:
    pass


class NoStep(Controller):
    kind = "no_step_here"
    Params = P


class Unrelated:
    def step(self, meas, ref, state, params, dt):
        return (0.0, 0.0), state, None


class ClaimsCT(Controller):
    kind = "ct"
    Params = P

    def step(self, meas, ref, state, params, dt):
        return (0.0, 0.0), state, None
"""


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("no_such_module_xyz:Foo", "cannot import 'no_such_module_xyz' (looked next to the"),
        ("{bad}:Missing", "has no 'Missing'"),
        ("{bad}:function", "is not a controller class (got function)"),
        ("{bad}:NoStep", "does not implement step(meas, ref, state, params, dt)"),
        ("{bad}:Unrelated", "does not implement the controller interface (no kind, Params"),
        ("{bad}:ClaimsCT", "controller kind 'ct' is taken by auv_mj.controllers.ct.CT"),
        ("missing.py:Foo", "no file"),
        ("{bad}:not an identifier", "an import path is 'module:Class'"),
        ("smcc", "got 'smcc' (did you mean 'smc'?)"),
    ],
)
def test_a_wrong_import_path_is_one_line_exit_2(tmp_path, capsys, kind, message):
    bad = unique("bad_mod")
    (tmp_path / f"{bad}.py").write_text(BAD_MODULE)
    scenario(tmp_path / "user.toml", kind.format(bad=bad))
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "user.toml"), "--out", str(out), *SHORT]) == 2
    err = one_line_error(capsys)
    assert message in err
    assert "'controller.kind'" in err or "controller kind" in err
    assert not out.exists()  # nothing written


def test_a_key_the_controller_does_not_declare_is_one_line_exit_2(tmp_path, capsys):
    kind, module = unique("tiny"), unique("tiny_mod")
    (tmp_path / f"{module}.py").write_text(controller_source(kind))
    scenario(tmp_path / "user.toml", f"{module}:Tiny")
    out = tmp_path / "run"
    args = ["run", str(tmp_path / "user.toml"), "--out", str(out), *SHORT]
    assert main([*args, "--set", "controller.foo=1"]) == 2
    err = one_line_error(capsys)
    assert "unknown scenario key 'controller.foo'" in err
    assert "allowed here: gain, kind" in err  # what this controller declares
    assert main([*args, "--set", "controller.gain=-1"]) == 2  # declared, out of range
    assert "'controller.gain' must be > 0, got -1" in one_line_error(capsys)
    assert not out.exists()


def test_declared_ranges_hold_without_a_post_init(tmp_path, capsys):
    kind, module = unique("unchecked"), unique("unchecked_mod")
    (tmp_path / f"{module}.py").write_text(controller_source(kind, checked=False))
    scenario(tmp_path / "user.toml", f"{module}:Tiny")
    out = tmp_path / "run"
    args = ["run", str(tmp_path / "user.toml"), "--out", str(out), *SHORT]
    assert main([*args, "--set", "controller.gain=-1"]) == 2
    assert "'controller.gain' must be > 0, got -1" in one_line_error(capsys)


def test_a_key_of_another_kind_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "case2", "--set", "controller.mu=0.02", "--out", str(out), *SHORT]) == 2
    err = one_line_error(capsys)
    kinds = "ct and ct_aw and ct_fins"
    assert f"'controller.mu' is a key of controller kind {kinds}, not of this " in err
    assert "scenario's kind 'smc'" in err
    assert not out.exists()


def test_an_entry_point_that_fails_to_load_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    kind = unique("broken")
    fake_distribution(tmp_path / "site", f"{kind} = no_such_plugin_module:Plugin")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    scenario(tmp_path / "user.toml", kind)
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "user.toml"), "--out", str(out), *SHORT]) == 2
    err = one_line_error(capsys)
    assert f"controller kind '{kind}': entry point 'no_such_plugin_module:Plugin'" in err
    assert "failed to load: ModuleNotFoundError" in err
    assert not out.exists()


def test_a_typo_is_reported_as_such_whatever_plugins_are_installed(tmp_path, capsys, monkeypatch):
    fake_distribution(tmp_path / "site", f"{unique('broken')} = no_such_plugin_module:Plugin")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    out = tmp_path / "run"
    code = main(["run", "case1", "--set", "controller.foo=1", "--out", str(out), *SHORT])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "unknown scenario key 'controller.foo'" in err


# --------------------------------------------------------------------------- rerun


def test_the_resolved_scenario_of_the_example_reruns_from_its_run_folder(tmp_path, monkeypatch):
    first = tmp_path / "first"
    run_ok(EXAMPLE, first)
    canonical = resolved_kind(first)
    assert canonical == f"{(ROOT / 'examples' / 'los_pid.py').resolve()}:LosPid"
    # from the run folder (no los_pid.py beside scenario.toml there), by a relative path
    monkeypatch.chdir(first)
    again = tmp_path / "again"
    run_ok("scenario.toml", again)
    assert resolved_kind(again) == canonical
    for name in ("timeseries.csv", "scenario.toml"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
