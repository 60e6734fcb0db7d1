"""A recorded closed loop of the batched MPC, to check that faster code gives the same numbers.

``recording.npz`` beside this file was written by ``python -m tests.mpc._mpc_recording``
with the package as committed in db32bfe (before the zero-copy solver calls), so the test
compares the current code against that version.  Three robots with string ids, each kind
of reference (moving point, plain point, trajectory), per-robot speed limits, a turn-rate
limit for a while and one robot's warm start dropped half way; the states are the model
rolled out under each step's first inputs and are replayed as recorded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mpc import MPCSettings, Reference, UnicycleMPC

PATH = Path(__file__).with_name("recording.npz")
IDS = ["a", "b", "c"]
STEPS = 60
SPEEDS = np.array([0.096, 0.18, 0.2])
SETTINGS = {  # name -> MPCSettings keywords (the defaults, and a tight solve)
    "default": {"horizon": 8},
    "tight": {"horizon": 8, "tolerance": 1e-10, "max_iter": 60},
}
STATUS_CODES = ["optimal", "iteration_limit", "fallback_shifted", "fallback_brake"]


def references(step: int, horizon: int, dt: float) -> list:
    """The three references at one control step."""
    t = step * dt
    circle = [
        [0.4 * np.cos(0.3 * (t + k * dt)), 0.4 * np.sin(0.3 * (t + k * dt))]
        for k in range(horizon + 1)
    ]
    return [
        Reference.moving([0.5 + 0.05 * t, -0.2], [0.05, 0.0]),
        [-0.6, 0.3 if step < 30 else -0.3],
        Reference.trajectory(np.array(circle).T),
    ]


def run(mpc: UnicycleMPC, states: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Run (or, given recorded ``states``, replay) the loop; return every output."""
    n, dt = mpc.settings.horizon, mpc.settings.dt
    x = np.array([[0.0, -0.5, 0.8], [0.0, 0.4, -0.2], [0.3, -2.0, 1.5]])
    mpc.reset()
    out: dict[str, list] = {
        key: [] for key in ("states", "inputs", "predicted", "cost", "stationarity", "status")
    }
    for step in range(STEPS):
        if states is not None:
            x = states[step]
        if step == 30:
            mpc.reset("b")
        plans = mpc.solve_many(
            x,
            references(step, n, dt),
            ids=IDS,
            max_speed=SPEEDS,
            max_angular_speed=2.5 if step < 20 else None,
        )
        out["states"].append(x.copy())
        out["inputs"].append(np.stack([p.inputs for p in plans]))
        out["predicted"].append(np.stack([p.predicted_states for p in plans]))
        out["cost"].append([p.cost for p in plans])
        out["stationarity"].append([p.stationarity for p in plans])
        out["status"].append([STATUS_CODES.index(p.status.value) for p in plans])
        u0 = np.stack([p.u0 for p in plans], axis=1)
        x = mpc.model.rollout(x, u0[:, None, :])[:, 1, :]
    return {key: np.array(value) for key, value in out.items()}


def main() -> None:
    """Write ``recording.npz`` with the code on the path."""
    arrays = {}
    for name, keywords in SETTINGS.items():
        for key, value in run(UnicycleMPC(MPCSettings(**keywords))).items():
            arrays[f"{name}_{key}"] = value
    np.savez_compressed(PATH, **arrays)


if __name__ == "__main__":
    main()
