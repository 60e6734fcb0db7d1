"""Every drop-in against the rps function of the same name (V2.0.0 and v1), on the QP rps builds.

Each rps function is run as it is; its QP is captured where rps hands it to its solver
(``_solve_qp`` in V2, cvxopt's ``qp`` or quadprog's ``solve_qp`` in v1), solved exactly by
daqp (clarabel at 1e-10 if daqp fails), and the drop-in's answer must be within 1e-6
(point velocity, m/s) of that optimum.  Configurations: random, crowded (pairs binding) and
near the walls.  The documented differences (docs/safety.md) are applied to the reference
where they change the QP: V2's asymmetric first octagon face and its moving obstacles.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import zlib

import numpy as np
import pytest

from safety import robotarium as ours
from safety import uni_to_si
from safety.report import Fallback
from tests._rps import cvx, load_rps, tight_qp, v1_root, v2_copy

V2_NAMES = (
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
)
V1_NAMES = (
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate2",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate2",
    "create_unicycle_differential_drive_barrier_certificate",
    "create_unicycle_differential_drive_barrier_certificate_with_boundary",
)
TOL = 1e-6
pytestmark = pytest.mark.filterwarnings(
    "ignore::PendingDeprecationWarning", "ignore:Clarabel.rs terminated:UserWarning"
)
KINDS = ("random", "crowded", "wall")


@pytest.fixture(scope="module")
def v2(tmp_path_factory):
    root = v2_copy(tmp_path_factory.mktemp("rps"))
    return load_rps(root, "utilities.barrier_certificates")["utilities.barrier_certificates"]


@pytest.fixture(scope="module")
def v1():
    mods = load_rps(v1_root(), "utilities.barrier_certificates", "utilities.barrier_certificates2")
    return mods["utilities.barrier_certificates"], mods["utilities.barrier_certificates2"]


class Capture:
    """Records the QP rps hands to its solver and lets the real solver answer."""

    def __init__(self, module, name, convert):
        self.module, self.name, self.convert = module, name, convert
        self.real = getattr(module, name)
        self.problems, self.results = [], []

    def __enter__(self):
        def spy(*args, **kwargs):
            self.problems.append(self.convert(*args))
            self.results.append(self.real(*args, **kwargs))
            return self.results[-1]

        setattr(self.module, self.name, spy)
        return self

    def __exit__(self, *exc):
        setattr(self.module, self.name, self.real)


def _v2_problem(n, vhat, A, b):  # min ||v - vhat||^2 s.t. A v <= b
    return 2.0 * np.eye(2 * n), -2.0 * vhat.reshape(-1, order="F"), np.array(A), np.array(b)


def _cvxopt_problem(P, q, G, h):
    import cvxopt

    return cvx(cvxopt.matrix(P)), cvx(q).ravel(), cvx(cvxopt.matrix(G)), cvx(h).ravel()


def _quadprog_problem(G, a, C, b, *rest):  # min 1/2 x'Gx - a'x s.t. C'x >= b
    return np.array(G), -np.asarray(a).ravel(), -np.asarray(C).T, -np.asarray(b).ravel()


def _seed(*parts):
    """Stable per-case seed (``hash`` of strings changes between interpreters)."""
    return zlib.crc32("/".join(parts).encode())


def points(rng, n, kind, spacing=0.3, box=(-1.6, 1.6, -1.0, 1.0), margin=0.12):
    """Positions ``spacing`` apart: spread, packed in a small square, or along the walls."""
    lo = np.array([box[0], box[2]]) + margin
    hi = np.array([box[1], box[3]]) - margin
    out = []
    for _ in range(100000):
        if len(out) == n:
            break
        if kind == "crowded":
            half = 0.55 * spacing * np.sqrt(n) + 0.05
            p = rng.uniform(-half, half, 2) + np.array([0.2, -0.1])
        elif kind == "wall":
            p = rng.uniform(lo, hi)
            side = rng.integers(4)
            p[side // 2] = (lo if side % 2 == 0 else hi)[side // 2] + rng.uniform(-0.02, 0.02)
        else:
            p = rng.uniform(lo, hi)
        if all(np.hypot(*(p - q)) >= spacing for q in out):
            out.append(p)
    assert len(out) == n
    return np.array(out).T


def nominal_si(rng, pts, kind, speed=0.25):
    """Velocities into each other (crowded), into the walls (wall) or at random."""
    n = pts.shape[1]
    if kind == "wall":
        toward = np.sign(pts) * (np.abs(pts) / np.array([[1.6], [1.0]]) > 0.8)
        v = toward + 0.3 * rng.normal(size=(2, n))
    elif kind == "crowded":
        v = pts.mean(axis=1, keepdims=True) - pts + 0.2 * rng.normal(size=(2, n))
    else:
        v = rng.normal(size=(2, n))
    return speed * v / np.maximum(np.linalg.norm(v, axis=0), 1e-9) * rng.uniform(0.5, 1.2, n)


def unicycle_case(rng, n, kind, spacing, d):
    centres = points(rng, n, kind, spacing)
    theta = rng.uniform(-np.pi, np.pi, n)
    poses = np.vstack([centres, theta])
    want = nominal_si(rng, centres, kind)
    heading = np.vstack([np.cos(theta), np.sin(theta)])
    v = np.sum(want * heading, axis=0)
    w = (heading[0] * want[1] - heading[1] * want[0]) / 0.15
    return poses, np.vstack([v, np.clip(w, -3.0, 3.0)])


def symmetric_octagon(A, b, limit):
    """V2's create_si_barrier_certificate puts face vx <= m at m; the others at m cos(pi/8)."""
    b = b.copy()
    face = (np.count_nonzero(A, axis=1) == 1) & np.isclose(b, limit)
    b[face] = limit * np.cos(np.pi / 8)
    return b


def robots_only(P, q, G, h, n):
    """The QP with the columns after robot n fixed at 0 (static obstacles, rows on them only
    dropped): V2 lets its obstacle points move; they must not."""
    keep = slice(0, 2 * n)
    rows = np.abs(G[:, keep]).sum(axis=1) > 0
    return P[keep, keep], q[keep], G[rows][:, keep], h[rows]


def si_reference(problem):
    x = tight_qp(*problem)
    assert x is not None
    return x.reshape(-1, 2).T


def test_signatures_are_rps_signatures(v2, v1):
    def sig(f):
        return [
            (p.name, p.default.tolist() if isinstance(p.default, np.ndarray) else p.default)
            for p in inspect.signature(f).parameters.values()
        ]

    for name in V2_NAMES:
        assert sig(getattr(ours, name)) == sig(getattr(v2, name)), name
    for name in V1_NAMES:
        assert sig(getattr(ours, name)) == sig(getattr(v1[0], name)), name
    assert sig(ours.create_robust_barriers) == sig(v1[1].create_robust_barriers)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", V2_NAMES[:2])
def test_v2_single_integrator(v2, name, kind):
    rng = np.random.default_rng(_seed(name, kind))
    f, ref_f = getattr(ours, name)(), getattr(v2, name)()
    for n in (2, 5, 12):
        pts = points(rng, n, kind, spacing=0.16)
        dxi = nominal_si(rng, pts, kind)
        with Capture(v2, "_solve_qp", _v2_problem) as cap:
            ref_f(dxi.copy(), pts)
        P, q, G, h = cap.problems[0]
        if name == "create_si_barrier_certificate":
            h = symmetric_octagon(G, h, 0.2)
        ref = si_reference((P, q, G, h))
        assert np.abs(f(dxi, pts) - ref).max() <= TOL


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", V2_NAMES[2:])
def test_v2_unicycle(v2, name, kind):
    rng = np.random.default_rng(_seed(name, kind))
    f, ref_f = getattr(ours, name)(), getattr(v2, name)()
    d = 0.05 if name == "create_uni_barrier_certificate" else 0.03
    for n in (2, 5, 12):
        poses, dxu = unicycle_case(rng, n, kind, 0.2, d)
        with Capture(v2, "_solve_qp", _v2_problem) as cap:
            ref_f(dxu.copy(), poses)
        P, q, G, h = cap.problems[0]
        if name == "create_uni_barrier_certificate":
            h = symmetric_octagon(G, h, 0.2)
        ref = si_reference((P, q, G, h))
        assert np.abs(uni_to_si(f(dxu, poses), poses, d) - ref).max() <= TOL


@pytest.mark.parametrize("kind", KINDS)
def test_v2_unicycle_with_static_obstacles(v2, kind):
    rng = np.random.default_rng(7)
    f, ref_f = (
        ours.create_uni_barrier_certificate_with_boundary(),
        (v2.create_uni_barrier_certificate_with_boundary()),
    )
    for n in (2, 4, 8):  # rps returns a lone robot's command before looking at obstacles
        poses, dxu = unicycle_case(rng, n + 3, kind, 0.22, 0.03)
        obstacles = poses[:2, n:] + 0.03 * np.vstack([np.cos(poses[2, n:]), np.sin(poses[2, n:])])
        poses, dxu = poses[:, :n], dxu[:, :n]
        with Capture(v2, "_solve_qp", _v2_problem) as cap:
            ref_f(dxu.copy(), poses, obstacles)
        ref = si_reference(robots_only(*cap.problems[0], n))
        out = f(dxu, poses, obstacles)
        assert np.abs(uni_to_si(out, poses, 0.03) - ref).max() <= TOL


def _v1_si_case(v1, name, kind, **kwargs):
    rng = np.random.default_rng(_seed(name, kind))
    bc = v1[0]
    f, ref_f = getattr(ours, name)(**kwargs), getattr(bc, name)(**kwargs)
    for n in (2, 5, 12):
        pts = points(rng, n, kind, spacing=0.17 if name.endswith("2") else 0.19)
        if name.endswith("2") and n > 2:  # two robots inside the safety radius
            pts[:, 1] = pts[:, 0] + [0.12, 0.05]
        dxi = nominal_si(rng, pts, kind, speed=0.3)
        before = dxi.copy()
        with Capture(bc, "qp", _cvxopt_problem) as cap:
            ref_f(dxi.copy(), pts)
        ref = si_reference(cap.problems[0])
        out = f(dxi, pts)
        assert np.array_equal(dxi, before)  # v1 rescales its input in place; we do not
        assert np.abs(out - ref).max() <= TOL


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", V1_NAMES[:3])
def test_v1_single_integrator(v1, name, kind):
    _v1_si_case(v1, name, kind)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", V1_NAMES[3:6])
def test_v1_unicycle(v1, name, kind):
    rng = np.random.default_rng(_seed(name, kind))
    bc = v1[0]
    f, ref_f = getattr(ours, name)(), getattr(bc, name)()
    d = 0.05
    for n in (2, 5, 12):
        poses, dxu = unicycle_case(rng, n, kind, 0.2, d)
        with Capture(bc, "qp", _cvxopt_problem) as cap:
            ref_f(dxu.copy(), poses)
        ref = si_reference(cap.problems[0])
        c, s = np.cos(poses[2]), np.sin(poses[2])
        ref_uni = np.vstack([c * ref[0] + s * ref[1], (-s * ref[0] + c * ref[1]) / d])
        ref_uni[1] = np.clip(ref_uni[1], -np.pi, np.pi)  # v1's si_to_uni map
        out = f(dxu, poses)
        assert np.abs(out[0] - ref_uni[0]).max() <= TOL
        assert np.abs(out[1] - ref_uni[1]).max() <= TOL / d


def _wheels_to_uni(u, r=0.016, base=0.105):
    u = u.reshape(-1, 2).T
    return np.vstack([r / 2 * (u[0] + u[1]), r / base * (u[1] - u[0])])


def _robust_case(f, run_rps, kind, seed, d=0.05, spacing=0.3, obstacles=False):
    """Compare on feasible QPs; return how many were infeasible (checked separately)."""
    rng = np.random.default_rng(seed)
    infeasible = 0
    for n in (2, 5, 10):
        poses, dxu = unicycle_case(rng, n, kind, spacing, d)
        obs = None
        if obstacles:
            obs = points(rng, 3, "random", spacing=0.5) + np.array([[0.0], [0.05]])
        problems = run_rps(dxu.copy(), poses, obs)
        u = tight_qp(*problems[0])
        out = f(dxu, poses) if obs is None else f(dxu, poses, obs)
        if u is None:
            infeasible += 1
            assert f.last_report.fallback is Fallback.RELAXED
            continue
        assert f.last_report.fallback is Fallback.NONE
        ref = _wheels_to_uni(u)
        assert np.abs(uni_to_si(out, poses, d) - uni_to_si(ref, poses, d)).max() <= TOL
    assert infeasible < 3  # at least one comparison
    return infeasible


@pytest.mark.parametrize("kind", KINDS)
def test_v1_differential_drive_with_boundary(v1, kind):
    bc = v1[0]
    name = "create_unicycle_differential_drive_barrier_certificate_with_boundary"
    ref_f = getattr(bc, name)()

    def run(dxu, poses, obs):
        with Capture(bc, "qp", _cvxopt_problem) as cap:
            ref_f(dxu, poses)
        return cap.problems

    _robust_case(getattr(ours, name)(), run, kind, 11)


@pytest.mark.parametrize("obstacles", [False, True])
@pytest.mark.parametrize("kind", KINDS)
def test_v1_differential_drive_and_robust_barriers(v1, kind, obstacles):
    bc, bc2 = v1
    stand_in = bc2.solver2  # the quadprog module object v1 imported
    bc.solver2 = stand_in  # v1's barrier_certificates calls solver2 without importing it
    for name, module in (
        ("create_unicycle_differential_drive_barrier_certificate", bc),
        ("create_robust_barriers", bc2),
    ):
        ref_f = getattr(module, name)()

        def run(dxu, poses, obs, ref_f=ref_f):
            problems = []

            def solve_qp(G, a, C, b, *rest):
                problems.append(_quadprog_problem(G, a, C, b))
                x = tight_qp(*problems[-1])
                return (np.zeros(G.shape[0]) if x is None else x,)

            stand_in.solve_qp = solve_qp
            with contextlib.redirect_stdout(io.StringIO()):  # v1 prints its timing
                ref_f(dxu, poses, np.empty(0) if obs is None else obs)
            return problems

        _robust_case(getattr(ours, name)(), run, kind, 12, obstacles=obstacles)


def test_robust_rows_are_tighter_than_plain_rows_by_the_disturbance():
    rng = np.random.default_rng(3)
    poses, dxu = unicycle_case(rng, 4, "crowded", 0.3, 0.05)
    calm = ours.create_robust_barriers(d=0.0)
    gusty = ours.create_robust_barriers(d=5.0)
    out_calm, out_gusty = calm(dxu, poses), gusty(dxu, poses)
    assert calm.last_report.max_correction < gusty.last_report.max_correction
    wheels = np.abs(
        np.vstack([out_gusty[0] - 0.0525 * out_gusty[1], out_gusty[0] + 0.0525 * out_gusty[1]])
        / 0.016
    )
    assert wheels.max() <= 12.5
    assert np.isfinite(out_calm).all()


def test_infeasible_qp_rps_returns_an_unsafe_answer_ours_reports_its_fallback(v1, v2):
    # Two robots inside each other's safety radius in a box barely wider than Ds: no
    # velocity satisfies the pair and boundary rows (clarabel certifies it).  cvxopt at
    # rps's feastol = reltol = 1e-2 calls it "optimal", and both rps versions return that
    # answer as if it were safe.
    box = np.array([-0.15, 0.15, -0.15, 0.15])
    pts = np.array([[-0.05, 0.05], [0.0, 0.0]])
    dxi = np.array([[0.1, -0.1], [0.0, 0.0]])
    with Capture(v1[0], "qp", _cvxopt_problem) as cap:
        rps_v1 = v1[0].create_single_integrator_barrier_certificate_with_boundary(
            boundary_points=box
        )(dxi.copy(), pts)
    P, q, G, h = cap.problems[0]
    assert tight_qp(P, q, G, h) is None  # certified infeasible
    assert cap.results[0]["status"] == "optimal"
    assert (G @ np.asarray(rps_v1).reshape(-1, order="F") - h).max() > 1e-4
    with Capture(v2, "_solve_qp", _v2_problem) as cap2:
        v2.create_si_barrier_certificate_with_boundary(safety_radius=0.17, boundary_points=box)(
            dxi.copy(), pts
        )
    assert tight_qp(*cap2.problems[0]) is None
    f = ours.create_single_integrator_barrier_certificate_with_boundary(boundary_points=box)
    out = f(dxi, pts)
    assert f.last_report.fallback is Fallback.RELAXED  # reported, never silent
    assert np.isfinite(out).all() and (out[0, 0] < 0 < out[0, 1])  # pushed apart


def test_v1_unicycle_honours_magnitude_limit_where_v1_ignored_it(v1):
    poses = np.array([[0.0], [0.0], [0.0]])
    dxu = np.array([[0.2], [0.0]])
    f = ours.create_unicycle_barrier_certificate(magnitude_limit=0.1)
    assert f(dxu, poses)[0, 0] == pytest.approx(0.1)
    two = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    rps_out = np.asarray(
        v1[0].create_unicycle_barrier_certificate(magnitude_limit=0.1)(
            np.array([[0.2, 0.0], [0.0, 0.0]]), two
        )
    )
    assert rps_out[0, 0] == pytest.approx(0.2, abs=1e-2)  # v1 used 0.2 m/s regardless


def test_lone_robot_keeps_its_rows_where_rps_passes_it_through(v2):
    pose = np.array([[1.55], [0.0], [0.0]])
    dxu = np.array([[0.2], [0.0]])
    assert np.array_equal(v2.create_uni_barrier_certificate_with_boundary()(dxu, pose), dxu)
    assert ours.create_uni_barrier_certificate_with_boundary()(dxu, pose)[0, 0] < 0.05
