"""A sweep spec (auv_mj.sweep.spec) of any grid size is planned or refused before anything of
its size is allocated.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auv_mj.cli import main
from auv_mj.sweep import planning, spec

CAP = 500  # MAX_RUNS for these tests: the same check, at a size each example plans quickly
KEYS = ("controller.l", "controller.K1", "controller.K2", "controller.K3", "controller.mu")


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    num=st.integers(1, 10**12),
    seeds=st.integers(1, 10**12),
    axes=st.integers(1, len(KEYS)),
)
def test_any_grid_size_is_planned_or_refused_before_it_is_allocated(
    tmp_path, monkeypatch, capsys, num, seeds, axes
):
    grid = tmp_path / "grid.toml"
    body = 'name = "g"\nbase = "case1"\n'
    for i in range(axes):
        body += f'[[axes]]\nkey = "{KEYS[i]}"\n'
        body += f"start = 0.1\nstop = 1.0\nnum = {num}\n"
    body += f"[[axes]]\nseeds = {seeds}\n"
    grid.write_text(body)
    resolved = []
    real = planning.resolve
    with monkeypatch.context() as m:
        m.setattr(spec, "MAX_RUNS", CAP)
        m.setattr(planning, "resolve", lambda *a, **k: resolved.append(1) or real(*a, **k))
        code = main(["sweep", str(grid), "--dry-run"])
    out, err = capsys.readouterr()
    planned = num**axes * seeds
    if planned > CAP:  # refused from the axes' sizes alone: not one run resolved
        assert code == 2 and resolved == []
        if max(num, seeds) <= 10_000:  # else an axis's own cap refuses it first
            assert f"the spec plans {planned} runs; at most {CAP} are allowed" in err
        else:
            assert "must be at most 10000" in err
    else:  # every run planned, each resolved once, and the base
        assert code == 0 and f"{planned} runs" in out
        assert len(resolved) == planned + 1


@pytest.mark.parametrize("num", [CAP, CAP + 1])
def test_the_cap_is_the_last_grid_planned(tmp_path, monkeypatch, capsys, num):
    grid = tmp_path / "grid.toml"
    grid.write_text(
        f'name = "g"\nbase = "case1"\n[[axes]]\nkey = "controller.l"\n'
        f"start = 0.1\nstop = 1.0\nnum = {num}\n"
    )
    monkeypatch.setattr(spec, "MAX_RUNS", CAP)
    assert main(["sweep", str(grid), "--dry-run"]) == (0 if num <= CAP else 2)
