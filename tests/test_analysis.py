"""The theory analysis (auv_mj.analysis): each check would fail if the analysis were wrong.

- (17) is a theorem given the rate bound: on Cases 1 and 3 (the two CT cases, one per
  trajectory) with the noise off, a violation is a bug in the code or in the estimate of
  Delta_bar; and the check has teeth (half the estimated rate bound is violated);
- J_b of (22), as the analysis evaluates it, against central differences of the fast
  subsystem (21) in tau_c;
- tau_d of (23), as the analysis computes it along a run, against the fixed point of (21)
  integrated with the slow variables frozen at that sample;
- the windup and interval detectors against constructed cases; (35) and (31) hold on Case 1;
- ``auv-mj analyze``: its outputs, and one line with exit status 2 on bad input.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from auv_mj.controllers import ct
from auv_mj.controllers.saturation import sigma

from auv_mj import analysis
from auv_mj.scenario import load
from auv_mj.trajectories import get_trajectory

NO_NOISE = ("disturbance.noise", False)


def scenario(name: str, t_end: float, *extra):
    return load(name, [NO_NOISE, ("t_end", t_end), *extra])


@pytest.fixture(scope="module")
def case1():
    sc = scenario("case1", 80.0)
    report, series = analysis.analyze_scenario(sc)
    return sc, report, series


@pytest.fixture(scope="module")
def case3():
    sc = scenario("case3", 30.0)
    report, series = analysis.analyze_scenario(sc)
    return sc, report, series


def test_do_bound_17_holds_on_case1_without_noise(case1):
    _, report, _ = case1
    do = report["do_bound_17"]
    assert do["checked_on"].startswith("samples of every physics step")
    assert do["status"] == "holds", do
    assert do["Delta_bar"] > 0 and do["ultimate"] == pytest.approx(do["Delta_bar"] / 10.0)


def test_do_bound_17_holds_on_case3_without_noise(case3):
    _, report, _ = case3
    do = report["do_bound_17"]
    assert do["status"] == "holds", do
    assert do["K1"] == 50.0


@pytest.mark.parametrize("which", ["case1", "case3"])
def test_do_bound_17_has_teeth(which, request):
    """The check is not vacuous: the smallest multiple f of Delta_bar / K1 that (17) needs on
    these samples is at most 1 (it holds) and not far below (the estimate is within 4x of
    what the run needs: a bound four times smaller would be violated)."""
    sc, report, series = request.getfixturevalue(which)
    K1 = sc.controller_params().K1
    t, e1 = series["t"], series["e1_norm"]
    needed = (e1 - e1[0] * np.exp(-K1 * t)) * K1 / report["do_bound_17"]["Delta_bar"]
    assert 0.25 < needed.max() <= 1.0


def test_do_bound_17_not_applicable_with_noise():
    sc = load("case1", [("t_end", 5.0)])
    report, _ = analysis.analyze_scenario(sc, fine=False)
    assert report["do_bound_17"]["status"] == "not_applicable"
    assert "noise" in report["do_bound_17"]["reason"]


def _random_point(rng):
    meas = (
        rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi),
        rng.uniform(0.0, 2.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5),
    )  # fmt: skip
    ref = get_trajectory("trajectory1").sample(rng.uniform(0, 600))
    delta = (rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2))
    return meas, ref, delta


@pytest.mark.parametrize("params", [ct.CASE1, ct.CASE3])
def test_jacobian_22_matches_finite_differences(params):
    """J_b = d(tau_c')/d(tau_c) of (21): the analysis' rates are -diag(J_b) and J_b is
    diagonal, at unsaturated and at saturated tau_c."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        meas, ref, delta = _random_point(rng)
        tau_c = np.array([rng.uniform(-3, 3) * params.tau_u_max,
                          rng.uniform(-3, 3) * params.tau_r_max])  # fmt: skip
        fd = np.empty((2, 2))
        for j in range(2):
            h = 1e-4 * params.tau_max[j]
            up, dn = tau_c.copy(), tau_c.copy()
            up[j] += h
            dn[j] -= h
            fu = np.array(ct.fast_rate(meas, ref, tuple(up), delta, params))
            fl = np.array(ct.fast_rate(meas, ref, tuple(dn), delta, params))
            fd[:, j] = (fu - fl) / (2 * h)
        rates = analysis.fast_rates(tau_c[None, :], params)[0]
        scale = max(abs(fd).max(), 1e-12)
        np.testing.assert_allclose(np.diag(fd), -rates, rtol=1e-5, atol=1e-9 * scale)
        assert abs(fd[0, 1]) < 1e-4 * scale and abs(fd[1, 0]) < 1e-4 * scale  # round-off only


def test_quasi_steady_23_is_the_fixed_point_of_the_frozen_fast_subsystem(case1):
    """At samples of Case 1 where tau_d exists, integrate (21) in tau_c with z, e2, Delta and
    the reference frozen: sigma(tau_c) and tau_c reach the analysis' sigma(tau_d), tau_d."""
    sc, _, series = case1
    params = sc.controller_params()
    traj = get_trajectory(sc.table["trajectory"])
    t = series["t"]
    run = _columns(sc)
    found = 0
    for k in np.nonzero(np.isfinite(series["tau_d_u"]) & (t > 35.0))[0][::200][:4]:
        meas = tuple(run[n][k] for n in ("x", "y", "psi", "u", "v", "r"))
        ref = traj.sample(float(t[k]))
        delta = (run["delta_x"][k], run["delta_y"][k])
        tau = np.array([run["tau_cu"][k], run["tau_cr"][k]])
        h = 1.0  # s; the frozen system relaxes at ~0.1 1/s: forward Euler is stable
        for _ in range(4000):
            tau = tau + h * np.array(ct.fast_rate(meas, ref, tuple(tau), delta, params))
        sig = (sigma(tau[0], params.tau_u_max), sigma(tau[1], params.tau_r_max))
        np.testing.assert_allclose(sig, (series["sigma_d_u"][k], series["sigma_d_r"][k]),
                                   rtol=1e-6, atol=1e-6)  # fmt: skip
        np.testing.assert_allclose(tau, (series["tau_d_u"][k], series["tau_d_r"][k]),
                                   rtol=1e-5, atol=1e-5)  # fmt: skip
        found += 1
    assert found >= 3


_CACHE: dict = {}


def _columns(sc):
    """The logged columns of ``sc`` (simulated once per scenario)."""
    key = sc.to_toml()
    if key not in _CACHE:
        from auv_mj.simulation import run

        _CACHE[key] = run(sc, keep_columns=True).columns
    return _CACHE[key]


def test_bounds_31_and_35_hold_on_case1_from_the_end_of_windup(case1):
    _, report, _ = case1
    te, sb = report["tau_e_bound_31"], report["S_bound_35"]
    assert te["t0"] > 0  # tau_d does not exist during the initial saturation
    assert te["from_start"]["status"] == "not_applicable"
    assert te["status"] == "holds" and sb["status"] == "holds", (te, sb)
    assert sb["L"] == pytest.approx(max(1 / 31.51, 0.35 / 8.33))
    assert sb["L_run"] <= sb["L"] * (1 + 1e-9)  # (34): L bounds what the run shows


def test_time_scales_do_not_separate_with_the_printed_gains(case1):
    _, report, _ = case1
    fs = report["fast_subsystem_22"]
    m11, m33 = 31.51, 8.33
    assert fs["rate_unsaturated"] == pytest.approx(min(1 / m11**2, 0.35**2 / m33**2) / 0.01)
    assert fs["ratio_to_K3_unsaturated"] < 1e-3
    assert fs["time_fraction_separated_from_K3"] == 0.0
    assert fs["status"] == "not_applicable"


def test_intervals_and_windup_detector_on_a_constructed_case():
    t = np.arange(0.0, 50.0, 0.5)
    tau_max = 30.0
    ramp = np.interp(t, [0, 10, 20, 30, 40, 50], [0, 0, 10, 10, 0, 0]) * tau_max
    w = analysis.windup(t, ramp, tau_max, threshold=3.0)
    # above 3 tau_max from t = 13.5 (first sample past 13) to t = 37.0 (first sample below)
    assert w["intervals"] == [[13.5, 37.0]]
    assert w["count"] == 1 and w["total_time"] == pytest.approx(23.5)
    assert w["max_ratio"] == pytest.approx(10.0) and 20.0 <= w["max_at"] <= 30.0
    assert analysis.windup(t, 0.5 * ramp / 10, tau_max)["count"] == 0  # never beyond
    both = analysis.intervals(t, (t < 2) | (t >= 49))
    assert both == [(0.0, 2.0), (49.0, 49.5)]  # a run to the end ends at the last sample


def test_windup_detector_on_a_frozen_fast_subsystem_whose_demand_exceeds_the_limit():
    """Frozen slow variables with sigma(tau_d) of (23) beyond the limit: (21) integrates
    tau_c without bound; the detector sees it wound up from the time it passes 3 tau_max."""
    params = ct.CASE1
    meas, ref = (0.0, -2.0, 0.0, 0.2, 0.0, 0.0), get_trajectory("trajectory1").sample(0.0)
    demand = ct.quasi_steady_input(meas, ref, (0.0, 0.0), params)
    assert abs(demand[1]) > params.tau_r_max  # no quasi-steady state: Case 1's start
    h, n = 0.01, 3000
    taus = np.zeros((n, 2))
    for k in range(1, n):
        taus[k] = taus[k - 1] + h * np.array(
            ct.fast_rate(meas, ref, tuple(taus[k - 1]), (0.0, 0.0), params)
        )
    t = np.arange(n) * h
    w = analysis.windup(t, taus[:, 1], params.tau_r_max)
    first = t[np.argmax(np.abs(taus[:, 1]) > 3 * params.tau_r_max)]
    assert w["count"] == 1 and w["intervals"][0][0] == pytest.approx(first)
    assert w["intervals"][0][1] == pytest.approx(t[-1])  # still wound up at the end
    assert abs(taus[-1, 1]) > abs(taus[n // 2, 1]) * 1.5  # growing, ~linearly


@pytest.mark.slow
def test_cli_analyze_writes_its_outputs(tmp_path):
    from auv_mj.cli import main

    out = tmp_path / "run"
    assert main(["run", "case1", "--set", "t_end=6", "--out", str(out), "--quiet",
                 "--no-record"]) == 0  # fmt: skip
    assert main(["analyze", str(out), "--record"]) == 0
    report = json.loads((out / "analysis.json").read_text())
    for key in ("do_bound_17", "fast_subsystem_22", "quasi_steady_23", "tau_e_bound_31",
                "S_bound_35", "windup"):  # fmt: skip
        assert report[key]["status" if key != "windup" else "u"]
    assert (out / "analysis" / "analysis_bounds.png").stat().st_size > 0
    assert (out / "analysis" / "analysis_fast.png").stat().st_size > 0
    assert (out / "analysis.rrd").stat().st_size > 0
    manifest = json.loads((out / ".auv-mj-manifest.json").read_text())["files"]
    assert {"analysis.json", "analysis.rrd", "analysis/analysis_bounds.png",
            "timeseries.csv"} <= set(manifest)  # fmt: skip
    assert report["do_bound_17"]["resimulation_max_deviation"] == 0.0  # reproduced exactly


def test_cli_analyze_refuses_bad_input(tmp_path, capsys):
    from auv_mj.cli import main

    assert main(["analyze", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a run folder" in err[0]
    assert main(["analyze", str(tmp_path / "missing")]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert main(["run", "case2", "--set", "t_end=1", "--analyze", "--out",
                 str(tmp_path / "smc")]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'smc' run" in err[0]
    assert not (tmp_path / "smc").exists()  # refused before anything is written
    assert list(tmp_path.iterdir()) == []
