"""The MuJoCo callback registry (auv_mj.callbacks).

- A single registered plant's handler is installed as ``mjcb_control`` itself; it must still
  leave every other ``MjData`` untouched, and the dispatcher must take over as soon as a
  second simulation registers.
- An exception inside the callback is one clear line naming the callback and the time, no
  callback stays installed, and the next simulation runs normally.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import DT, QUIET, builtin, fake_disturbance, metrics_of, one_line, run_cli, steps_to

from auv_mj import callbacks, outputs, simulation
from auv_mj.plant import Plant


def _bare_copy(plant: Plant) -> tuple[mujoco.MjData, mujoco.MjData]:
    """Two fresh MjData of the plant's model in the same moving state."""
    out = []
    for _ in range(2):
        d = mujoco.MjData(plant.model)
        d.qvel[:] = (0.7, -0.2, 0.3)
        d.ctrl[:] = (5.0, 1.0)
        out.append(d)
    return out[0], out[1]


def test_a_single_plant_is_installed_directly_and_leaves_other_data_untouched():
    plant = Plant.load(input_limits=None)
    plant.reset(velocity=(1.0, 0.0, 0.0))
    stepped, reference = _bare_copy(plant)
    for _ in range(50):  # what MuJoCo alone does to an MjData
        mujoco.mj_step(plant.model, reference)
    with plant:
        assert callbacks.installed()
        assert mujoco.get_mjcb_control() is plant.hydro.handler  # no dispatcher in between
        for _ in range(50):
            mujoco.mj_step(plant.model, stepped)  # the handler is called, and must return
        plant.step(10)
    np.testing.assert_array_equal(stepped.qpos, reference.qpos)
    np.testing.assert_array_equal(stepped.qvel, reference.qvel)
    assert plant.state.u < 1.0  # the plant itself did feel its hydrodynamics
    assert not callbacks.installed()
    assert mujoco.get_mjcb_control() is None


def test_a_second_plant_switches_to_the_dispatcher_and_back():
    first, second = Plant.load(), Plant.load()
    with first:
        assert mujoco.get_mjcb_control() is first.hydro.handler
        with second:
            assert mujoco.get_mjcb_control() is callbacks._dispatch
            assert callbacks.installed()
        assert mujoco.get_mjcb_control() is first.hydro.handler
        second.step(3)  # registers for the call only, then hands back
        assert mujoco.get_mjcb_control() is first.hydro.handler
    assert mujoco.get_mjcb_control() is None


def test_suspending_for_a_compile_puts_the_direct_handler_back():
    plant = Plant.load()
    with plant:
        Plant.load()  # compiles inside callbacks.suspended()
        assert mujoco.get_mjcb_control() is plant.hydro.handler
    assert not callbacks.installed()


def test_a_foreign_callback_blocks_registration_without_registering():
    def foreign(m, d):
        pass

    plant = Plant.load()
    mujoco.set_mjcb_control(foreign)
    try:
        with pytest.raises(callbacks.CallbackError, match="another mjcb_control"):
            callbacks.register(plant.data, plant.hydro.handler, guarded=True)
        assert not callbacks.is_registered(plant.data)
        callbacks.unregister(plant.data)  # idempotent, and leaves the foreign one alone
        assert mujoco.get_mjcb_control() is foreign
    finally:
        mujoco.set_mjcb_control(None)


def test_an_exception_in_the_callback_is_one_line_keeps_the_run_and_the_next_run_works(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(simulation, "Disturbance", fake_disturbance(None))
    out = tmp_path / "broken"
    status, _, stderr = run_cli(["run", "case1", "--out", str(out), "--quiet", "--set", "t_end=5"])
    assert status == 1
    line = one_line(stderr)
    assert "hydrodynamics callback (mjcb_control) failed at t = 0.505 s" in line
    assert "ZeroDivisionError: test disturbance" in line and "kept in" in line
    assert mujoco.get_mjcb_control() is None and not callbacks.installed()
    # what was simulated is kept, every file finished, status "error"
    m = metrics_of(out)
    assert (
        m["status"] == "error" and m["steps"] == steps_to(0.505) and "mjcb_control" in m["message"]
    )
    assert outputs.read_csv(out / "timeseries.csv")["t"][-1] == 0.5
    assert (out / "recording.rrd").is_file() and not list(out.glob("*.partial"))

    monkeypatch.undo()
    again = tmp_path / "again"
    status, _, _ = run_cli(["run", "case1", "--out", str(again), *QUIET, "--set", "t_end=5"])
    assert status == 0 and metrics_of(again)["steps"] == round(5.0 / DT)
    reference = simulation.run(builtin("case1", ("t_end", 5.0)))
    assert (
        outputs.read_csv(again / "timeseries.csv")["x"].tolist() == reference.columns["x"].tolist()
    )
