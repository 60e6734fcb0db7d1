"""The layering rules of the design, checked in fresh interpreters."""

import subprocess
import sys
import textwrap

import pytest


def run(code: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


@pytest.mark.parametrize("package", ["mpc", "safety"])
def test_stand_alone_packages_import_nothing_of_gutopt_or_experiments(package):
    loaded = run(
        f"""
        import sys, {package}
        print(sorted({{m.split('.')[0] for m in sys.modules}} & {{'gutopt', 'experiments'}}))
        """
    )
    assert loaded == "[]"


def test_decision_layer_and_arena_run_on_the_hardware_allow_list():
    # The Robotarium's hardware Python has numpy and scipy but no casadi, osqp or highspy.
    out = run(
        """
        import sys
        for m in ("casadi", "osqp", "highspy", "qpsolvers", "control"):
            sys.modules[m] = None
        import numpy as np
        import gutopt
        from gutopt.arena import Arena
        from gutopt.pursuit import PursuitState, decide_pursuit
        p = np.array([[-1.4, 0.0, 1.4], [-0.8, 0.8, -0.8], [0.0, 0.0, 0.0]])
        s = PursuitState(p, np.array([-0.5, 0.121, 0.0]), np.array([0.1, 0.05]),
                         pursuer_speed=0.126, evader_speed=0.12)
        d = decide_pursuit(s)
        a = Arena(3, initial_conditions=p, skip_initialization=True)
        a.get_poses(); a.set_velocities([0, 1, 2], np.full((2, 3), 0.05)); a.step()
        try:
            gutopt.run_episode
        except ImportError:
            print(d.team_path[0] in ("circle", "semicircle"), "lazy")
        """
    )
    assert out == "True lazy"


def test_nothing_imports_experiments():
    out = run(
        """
        import sys, gutopt, gutopt.episode, mpc, safety
        print('experiments' in sys.modules)
        """
    )
    assert out == "False"
