"""Scenario presets: named sets of episode settings (``--scenario``).

``paper``
    The paper's setting as this project reads it (every default of
    :class:`~gutopt.episode.EpisodeConfig`): the switching evader at 0.12 m/s, capture when
    every pursuer is within 0.3 m.
``authors``
    The authors' scripts (their repository's ``pursuit_game/``): the evader drives at
    0.1 m/s toward a waypoint drawn uniformly in [-1.4, 1.4]^2 every 20 control steps,
    ignoring the pursuers (``evader="authors-waypoint"``), and the episode ends when the mean
    pursuer-to-evader distance is at most 0.33 m (``capture_rule="mean"``), the test of
    their 3v1 / 5v1 baseline scripts and their 5v1 GUT script. Unlike the scripts, every
    method runs at the same speed ratio (the scripts set GUT at 1.5 against the baselines at
    1.05) and with its top speed inside the MPC and the barrier certificate.

Options given explicitly on the command line win over a preset's values.
"""

from __future__ import annotations

from collections.abc import Mapping

from gutopt._validation import check_choice

__all__ = ["SCENARIOS", "scenario_overrides"]

#: Preset name -> ``EpisodeConfig`` field values (see the module notes).
SCENARIOS: Mapping[str, tuple[tuple[str, object], ...]] = {
    "paper": (),
    "authors": (
        ("evader", "authors-waypoint"),
        ("evader_speed", 0.1),
        ("capture_rule", "mean"),
        ("capture_distance", 0.33),
    ),
}


def scenario_overrides(name: str, **explicit: object) -> tuple[tuple[str, object], ...]:
    """Return a preset's field values, updated by the explicitly given (non-``None``) ones.

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.
    **explicit
        ``EpisodeConfig`` field values; ``None`` means "not given".

    Returns
    -------
    tuple of (str, object)
        For :attr:`experiments.SweepConfig.overrides`.

    Raises
    ------
    ValueError
        If ``name`` is not a preset.
    """
    check_choice(name, "scenario", tuple(sorted(SCENARIOS)))
    values = dict(SCENARIOS[name])
    values.update({k: v for k, v in explicit.items() if v is not None})
    return tuple(values.items())
