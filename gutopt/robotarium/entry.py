"""The exported ``main.py``: one pursuit experiment on the Robotarium, result as JSON.

``gutopt-robotarium export`` writes this module (imports rewritten for the flat folder) as
``main.py`` and appends the experiment's settings and the call ``main(SETTINGS)``.  It picks
rps's barrier certificate by the API it finds: V2.0.0's
``create_uni_barrier_certificate_with_boundary(safety_radius=0.15)`` (projection points
``0.15 + 2 * 0.03`` m apart, so robot centres stay >= 0.15 m apart as the submission guide
recommends) or, on the older rps, ``create_unicycle_barrier_certificate_with_boundary(
safety_radius=0.2)`` (points ``0.2 + 0.05`` m apart: centres >= 0.15 m).  The figure and the
real-time pacing are on, as in the guide's examples, unless the environment variable
``GUTOPT_ROBOTARIUM_HEADLESS=1`` is set (``gutopt-robotarium run`` sets it).  The last line
printed is one JSON object (:class:`~gutopt.robotarium.runner.HardwareResult`).
"""

from __future__ import annotations

import json
import os
from typing import Any

from gutopt.episode.config import EpisodeConfig
from gutopt.robotarium.runner import run_experiment

__all__ = ["HEADLESS_VARIABLE", "main"]

#: Environment variable that turns the figure and the real-time pacing off (local runs).
HEADLESS_VARIABLE = "GUTOPT_ROBOTARIUM_HEADLESS"


def main(settings: dict[str, Any]) -> dict[str, Any]:
    """Run the experiment described by ``settings`` on the rps found on ``sys.path``.

    Parameters
    ----------
    settings : dict
        Keyword arguments of :class:`~gutopt.episode.EpisodeConfig`.

    Returns
    -------
    dict
        The result, also printed as the last line of standard output (JSON).
    """
    import rps.robotarium as robotarium
    from rps.utilities import barrier_certificates

    config = EpisodeConfig(**settings)
    headless = os.environ.get(HEADLESS_VARIABLE) == "1"
    if hasattr(barrier_certificates, "create_uni_barrier_certificate_with_boundary"):
        api = "V2.0.0"
        barrier = barrier_certificates.create_uni_barrier_certificate_with_boundary(
            safety_radius=0.15
        )
    else:
        api = "v1"
        barrier = barrier_certificates.create_unicycle_barrier_certificate_with_boundary(
            safety_radius=0.2
        )
    result = run_experiment(
        config,
        robotarium.Robotarium,
        barrier,
        show_figure=not headless,
        sim_in_real_time=not headless,
        rps_api=f"{api} ({os.path.dirname(robotarium.__file__)})",
    ).as_dict()
    print(json.dumps(result), flush=True)
    return result
