"""Train PPO (stable-baselines3) on ``auv_mj/Tracking-v0`` and compare it with CT and SMC on
the paper's Case 1. Needs the optional extra ``[rl]``: ``pip install -e ".[rl]"``.

    python examples/train_ppo.py [--timesteps 2500000] [--envs 8] [--threads 1] [--seed 0]

What it does, headless, within a 2-core budget. The envs run in one process through SB3's
``DummyVecEnv``, which beats subprocesses here: one env step costs tens of microseconds, a
pipe round trip hundreds. torch runs on one thread (``--threads``): with numba's compiled
hydrodynamics loaded in the same process, torch's second intra-op thread made every small
layer ~1000x slower here (1-2 ms for a tanh of 8 x 64), so in effect one core trains and the
other is left to the machine.

1. Trains ``PPO("MlpPolicy")`` for ``--timesteps`` env steps on Case 1's trajectory and
   disturbances (eq. (40), the noise seeded from each env's ``np_random``), with a control
   period of 0.1 s (``action_repeat=20`` of the 5 ms physics step), training episodes of
   ``--train-t-end`` s starting around Case 1's initial pose (``random_start``), and the
   reward's error scale at 5 m (``RewardWeights(error_scale=5.0)``; at the default 1 m the
   reward is flat 22 m from the path, where Case 1 starts). Observations are normalised by
   SB3's ``VecNormalize`` (its statistics frozen for the evaluation).
2. Evaluates the learnt policy (deterministic) over the whole of Case 1 (628 s, the
   scenario's noise seed 1) and, through the same env (the same plant, disturbances and
   actuator limits), the registered CT and SMC controllers as policies
   (:class:`auv_mj.envs.ControllerPolicy`) at their own 5 ms period; prints their tracking
   metrics side by side. The env clips every action to the actuator limits, so SMC (Case
   2's gains, unsaturated in the paper) runs saturated here.

Nothing is saved (SB3's model files are pickles; this repository reads none).

What it reached, measured on this project's 2-core machine (shared; torch 2.13 CPU, SB3
2.9.2) with the defaults, ``python examples/train_ppo.py`` (11 min wall in all):
2 506 752 env steps (70 h of simulated time) in 10.2 min, 4 100 steps/s, then over the whole
of Case 1

====================================  ===========  ==========  ==========
metric                                PPO (0.1 s)  CT (5 ms)   SMC (5 ms)
====================================  ===========  ==========  ==========
eta_e1 mean, last 100 s (m)           0.108        0.351       0.012
eta_e1 max, last 100 s (m)            0.228        0.360       0.033
eta_e2 mean, last 100 s (m) (point    0.266        0.0036      0.350
0.35 m ahead, which CT tracks)
mean abs(psi_e), last 100 s (rad)     0.114        0.111       0.115
total variation tau_u, tau_r (1/s)    10.3, 13.1   20.5, 29.3  255, 193
====================================  ===========  ==========  ==========

All three run the whole case without losing the path, and each reaches both input limits
(30 N, 30 N m) at some point. ``examples/README.md`` discusses it. Two runs with the same seed on
this machine gave the same numbers (torch on one thread).
"""

from __future__ import annotations

import argparse
import time

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
except ModuleNotFoundError as exc:  # pragma: no cover - the optional extra is missing
    raise SystemExit(f"{exc}: install the optional extra: pip install -e '.[rl]'") from None

import gymnasium as gym

import auv_mj.envs as envs
from auv_mj.envs import ControllerPolicy, RewardWeights, TrackingEnv

PERIOD_STEPS = 20  # physics steps of 5 ms per control period: 0.1 s
TRAIN_START = {"position": 3.0, "heading": 0.5, "surge": 0.2}  # around Case 1's start
REWARD = RewardWeights(error_scale=5.0, heading=0.0, effort=0.05)
REPORTED = (
    ("eta_e1 mean, last 100 s [m]", lambda m: m["eta_e1"]["mean"]),
    ("eta_e1 max, last 100 s [m]", lambda m: m["eta_e1"]["max"]),
    ("eta_e1 < 0.1 m from [s]", lambda m: m["eta_e1_settling_time"]),
    ("eta_e2 mean, last 100 s [m] (*)", lambda m: m["eta_e2"]["mean"]),
    ("eta_e2 < 0.1 m from [s] (*)", lambda m: m["eta_e2_settling_time"]),
    ("|psi_e| mean, last 100 s [rad]", lambda m: m["abs_psi_e"]["mean"]),
    ("max |tau_u| [N]", lambda m: m["max_abs_tau_u"]),
    ("max |tau_r| [N m]", lambda m: m["max_abs_tau_r"]),
    ("TV(tau_u) per s [N/s]", lambda m: m["total_variation_per_s_u"]),
    ("TV(tau_r) per s [N m/s]", lambda m: m["total_variation_per_s_r"]),
    ("status", lambda m: m["status"]),
)


def train_env(t_end: float) -> gym.Env:
    return gym.make(
        envs.TRACKING_ID,
        scenario="case1",
        t_end=t_end,
        action_repeat=PERIOD_STEPS,
        random_start=TRAIN_START,
        reward=REWARD,
    )


def evaluate(env: TrackingEnv, act) -> dict:
    """Case 1's metrics of one whole episode of ``env`` driven by ``act(obs, info)``."""
    obs, info = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs, info))
        if terminated or truncated:
            return info["metrics"]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=2_500_000, help="env steps to train")
    ap.add_argument("--envs", type=int, default=8, help="envs stepped together")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--train-t-end", type=float, default=150.0, help="training episode, s")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)

    venv = make_vec_env(
        lambda: train_env(args.train_t_end), n_envs=args.envs, seed=args.seed,
        vec_env_cls=DummyVecEnv,
    )  # fmt: skip
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=0.99)
    model = PPO(
        "MlpPolicy", venv, n_steps=1024, batch_size=512, n_epochs=5, gamma=0.99,
        gae_lambda=0.95, learning_rate=3e-4, ent_coef=0.0, seed=args.seed, verbose=0,
        policy_kwargs={"net_arch": [64, 64]},
    )  # fmt: skip
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    wall = time.perf_counter() - t0
    print(
        f"trained {model.num_timesteps} env steps ({model.num_timesteps * 0.1 / 3600:.1f} h "
        f"simulated at 0.1 s a step) in {wall / 60:.1f} min: "
        f"{model.num_timesteps / wall:,.0f} steps/s, {args.envs} envs, "
        f"{args.threads} torch threads"
    )
    venv.training = False
    venv.norm_reward = False

    def ppo(obs, info):
        del info
        action, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        return action

    rows = {}
    case1 = {"scenario": "case1", "noise_seed": "scenario", "metrics": True}
    learnt = TrackingEnv(**case1, action_repeat=PERIOD_STEPS)
    rows["PPO (0.1 s)"] = evaluate(learnt, ppo)
    for kind in ("ct", "smc"):
        env = TrackingEnv(**case1)
        policy = ControllerPolicy(env, kind)

        def act(obs, info, policy=policy):
            return policy(obs, info)

        policy.reset()
        rows[f"{kind.upper()} (5 ms)"] = evaluate(env, act)

    names = list(rows)
    print("\nCase 1, whole (628 s), noise seed 1, actions clipped to +-30 N, +-30 N m")
    print(f"| {'metric':<32} | " + " | ".join(f"{n:>12}" for n in names) + " |")
    print(f"| {'-' * 32} | " + " | ".join("-" * 12 for _ in names) + " |")
    for label, get in REPORTED:
        cells = []
        for n in names:
            value = get(rows[n])
            cells.append(f"{value:>12.4g}" if isinstance(value, float) else f"{value!s:>12}")
        print(f"| {label:<32} | " + " | ".join(cells) + " |")
    print(
        "(*) eta_e2: the error of the point l = 0.35 m ahead of the hull (eq. (6)), which CT "
        "steers onto the path; eta_e1 of CT settles near l"
    )


if __name__ == "__main__":
    main()
