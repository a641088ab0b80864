"""Running a sweep (auv_mj.sweep.execution): a scheduler address that answers nothing fails
fast, naming it, and writes nothing.
"""

from __future__ import annotations

import time

from helpers import one_line, tiny_spec

from auv_mj.cli import main


def test_a_scheduler_address_fails_fast_naming_it_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    spec = str(tiny_spec(tmp_path))
    for address in ("tcp://127.0.0.1:9", "not an address", "tcp://127.0.0.1:99999"):
        t0 = time.perf_counter()
        assert main(["sweep", spec, "--out", str(out), "--scheduler", address]) == 2
        assert time.perf_counter() - t0 < 5.0
        assert address.split("//")[-1].split(":")[0] in one_line(capsys.readouterr().err)
        assert not out.exists()
