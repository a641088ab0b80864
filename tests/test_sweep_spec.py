"""A sweep spec (auv_mj.sweep.spec) of any grid size is planned or refused before anything of
its size is allocated.
"""

from __future__ import annotations

import time

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auv_mj.cli import main


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    num=st.integers(1, 10**12),
    seeds=st.integers(1, 10**12),
    axes=st.integers(1, 6),
)
def test_any_grid_size_is_planned_or_refused_before_it_is_allocated(tmp_path, num, seeds, axes):
    spec = tmp_path / "grid.toml"
    body = 'name = "g"\nbase = "case1"\n'
    for i in range(axes):
        body += f'[[axes]]\nkey = "controller.{"lKKKm"[i % 5]}{"" if i < 5 else i}"\n'
        body += f"start = 0.1\nstop = 1.0\nnum = {num}\n"
    body += f"[[axes]]\nseeds = {seeds}\n"
    spec.write_text(body)
    t0 = time.perf_counter()
    code = main(["sweep", str(spec), "--dry-run"])
    assert code in (0, 2)
    assert time.perf_counter() - t0 < 20
