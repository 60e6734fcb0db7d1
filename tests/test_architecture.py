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
        from gutopt.pursuit import decide_pursuit, PursuitState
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


BLOCKED = ("casadi", "osqp", "highspy", "qpsolvers", "daqp", "control")


def test_control_layer_runs_without_casadi_or_osqp():
    # What a researcher's own rps script on the hardware can use: controllers, estimator,
    # proportional tracker. MPCTracker is lazy and says why it is missing.
    out = run(
        f"""
        import sys
        for m in {BLOCKED!r}:
            sys.modules[m] = None
        import numpy as np
        from gutopt.control import (CBPursuit, GUTPursuit, PPPursuit, ProportionalTracker,
                                    VelocityEstimator)
        from gutopt.pursuit import PursuitState
        p = np.array([[-1.4, 0.0, 1.4], [-0.8, 0.8, -0.8], [0.0, 0.0, 0.0]])
        est = VelocityEstimator(0.25, 0.033)
        for k in range(5):
            est.update(np.array([-0.5 + 0.004 * k, 0.121]))
        s = PursuitState(p, np.array([-0.48, 0.121, 0.0]), est.velocity,
                         pursuer_speed=0.126, evader_speed=0.12)
        tracker = ProportionalTracker()
        for ctrl in (GUTPursuit(), CBPursuit(), PPPursuit()):
            refs = ctrl.command(s).references
            dxu = tracker.track(p, refs, np.full(3, 0.126))
            assert refs.shape == (2, 3) and dxu.shape == (2, 3) and np.isfinite(dxu).all()
            assert np.abs(dxu[0]).max() <= 0.126 + 1e-12
        loaded = sorted(m for m in {BLOCKED!r} if sys.modules.get(m) is not None)
        try:
            from gutopt.control import MPCTracker
        except ImportError:
            print(loaded, "mpc lazy")
        """
    )
    assert out == "[] mpc lazy"


def test_numpy_unicycle_maps_equal_the_safety_ones_bit_for_bit():
    import numpy as np

    import safety
    from gutopt import unicycle

    rng = np.random.default_rng(0)
    poses = np.vstack([rng.uniform(-1, 1, (2, 9)), rng.uniform(-4, 4, 9)])
    dxi = rng.normal(size=(2, 9))
    assert np.array_equal(unicycle.si_to_uni(dxi, poses, 0.05), safety.si_to_uni(dxi, poses, 0.05))
    assert np.array_equal(
        unicycle.projection_points(poses, 0.03), safety.projection_points(poses, 0.03)
    )
