"""What the paper's theory promises, measured along one run of the CT controller.

The seed paper (*Horizontal Trajectory Tracking Control for Underactuated Autonomous
Underwater Vehicles Based on Contraction Theory*, J. Mar. Sci. Eng. 11(4), 805, 2023,
doi:10.3390/jmse11040805) proves its controller with four statements; this module evaluates
each along a run (``docs/theory.md`` has the derivations and what the cases show):

- **(17)**, the disturbance observer: ||e1(t)|| <= ||e1(0)|| exp(-K1 t) + Delta_bar / K1, with
  e1 = Delta_hat - Delta, chi_1 = 1 (identity metric, as the paper's e1' = -K1 e1 - Delta'),
  e0 = 0 (the nominal system's equilibrium: the tightest choice of (17)'s e0(0)) and
  Delta_bar = sup ||Delta'|| (Assumption 2) *estimated from the run*: the largest secant
  ||Delta(t_k+1) - Delta(t_k)|| / (t_k+1 - t_k) over the logged samples. Not applicable when
  the held white noise of eq. (40) is on (Delta jumps every noise sample: Assumption 2 fails).
- **(22)**, the fast subsystem: J_b = -(1/mu) g^T g diag(sigma'), diagonal (g^T g =
  diag(1/m11^2, l^2/m33^2)), so in the identity metric (chi_2 = 1) it contracts at the rate
  min(sigma'_u / m11^2, l^2 sigma'_r / m33^2) / mu; compared with the slow rates K3 (of S,
  eq. (24)) and K2 (of e2 given S, eq. (18)). The singular-perturbation argument needs the
  fast rate well above K3: the separation is said to hold when it is at least
  ``separation`` (10) times K3.
- **(23)**, the quasi-steady state: sigma(tau_d) = g^-1 (-K3 S - Phi - Delta + eta_d'' - K2
  e2') (:func:`auv_mj.controllers.ct.quasi_steady_input`, true Delta as printed); tau_d exists
  only while both components lie inside the limits. Windup: |tau_c| beyond ``windup`` (3)
  times the limit, where sigma' < 0.01 and the fast rate has fallen a hundredfold.
- **(31)**, the control error tau_e = tau_c - tau_d, on a window [t0, t_end] where tau_d
  exists and tau_c is not wound up: ||tau_e(t)|| <= lambda2/(lambda2 - mu c1) ||tau_e(t0)||
  exp(-(lambda2 - mu c1)(t - t0)/mu) + mu (c2 v1 + c3)/(lambda2 - mu c1), with lambda2 the
  smallest of min_i (g^T g)_ii min(sigma'(tau_c,i), sigma'(tau_d,i)) over the window (the
  contraction rate of (28) on the segment from tau_d to tau_c) and c1, c2, c3 of (29) fitted
  to the run: the perturbation of the boundary layer of the practical law (26) is
  p = tau_d' + g^T e1 / mu (the paper's (27) omits the g^T e1 / mu that replacing Delta by
  Delta_hat adds), tau_d' by finite differences; (c1, c2, c3) >= 0 with
  ||p|| <= c1 ||tau_e|| + c2 ||e1|| + c3 at every sample of the window, chosen on a grid to
  make the bound's final term smallest; v1 the sup of (17) over the window.
- **(35)**, the sliding variable: S' = -K3 S + g (sigma(tau_c) - sigma(tau_d)) exactly (the
  corrected (33)), L = max(1/m11, l/m33) (sigma is 1-Lipschitz and g = R diag(1/m11,
  l/m33): eq. (34)), chi_3 = 1, S0 = 0: ||S(t)|| <= ||S(t0)|| exp(-K3 (t - t0)) + (L/K3)
  sup_[t0, t] ||tau_e||; and the a-priori form with (31) in place of the measured ||tau_e||.

Each bound is reported as ``holds``, ``violated`` (first time ``t``) or ``not_applicable``
(from ``t``, an assumption fails), with its numbers, in ``analysis.json``
(:func:`analyze_folder`); figures and a recording of the signals are drawn by
:mod:`auv_mj.viz.theory_figures`.

Everything is computed from the logged samples of ``timeseries.csv`` (20 Hz by default):
the CT columns hold tau_c, Delta_hat and the true Delta, the loop's the state; the reference
and its derivatives are re-sampled from the scenario's trajectory. Nothing is re-simulated
unless asked (:func:`analyze_scenario` runs ``simulation.run(keep_columns=True)``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from auv_mj.controllers.ct import CTParams, quasi_steady_input
from auv_mj.controllers.transform import transform
from auv_mj.errors import InputError, interruptible, warnings_as_lines
from auv_mj.textio import write_atomic
from auv_mj.trajectories import get_trajectory

NEEDED = (
    "t", "x", "y", "psi", "u", "v", "r",
    "tau_cu", "tau_cr", "dhat_x", "dhat_y", "delta_x", "delta_y",
)  # fmt: skip
"""The logged columns the analysis reads (the loop's and the CT controller's)."""

SEPARATION = 10.0
"""The fast rate must be this many times the slow rate K3 for the time scales to separate."""

WINDUP = 3.0
"""|tau_c| / tau_max beyond which tau_c is wound up (sigma' = sech^2(3) = 0.0099)."""

FIGURES = ("analysis_bounds.png", "analysis_fast.png")
OUTPUTS = ("analysis.json", "analysis", "analysis.rrd")

SIGNALS = (
    ("e1_norm", "m/s^2", "||e1|| = ||Delta_hat - Delta||, eq. (16)"),
    ("bound_17", "m/s^2", "bound (17) on ||e1||"),
    ("rate_u", "1/s", "surge rate of the fast subsystem, sigma'_u / (mu m11^2), eq. (22)"),
    ("rate_r", "1/s", "yaw rate of the fast subsystem, l^2 sigma'_r / (mu m33^2), eq. (22)"),
    ("tau_c_ratio_u", "-", "tau_cu / tau_u,max (windup beyond WINDUP)"),
    ("tau_c_ratio_r", "-", "tau_cr / tau_r,max"),
    ("sigma_d_u", "N", "sigma(tau_d) surge of eq. (23) (outside the limit: no tau_d)"),
    ("sigma_d_r", "N m", "sigma(tau_d) yaw of eq. (23)"),
    ("tau_d_u", "N", "quasi-steady state tau_d surge, eq. (23) (NaN where none)"),
    ("tau_d_r", "N m", "quasi-steady state tau_d yaw, eq. (23)"),
    ("tau_e_norm", "-", "||tau_c - tau_d|| (N and N m mixed, as the paper's norm)"),
    ("bound_31", "-", "bound (31) on ||tau_e|| (NaN outside its window)"),
    ("S_norm", "m/s", "||S||, eq. (18)"),
    ("bound_35", "m/s", "bound (35) on ||S|| with the measured ||tau_e||"),
    ("bound_35_31", "m/s", "bound (35) with (31) in place of ||tau_e||"),
)
"""The per-sample series of the analysis (name, unit, meaning), also in the recording."""


# --------------------------------------------------------------------------------------------
# loading


def load_run(folder: Path) -> tuple[Any, dict[str, np.ndarray], dict]:
    """(scenario, logged columns, metrics) of a finished CT run folder; InputError (one line)
    if it is not one."""
    from auv_mj import inputs, outputs
    from auv_mj.scenario import ScenarioError, load

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"analyze: {folder} is not a run folder (not a folder)")
    for name in ("metrics.json", "scenario.toml", "timeseries.csv"):
        if not (folder / name).is_file():
            raise InputError(f"analyze: {folder} is not a run folder (no {name})")
    try:
        values = inputs.load_json(folder / "metrics.json", "run folder")
        if not isinstance(values, dict) or "status" not in values:
            raise ValueError("metrics.json is not a run's metrics")
        scenario = load(folder / "scenario.toml")
        inputs.check_file(folder / "timeseries.csv", "run folder", inputs.MAX_CSV_BYTES)
        series = outputs.read_csv(folder / "timeseries.csv")
    except ScenarioError as exc:
        raise InputError(f"analyze: {folder}/scenario.toml: {exc}") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"analyze: {folder} is not a readable run folder: {exc}") from None
    check_ct(scenario, f"analyze: {folder}")
    missing = [n for n in NEEDED if n not in series]
    if missing:
        raise InputError(
            f"analyze: {folder}/timeseries.csv lacks the columns {', '.join(missing)} "
            "(written by another version or controller?)"
        )
    if series["t"].size < 3:
        raise InputError(f"analyze: {folder} holds {series['t'].size} samples; at least 3 needed")
    for name in NEEDED:  # the bounds of (17)-(35) are computed on finite samples only
        bad = np.flatnonzero(~np.isfinite(series[name]))
        if bad.size:
            raise InputError(
                f"analyze: {folder}/timeseries.csv: column {name} holds {bad.size} non-finite "
                f"values (the first at data row {bad[0] + 1}); the bounds need finite samples "
                "(a run whose own states ran away: analyze a shorter t_end)"
            )
    return scenario, series, values


def check_ct(scenario, where: str) -> None:
    """InputError unless ``scenario`` runs the CT controller (``ct`` or a variant of it whose
    parameters are :class:`~auv_mj.controllers.ct.CTParams`, e.g. ``ct_aw``)."""
    try:
        params = scenario.controller_params()
    except Exception as exc:  # an import path that no longer imports, ...
        raise InputError(f"{where}: cannot build its controller: {exc}") from None
    if not isinstance(params, CTParams):
        raise InputError(
            f"{where} is a {scenario.controller_name!r} run; the analysis is of the CT "
            "controller's theory, eqs. (15)-(35): run it on a ct or ct_aw run"
        )


# --------------------------------------------------------------------------------------------
# small pieces (tested on their own)


def intervals(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Maximal runs of consecutive samples where ``mask`` holds, as (first time, time of the
    first sample after the run, or the last sample's time if it lasts to the end)."""
    mask = np.asarray(mask, bool)
    if mask.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    n = t.size
    last = n - 1
    return [(float(t[s]), float(t[min(e, last)])) for s, e in zip(starts, ends, strict=True)]


def windup(
    t: np.ndarray, tau_c: np.ndarray, tau_max: float, threshold: float = WINDUP
) -> dict[str, Any]:
    """Windup of one channel: the intervals where |tau_c| > threshold tau_max (sigma is flat
    there: sigma' < sech^2(threshold)), their total and longest duration, the largest
    |tau_c| / tau_max and when."""
    ratio = np.abs(tau_c) / tau_max
    spans = intervals(t, ratio > threshold)
    k = int(np.argmax(ratio))
    return {
        "threshold": threshold,
        "intervals": [list(s) for s in spans[:20]],
        "count": len(spans),
        "total_time": float(sum(b - a for a, b in spans)),
        "longest": float(max((b - a for a, b in spans), default=0.0)),
        "last_end": spans[-1][1] if spans else None,
        "max_ratio": float(ratio[k]),
        "max_at": float(t[k]),
    }


def fast_rates(tau_c: np.ndarray, params: CTParams) -> np.ndarray:
    """(n, 2) rates of J_b, eq. (22), in 1/s: sigma'_u/(mu m11^2), l^2 sigma'_r/(mu m33^2)
    (its eigenvalues, negated; J_b is diagonal)."""
    m11, m33 = params.masses
    gtg = np.array([1.0 / m11**2, params.l**2 / m33**2])
    tau_max = np.array(params.tau_max)
    return gtg * (1.0 - np.tanh(np.asarray(tau_c) / tau_max) ** 2) / params.mu


def sigma_prime(tau: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    return 1.0 - np.tanh(tau / tau_max) ** 2


def _check(
    t: np.ndarray, value: np.ndarray, bound: np.ndarray, rtol: float = 1e-9
) -> dict[str, Any]:
    """holds / violated at t, and how tight: value and bound on the same samples."""
    ok = np.isfinite(bound) & np.isfinite(value)
    if not ok.any():
        return {"status": "not_applicable", "t": float(t[0]), "reason": "no finite bound"}
    tt, v, b = t[ok], value[ok], bound[ok]
    over = v > b * (1 + rtol) + 1e-15
    out: dict[str, Any] = {}
    if over.any():
        k = int(np.argmax(over))
        worst = int(np.argmax(v / np.maximum(b, 1e-300)))
        out.update(
            status="violated",
            t=float(tt[k]),
            violated_time=float(np.count_nonzero(over) / over.size * (tt[-1] - tt[0])),
            worst_ratio=float(v[worst] / b[worst]),
            worst_at=float(tt[worst]),
        )
    else:
        out.update(status="holds", t=None)
    ratio = b / np.maximum(v, 1e-300)
    out.update(
        slack_min=float(np.min(ratio)),  # bound / value: 1 means tight
        slack_median=float(np.median(ratio)),
        slack_final=float(ratio[-1]),
        value_final=float(v[-1]),
        bound_final=float(b[-1]),
    )
    return out


def _fit_c(
    p: np.ndarray, a: np.ndarray, b: np.ndarray, rate: float, v1: float
) -> tuple[float, float, float, float]:
    """(c1, c2, c3, J): nonnegative c with p <= c1 a + c2 b + c3 on every sample, minimising
    J = (c2 v1 + c3) / (rate - c1) on a grid (c1 < rate, the bound's final term over mu)."""
    best = (0.0, 0.0, float(np.max(p)), float(np.max(p)) / rate)
    b_scale = float(np.max(b)) or 1.0
    p_scale = float(np.max(p)) or 1.0
    c2s = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 33) * p_scale / b_scale])
    for c1 in np.linspace(0.0, 0.95 * rate, 39):
        rest = p[:, None] - c1 * a[:, None] - c2s[None, :] * b[:, None]
        c3 = np.maximum(np.max(rest, axis=0), 0.0)
        j = (c2s * v1 + c3) / (rate - c1)
        i = int(np.argmin(j))
        if j[i] < best[3]:
            best = (float(c1), float(c2s[i]), float(c3[i]), float(j[i]))
    return best


# --------------------------------------------------------------------------------------------
# the observer at every physics step


class FineDO:
    """A sink for ``simulation.run``: the observer's error ||e1|| at every physics step and
    the largest secant of Delta between consecutive steps, in O(steps) floats (not the whole
    table). :attr:`deviation` is the largest difference, at the logged times, between the
    re-simulated and the logged samples (0: the run was reproduced exactly)."""

    COMPARED = ("x", "y", "psi", "tau_cu", "tau_cr", "dhat_x", "dhat_y")

    def __init__(
        self,
        logged: Mapping[str, np.ndarray] | None = None,
        log_every: int = 1,
        K1: float | None = None,
        dt: float | None = None,
    ):
        self._K1, self._dt = K1, dt
        self._prev: np.ndarray | None = None  # (e1_x, e1_y, Delta_x, Delta_y) of the last step
        self.residual = 0.0
        self._t: list[np.ndarray] = []
        self._e1: list[np.ndarray] = []
        self._last: np.ndarray | None = None  # (t, Delta_x, Delta_y) of the last sample
        self._seen = 0
        self._logged = logged
        self._every = log_every
        self.delta_bar, self.delta_bar_at, self.deviation = 0.0, 0.0, 0.0

    def __call__(self, block: Mapping[str, np.ndarray]) -> None:
        t = block["t"]
        d = np.column_stack([block["delta_x"], block["delta_y"]])
        e1 = np.column_stack([block["dhat_x"], block["dhat_y"]]) - d
        self._t.append(np.array(t))
        self._e1.append(np.linalg.norm(e1, axis=1))
        if self._K1 is not None and self._dt is not None:  # (16) as the sampled loop runs it
            both = np.hstack([e1, d])
            if self._prev is not None:
                both = np.vstack([self._prev, both])
            a = 1.0 - self._K1 * self._dt
            r = both[1:, :2] - a * both[:-1, :2] + np.diff(both[:, 2:], axis=0)
            if r.shape[0]:
                self.residual = max(self.residual, float(np.max(np.linalg.norm(r, axis=1))))
            self._prev = both[-1:]
        if self._last is not None:  # the step from the previous block's last sample
            t, d = np.concatenate([[self._last[0]], t]), np.vstack([self._last[1:], d])
        if d.shape[0] > 1:
            sec = np.linalg.norm(np.diff(d, axis=0), axis=1) / np.diff(t)
            k = int(np.argmax(sec))
            if sec[k] > self.delta_bar:
                self.delta_bar, self.delta_bar_at = float(sec[k]), float(t[k])
        self._last = np.array([t[-1], d[-1, 0], d[-1, 1]])
        t = block["t"]
        if self._logged is not None:
            idx = np.arange(self._seen, self._seen + t.size)
            pick = idx % self._every == 0
            rows = idx[pick] // self._every
            inside = rows < self._logged["t"].size
            for name in self.COMPARED:
                a = block[name][pick][inside]
                b = self._logged[name][rows[inside]]
                if a.size:
                    self.deviation = max(self.deviation, float(np.max(np.abs(a - b))))
        self._seen += t.size

    @property
    def t(self) -> np.ndarray:
        return np.concatenate(self._t) if self._t else np.empty(0)

    @property
    def e1n(self) -> np.ndarray:
        return np.concatenate(self._e1) if self._e1 else np.empty(0)


def resimulate_do(
    scenario, logged: Mapping[str, np.ndarray] | None = None, stop=None
) -> FineDO:
    """Run ``scenario`` again, logging every physics step (``simulation.log_interval`` set
    to the timestep; the physics is the same, logging changes nothing of it), into a
    :class:`FineDO`; ``logged`` (the run's own samples) is compared on the way. ``stop`` is
    polled as by :func:`auv_mj.simulation.run`."""
    from auv_mj.scenario import resolve
    from auv_mj.simulation import SimulationError, run

    fine_scenario = resolve(scenario.table, [("simulation.log_interval", scenario.timestep)])
    K1 = scenario.controller_params().K1
    sink = FineDO(logged, scenario.log_every, K1, scenario.timestep)
    try:
        run(fine_scenario, sink=sink, keep_columns=False, stop=stop)
    except SimulationError:
        pass  # what was simulated up to the failure is in the sink, as in the run itself
    return sink


# --------------------------------------------------------------------------------------------
# the analysis


class Samples(NamedTuple):
    """The per-sample quantities every bound reads, computed once from a run's logged
    columns (arrays of n samples; (n, 2) for the vectors) and the CT parameters."""

    t: np.ndarray
    tau_c: np.ndarray  # the controller's tau_c (N, N m)
    delta: np.ndarray  # the true Delta of eq. (2) in the earth frame (m/s^2)
    e1: np.ndarray  # Delta_hat - Delta, eq. (16)
    e1n: np.ndarray  # ||e1||
    S: np.ndarray  # the sliding variable of eq. (18)
    qs: np.ndarray  # sigma(tau_d) of eq. (23)
    gte1: np.ndarray  # g^T e1
    tau_max: np.ndarray  # (tau_u,max, tau_r,max)
    params: CTParams


def samples(scenario, series: Mapping[str, np.ndarray], params: CTParams) -> Samples:
    """The :class:`Samples` of the logged ``series`` of a run of ``scenario``: S of eq. (18)
    with the reference point of eq. (6), sigma(tau_d) of eq. (23) and g^T e1, sample by
    sample (the reference re-sampled from the scenario's trajectory)."""
    t = np.asarray(series["t"], float)
    n = t.size
    meas = np.column_stack([series[k] for k in ("x", "y", "psi", "u", "v", "r")])
    tau_c = np.column_stack([series["tau_cu"], series["tau_cr"]])
    dhat = np.column_stack([series["dhat_x"], series["dhat_y"]])
    delta = np.column_stack([series["delta_x"], series["delta_y"]])
    m11, m33 = params.masses
    ell, K2 = params.l, params.K2
    trajectory = get_trajectory(scenario.table["trajectory"])
    S = np.empty((n, 2))
    qs = np.empty((n, 2))
    gte1 = np.empty((n, 2))
    e1 = dhat - delta
    for k in range(n):
        m = tuple(meas[k])
        ref = trajectory.sample(float(t[k]))
        tr = transform(m, ell, params.vehicle)
        e2x, e2y = tr.x_r - ref.x, tr.y_r - ref.y
        S[k] = (tr.xr_dot - ref.x_dot + K2 * e2x, tr.yr_dot - ref.y_dot + K2 * e2y)
        qs[k] = quasi_steady_input(m, ref, (delta[k, 0], delta[k, 1]), params)
        c, s = tr.cos_psi, tr.sin_psi
        gte1[k] = ((e1[k, 0] * c + e1[k, 1] * s) / m11, ell * (-e1[k, 0] * s + e1[k, 1] * c) / m33)
    e1n = np.linalg.norm(e1, axis=1)
    return Samples(t, tau_c, delta, e1, e1n, S, qs, gte1, np.array(params.tau_max), params)


def do_bound_17(
    s: Samples, scenario, fine: FineDO | None = None
) -> tuple[dict[str, Any], np.ndarray]:
    """(report entry, bound (17) at the logged samples): the observer's error ||e1|| against
    ||e1(0)|| exp(-K1 t) + Delta_bar / K1 (eq. (17), chi_1 = 1), Delta_bar the largest secant
    of Delta over the logged samples or, with ``fine``, over every physics step. Not
    applicable with the held noise of eq. (40) (Assumption 2 fails) or with K1 dt >= 1."""
    t, e1n, K1 = s.t, s.e1n, s.params.K1
    dt = scenario.timestep
    if fine is None:
        ft, fe1n = t, e1n
        secant = np.linalg.norm(np.diff(s.delta, axis=0), axis=1) / np.diff(t)
        kbar = int(np.argmax(secant))
        delta_bar, delta_bar_at = float(secant[kbar]), float(t[kbar])
        how = "logged samples"
    else:
        ft, fe1n = fine.t, fine.e1n
        delta_bar, delta_bar_at = fine.delta_bar, fine.delta_bar_at
        how = "samples of every physics step (the run re-simulated)"
    b17 = e1n[0] * np.exp(-K1 * (t - t[0])) + delta_bar / K1
    do = _check(ft, fe1n, fe1n[0] * np.exp(-K1 * (ft - ft[0])) + delta_bar / K1)
    do.update(
        chi1=1.0,
        K1=K1,
        e1_0=float(e1n[0]),
        Delta_bar=delta_bar,
        Delta_bar_at=delta_bar_at,
        Delta_bar_how="largest secant ||Delta(t_k+1) - Delta(t_k)|| / (t_k+1 - t_k) over the "
        + how,
        checked_on=how,
        ultimate=delta_bar / K1,
        e1_max_after_transient=float(np.max(fe1n[ft - ft[0] >= 5.0 / K1], initial=0.0)),
        K1_dt=K1 * dt,
    )
    if fine is not None:
        do["resimulation_max_deviation"] = fine.deviation
        # e1_k+1 = (1 - K1 dt) e1_k - (Delta_k+1 - Delta_k) + r_k: what the sampled loop adds
        # to (16) (the plant's step against the observer's model of eta_2')
        do["sampling_residual"] = fine.residual / dt
        do["sampling_residual_how"] = (
            "largest ||e1_k+1 - (1 - K1 dt) e1_k + Delta_k+1 - Delta_k|| / dt over the steps "
            "(m/s^3): the part of the sampled observer's error that (16) does not model"
        )
        do["ultimate_with_residual"] = (delta_bar + fine.residual / dt) / K1
    if bool(scenario.table["disturbance"]["noise"]):
        do.update(
            status="not_applicable",
            t=float(t[0]),
            reason="the held white noise of eq. (40) makes Delta jump every "
            f"{scenario.table['disturbance']['noise_sample_time']:g} s: no bound on Delta' "
            "(Assumption 2); the numbers are those of the secant estimate",
        )
    elif K1 * dt >= 1.0:
        do.update(
            status="not_applicable",
            t=float(t[0]),
            reason=f"K1 dt = {K1 * dt:g} >= 1: the forward-Euler observer is not the "
            "contracting filter of (16)",
        )
    return do, b17


def fast_subsystem_22(s: Samples, separation: float) -> tuple[dict[str, Any], np.ndarray]:
    """(report entry, (n, 2) rates): the fast subsystem's contraction rate of eq. (22) against
    the slow rates K3 (eq. (24)) and K2 (eq. (18)); the time scales separate where the rate
    is at least ``separation`` K3."""
    t, params = s.t, s.params
    m11, m33 = params.masses
    ell, K2, K3, mu = params.l, params.K2, params.K3, params.mu
    rates = fast_rates(s.tau_c, params)
    rate = rates.min(axis=1)
    best = float(min(1.0 / m11**2, ell**2 / m33**2) / mu)  # sigma' = 1: unsaturated
    kmin = int(np.argmin(rate))
    sep = rate >= separation * K3
    entry = {
        "chi2": 1.0,
        "rate_unsaturated": best,
        "rate_unsaturated_u": float(1.0 / (mu * m11**2)),
        "rate_unsaturated_r": float(ell**2 / (mu * m33**2)),
        "rate_median": float(np.median(rate)),
        "rate_min": float(rate[kmin]),
        "rate_min_at": float(t[kmin]),
        "ratio_to_K3_unsaturated": best / K3,
        "ratio_to_K3_median": float(np.median(rate)) / K3,
        "ratio_to_K2_unsaturated": best / K2,
        "ratio_to_K2_median": float(np.median(rate)) / K2,
        "time_fraction_separated_from_K3": float(np.mean(sep)),
        "time_fraction_separated_from_K2": float(np.mean(rate >= separation * K2)),
        "mu_max_for_separation": float(min(1.0 / m11**2, ell**2 / m33**2) / (separation * K3)),
        "rate_min_over_unsaturated": float(rate[kmin]) / best,
        "status": "holds" if sep.all() else "not_applicable",
        "t": None if sep.all() else float(t[int(np.argmin(sep))]),
        "reason": None
        if sep.all()
        else f"the fast rate is below {separation:g} K3: the time scales do not separate "
        f"(best case, sigma' = 1: {best:.3g} 1/s against K3 = {K3:g} 1/s)",
    }
    return entry, rates


def quasi_steady_23(s: Samples) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """(report entry, tau_d (NaN where it does not exist), where it exists): the
    quasi-steady state of eq. (23), tau_d = tau_max artanh(sigma(tau_d) / tau_max), which
    exists only while both components of sigma(tau_d) lie inside the limits."""
    t, qs, tau_max = s.t, s.qs, s.tau_max
    exists = np.all(np.abs(qs) < tau_max, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tau_d = tau_max * np.arctanh(qs / tau_max)
    tau_d[~exists] = np.nan
    gone = intervals(t, ~exists)
    entry = {
        "exists_fraction": float(np.mean(exists)),
        "time_without": float(sum(b - a for a, b in gone)),
        "intervals_without": [list(span) for span in gone[:20]],
        "count_without": len(gone),
        "longest_without": float(max((b - a for a, b in gone), default=0.0)),
        "last_without_end": gone[-1][1] if gone else None,
        "max_demand_ratio_u": float(np.max(np.abs(qs[:, 0])) / tau_max[0]),
        "max_demand_ratio_r": float(np.max(np.abs(qs[:, 1])) / tau_max[1]),
        "status": "holds" if exists.all() else "not_applicable",
        "t": None if exists.all() else gone[0][0],
    }
    return entry, tau_d, exists


class Window(NamedTuple):
    """The final window [t0, t_end] of (31) and (35): where tau_d of eq. (23) exists and
    tau_c is not wound up, and ||tau_e|| = ||tau_c - tau_d|| at every sample."""

    start: int | None  # index of t0; None: no such window
    tau_e_norm: np.ndarray
    good: np.ndarray  # samples where tau_d exists and tau_c is not wound up


def final_window(
    s: Samples, tau_d: np.ndarray, exists: np.ndarray, windup_threshold: float
) -> Window:
    """The :class:`Window` of the bounds (31) and (35)."""
    tau_e = s.tau_c - tau_d
    ten = np.linalg.norm(tau_e, axis=1)
    good = exists & np.all(np.abs(s.tau_c) / s.tau_max <= windup_threshold, axis=1)
    return Window(_final_window(good), ten, good)


def tau_e_bound_31(
    s: Samples, tau_d: np.ndarray, b17: np.ndarray, win: Window, windup_threshold: float
) -> tuple[dict[str, Any], np.ndarray]:
    """(report entry, bound (31) on ||tau_e||, NaN outside the window): eq. (31) from t0 with
    lambda2 the contraction rate of (28) on the segment from tau_d to tau_c, c1, c2, c3 of
    (29) fitted to the run (:func:`_fit_c`) and v1 the sup of the bound (17) over the
    window."""
    t, params, tau_max = s.t, s.params, s.tau_max
    m11, m33 = params.masses
    ell, mu = params.l, params.mu
    n = t.size
    ten, good, window = win.tau_e_norm, win.good, win.start
    b31 = np.full(n, np.nan)
    te31: dict[str, Any] = {"chi2": 1.0}
    if window is None:
        te31.update(
            status="not_applicable",
            t=float(t[int(np.argmin(good))]) if not good.all() else None,
            reason="no final window where tau_d exists and tau_c is not wound up",
        )
        return te31, b31
    w = slice(window, n)
    tw = t[w]
    spw = np.minimum(sigma_prime(s.tau_c[w], tau_max), sigma_prime(tau_d[w], tau_max))
    gtg = np.array([1.0 / m11**2, ell**2 / m33**2])
    lam2 = float(np.min(np.min(gtg * spw, axis=1)))
    td_dot = np.gradient(tau_d[w], tw, axis=0) if tw.size > 1 else np.zeros((1, 2))
    p = np.linalg.norm(td_dot + s.gte1[w] / mu, axis=1)
    v1 = float(np.max(b17[w]))
    rate2 = lam2 / mu
    c1, c2, c3, final = _fit_c(p, ten[w], s.e1n[w], rate2, v1)
    eff = rate2 - c1
    coef = rate2 / eff
    b31[w] = coef * ten[window] * np.exp(-eff * (tw - tw[0])) + final
    te31.update(_check(tw, ten[w], b31[w]))
    te31.update(
        t0=float(t[window]),
        t0_why="start of the final interval where tau_d exists (23) and |tau_c| <= "
        f"{windup_threshold:g} tau_max",
        lambda2=lam2,
        lambda2_over_mu=rate2,
        c1=c1,
        c2=c2,
        c3=c3,
        v1=v1,
        ultimate=final,
        tau_e_t0=float(ten[window]),
        p_max=float(np.max(p)),
        p_how="p = tau_d' + g^T e1 / mu, tau_d' by central differences of the logged "
        "samples; (c1, c2, c3) >= 0 bound ||p|| at every sample of the window",
    )
    if window > 0:
        te31["not_applicable_before"] = float(t[window])
    if not good.all():  # from t = 0 the bound is not applicable
        first = float(t[int(np.argmin(good))])
        te31["from_start"] = {
            "status": "not_applicable",
            "t": first,
            "reason": "tau_d does not exist or tau_c is wound up",
        }
    return te31, b31


def s_bound_35(
    s: Samples, win: Window, b31: np.ndarray, te31: Mapping[str, Any], dt: float
) -> tuple[dict[str, Any], np.ndarray, np.ndarray, np.ndarray]:
    """(report entry, ||S||, bound (35) with the measured ||tau_e||, bound (35) with (31) in
    its place): ||S(t)|| <= ||S(t0)|| exp(-K3 (t - t0)) + (L / K3) sup ||tau_e|| (eq. (35),
    chi_3 = 1, S' of the corrected (33), L = max(1/m11, l/m33) of eq. (34)) on the window
    of (31); NaN outside it."""
    t, params, tau_max, tau_c, qs = s.t, s.params, s.tau_max, s.tau_c, s.qs
    m11, m33 = params.masses
    ell, K3 = params.l, params.K3
    n = t.size
    ten, window = win.tau_e_norm, win.start
    Sn = np.linalg.norm(s.S, axis=1)
    L = max(1.0 / m11, ell / m33)
    b35 = np.full(n, np.nan)
    b3531 = np.full(n, np.nan)
    s35: dict[str, Any] = {"chi3": 1.0, "L": L, "lambda3": K3, "K3_dt": K3 * dt}
    dsig = np.column_stack(
        [
            tau_max[0] * np.tanh(tau_c[:, 0] / tau_max[0]),
            tau_max[1] * np.tanh(tau_c[:, 1] / tau_max[1]),
        ]
    ) - np.where(np.isfinite(qs), qs, 0.0)
    gd = np.linalg.norm(dsig * np.array([1.0 / m11, ell / m33]), axis=1)
    if window is None:
        s35.update(status="not_applicable", t=te31.get("t"), reason=te31["reason"])
        return s35, Sn, b35, b3531
    w = slice(window, n)
    tw = t[w]
    run_sup = np.maximum.accumulate(ten[w])
    b35[w] = Sn[window] * np.exp(-K3 * (tw - tw[0])) + L * run_sup / K3
    b3531[w] = Sn[window] * np.exp(-K3 * (tw - tw[0])) + L * np.maximum.accumulate(b31[w]) / K3
    s35.update(_check(tw, Sn[w], b35[w]))
    s35["with_31"] = _check(tw, Sn[w], b3531[w])
    with np.errstate(invalid="ignore", divide="ignore"):
        lr = gd[w] / ten[w]
    s35.update(
        t0=float(t[window]),
        L_run=float(np.nanmax(lr)) if np.isfinite(lr).any() else None,
        L_how="L = max(1/m11, l/m33): sigma is 1-Lipschitz and g = R(psi) diag(1/m11, "
        "l/m33); L_run = the largest ||g (sigma(tau_c) - sigma(tau_d))|| / ||tau_e|| seen",
    )
    if K3 * dt >= 2.0:
        s35["note"] = (
            f"K3 dt = {K3 * dt:g} >= 2: sampled at the physics step, S' = -K3 S + w is "
            "not a contraction (|1 - K3 dt| > 1); the continuous-time bound is checked "
            "on the samples all the same"
        )
    return s35, Sn, b35, b3531


def _header(scenario, s: Samples, separation: float, windup_threshold: float) -> dict[str, Any]:
    """The report's first entries: what was analyzed, with which parameters and settings."""
    params, t, tau_max = s.params, s.t, s.tau_max
    m11, m33 = params.masses
    return {
        "scenario": scenario.name,
        "controller": scenario.controller_name,
        "samples": t.size,
        "t_first": float(t[0]),
        "t_last": float(t[-1]),
        "log_interval": float(np.median(np.diff(t))),
        "parameters": {
            "l": params.l, "K1": params.K1, "K2": params.K2, "K3": params.K3, "mu": params.mu,
            "tau_u_max": float(tau_max[0]), "tau_r_max": float(tau_max[1]),
            "m11": m11, "m33": m33, "timestep": scenario.timestep,
            "noise": bool(scenario.table["disturbance"]["noise"]),
        },
        "settings": {"separation": separation, "windup": windup_threshold},
    }  # fmt: skip


def analyze(
    scenario,
    series: Mapping[str, np.ndarray],
    *,
    separation: float = SEPARATION,
    windup_threshold: float = WINDUP,
    fine: FineDO | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The analysis of one CT run: (report, per-sample series).

    ``series`` holds the logged columns (:data:`NEEDED`); ``scenario`` the resolved scenario
    they came from. ``fine`` (:func:`resimulate_do`): the observer's error at every physics
    step, for (17); without it (17) is estimated and checked on the logged samples, whose
    secants can miss the fastest changes of Delta (with K1 = 50 the observer forgets in
    20 ms, less than the 50 ms logging interval). The report is what ``analysis.json``
    holds; the series are :data:`SIGNALS` plus ``t``. Each bound is its own function:
    :func:`do_bound_17`, :func:`fast_subsystem_22`, :func:`quasi_steady_23` with
    :func:`windup`, :func:`tau_e_bound_31` and :func:`s_bound_35`.
    """
    check_ct(scenario, f"scenario {scenario.name}")
    params: CTParams = scenario.controller_params()
    n = np.asarray(series["t"]).size
    if n < 3:
        raise InputError(f"analyze: {n} samples; at least 3 needed")
    s = samples(scenario, series, params)
    t, tau_c, tau_max = s.t, s.tau_c, s.tau_max
    report = _header(scenario, s, separation, windup_threshold)
    out: dict[str, np.ndarray] = {"t": t}

    report["do_bound_17"], b17 = do_bound_17(s, scenario, fine)
    out["e1_norm"], out["bound_17"] = s.e1n, b17

    report["fast_subsystem_22"], rates = fast_subsystem_22(s, separation)
    out["rate_u"], out["rate_r"] = rates[:, 0], rates[:, 1]
    out["tau_c_ratio_u"], out["tau_c_ratio_r"] = tau_c[:, 0] / tau_max[0], tau_c[:, 1] / tau_max[1]

    report["quasi_steady_23"], tau_d, exists = quasi_steady_23(s)
    report["windup"] = {
        "u": windup(t, tau_c[:, 0], tau_max[0], windup_threshold),
        "r": windup(t, tau_c[:, 1], tau_max[1], windup_threshold),
    }
    out["sigma_d_u"], out["sigma_d_r"] = s.qs[:, 0], s.qs[:, 1]
    out["tau_d_u"], out["tau_d_r"] = tau_d[:, 0], tau_d[:, 1]

    win = final_window(s, tau_d, exists, windup_threshold)
    report["tau_e_bound_31"], b31 = tau_e_bound_31(s, tau_d, b17, win, windup_threshold)
    out["tau_e_norm"], out["bound_31"] = win.tau_e_norm, b31

    s35, Sn, b35, b3531 = s_bound_35(s, win, b31, report["tau_e_bound_31"], scenario.timestep)
    report["S_bound_35"] = s35
    out["S_norm"], out["bound_35"], out["bound_35_31"] = Sn, b35, b3531

    report["summary"] = summary_lines(report)
    return report, out


def _final_window(good: np.ndarray) -> int | None:
    """Index where the last run of True samples reaching the end starts; None if the last
    sample is not good (or fewer than 3 samples in that run)."""
    if good.size == 0 or not good[-1]:
        return None
    bad = np.nonzero(~good)[0]
    start = 0 if bad.size == 0 else int(bad[-1]) + 1
    return start if good.size - start >= 3 else None


def _status(entry: Mapping[str, Any]) -> str:
    s = entry["status"]
    if s == "holds":
        return "holds"
    return f"{s.replace('_', ' ')} at t = {entry['t']:.2f} s" if entry.get("t") is not None else s


def summary_lines(r: Mapping[str, Any]) -> list[str]:
    """The headline numbers of a report, one line each."""
    do, fs, qs = r["do_bound_17"], r["fast_subsystem_22"], r["quasi_steady_23"]
    te, sb, wu = r["tau_e_bound_31"], r["S_bound_35"], r["windup"]
    lines = [
        f"(17) DO: {_status(do)}; Delta_bar = {do['Delta_bar']:.3g} m/s^3 (at "
        f"{do['Delta_bar_at']:.2f} s), ultimate bound {do['ultimate']:.3g} m/s^2, final "
        f"||e1|| {do['value_final']:.3g}, bound/||e1|| min {do['slack_min']:.3g} median "
        f"{do['slack_median']:.3g}",
        f"(22) fast rate: unsaturated {fs['rate_unsaturated']:.3g} 1/s, median "
        f"{fs['rate_median']:.3g}, min {fs['rate_min']:.3g} (t = {fs['rate_min_at']:.2f} s); "
        f"/K3 = {fs['ratio_to_K3_unsaturated']:.3g} at best, /K2 = "
        f"{fs['ratio_to_K2_unsaturated']:.3g} at best; separated (>= "
        f"{r['settings']['separation']:g} K3) {100 * fs['time_fraction_separated_from_K3']:.0f} "
        f"% of the time; mu would need to be <= {fs['mu_max_for_separation']:.3g}",
        f"(23) tau_d exists {100 * qs['exists_fraction']:.1f} % of the time; without it "
        f"{qs['time_without']:.2f} s in {qs['count_without']} intervals (longest "
        f"{qs['longest_without']:.2f} s, last ends {_num(qs['last_without_end'])} s); windup: "
        f"max |tau_cu|/tau_u,max {wu['u']['max_ratio']:.3g}, |tau_cr|/tau_r,max "
        f"{wu['r']['max_ratio']:.3g}, wound up {wu['u']['total_time']:.2f} s / "
        f"{wu['r']['total_time']:.2f} s",
    ]
    if "t0" in te:
        lines.append(
            f"(31) tau_e from t0 = {te['t0']:.2f} s: {_status(te)}; lambda2/mu = "
            f"{te['lambda2_over_mu']:.3g} 1/s, c1 {te['c1']:.3g}, c2 {te['c2']:.3g}, c3 "
            f"{te['c3']:.3g}; ultimate {te['ultimate']:.3g}, final ||tau_e|| "
            f"{te['value_final']:.3g} (bound/value final {te['slack_final']:.3g})"
        )
        lines.append(
            f"(35) S from t0: {_status(sb)} with the measured ||tau_e|| (bound/||S|| min "
            f"{sb['slack_min']:.3g}, median {sb['slack_median']:.3g}); with (31): "
            f"{_status(sb['with_31'])} (median {sb['with_31']['slack_median']:.3g}); L = "
            f"{sb['L']:.3g}, L_run = {_num(sb['L_run'])}"
        )
    else:
        lines.append(f"(31) {_status(te)}: {te['reason']}")
        lines.append(f"(35) {_status(sb)}")
    return lines


def _num(x, fmt="{:.3g}") -> str:
    return "n/a" if x is None else fmt.format(x)


def _clean(obj: Any) -> Any:
    """JSON-safe: NaN/inf to None, numpy scalars to floats."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# --------------------------------------------------------------------------------------------
# files


def analyze_scenario(
    scenario, *, fine: bool = True, **kwargs
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Simulate ``scenario`` (nothing written) and analyze it: (report, series).

    With ``fine`` (default) the one simulation logs every physics step: the observer's error
    goes to a :class:`FineDO` for (17), and every ``log_every``-th row (the samples the run
    would have logged) to the rest of the analysis. Without it, ``simulation.run(
    keep_columns=True)`` at the scenario's own logging interval."""
    from auv_mj.scenario import resolve
    from auv_mj.simulation import run

    check_ct(scenario, f"scenario {scenario.name}")
    if not fine:
        result = run(scenario, keep_columns=True)
        report, series = analyze(scenario, result.columns, **kwargs)
        report["status"] = result.status
        return report, series
    every = scenario.log_every
    sink = FineDO(K1=scenario.controller_params().K1, dt=scenario.timestep)
    rows: dict[str, list[np.ndarray]] = {}
    seen = [0]

    def collect(block: Mapping[str, np.ndarray]) -> None:
        sink(block)
        n = block["t"].size
        pick = (np.arange(seen[0], seen[0] + n) % every) == 0
        for name, values in block.items():
            rows.setdefault(name, []).append(values[pick])
        seen[0] += n

    fine_scenario = resolve(scenario.table, [("simulation.log_interval", scenario.timestep)])
    result = run(fine_scenario, sink=collect, keep_columns=False)
    columns = {name: np.concatenate(parts) for name, parts in rows.items()}
    report, series = analyze(scenario, columns, fine=sink, **kwargs)
    report["status"] = result.status
    return report, series


def write_outputs(
    folder: Path,
    report: Mapping[str, Any],
    series: Mapping[str, np.ndarray],
    *,
    figures: bool = True,
    record: bool = False,
    own=None,
) -> list[Path]:
    """``analysis.json``, the figures in ``analysis/`` and (``record``) ``analysis.rrd`` into
    ``folder``, each written under a temporary name and renamed; returns the paths written.
    ``own`` (:class:`auv_mj.outdir.Owned`) records them in the folder's manifest."""
    from auv_mj.runner import publish_dir
    from auv_mj.textio import fresh_dir, partial_path, reserve

    folder = Path(folder)
    written: list[Path] = []
    note = own.add if own is not None else (lambda *p: None)
    if own is not None:
        own.plan(folder / "analysis.json", *(folder / "analysis" / f for f in FIGURES))
        if record:
            own.plan(folder / "analysis.rrd")
    if figures:
        from auv_mj.errors import warnings_as_lines
        from auv_mj.viz.theory_figures import analysis_figures

        tmp = fresh_dir(folder / "analysis.partial")
        with warnings_as_lines():
            analysis_figures(series, report, tmp)
        paths = publish_dir(tmp, folder / "analysis")
        note(*paths)
        written += paths
    if record:
        import os

        from auv_mj.viz.theory_figures import analysis_recording

        rrd = folder / "analysis.rrd"
        partial = partial_path(rrd)
        analysis_recording(reserve(partial), series, report)
        os.replace(partial, rrd)
        note(rrd)
        written.append(rrd)
    path = folder / "analysis.json"
    write_atomic(path, json.dumps(_clean(dict(report)), indent=1) + "\n")
    note(path)
    written.append(path)
    return written


def analyze_folder(
    folder: Path,
    *,
    figures: bool = True,
    record: bool = False,
    resimulate: bool = True,
    own=None,
    stop=None,
    **kwargs,
) -> dict[str, Any]:
    """Analyze the run in ``folder`` and write its outputs there (:func:`write_outputs`);
    returns the report, whose ``analysis`` is ``complete``, or ``interrupted`` when
    ``stop()`` turned true (a signal) before it was: then ``analysis.json`` says only that.
    ``resimulate``: estimate and check (17) at every physics step by
    simulating the run's ``scenario.toml`` again (:func:`resimulate_do`; as long as the run
    itself), not only on the logged samples."""
    scenario, columns, values = load_run(folder)
    stop = stop or (lambda: False)
    try:
        # the resimulation and the bounds: a signal ends them at once; numpy's warnings (a
        # run's CSV with NaN) as one line each
        with interruptible(), warnings_as_lines():
            fine = resimulate_do(scenario, columns, stop) if resimulate else None
            if stop():
                raise KeyboardInterrupt
            report, series = analyze(scenario, columns, fine=fine, **kwargs)
    except KeyboardInterrupt:
        if not stop():
            raise
        report, series = {
            "scenario": scenario.name,
            "controller": scenario.controller_name,
            "summary": ["interrupted before the analysis was complete: nothing was checked"],
        }, {}
        figures = record = False
    report["analysis"] = "interrupted" if not series else "complete"
    report["status"] = values.get("status")
    report["run_folder"] = str(folder)
    write_outputs(folder, report, series, figures=figures, record=record, own=own)
    return report
