"""Multi-evader controllers: a multi-evader state in, one reference per pursuer out.

- :class:`MultiGUTPursuit`: the three-level GUT (grouping game, then the paper's formation
  and tactic games per group);
- :class:`GreedyPursuit`: every pursuer chases its nearest free evader by CB or PP;
- :class:`HungarianPursuit`: balanced groups by the Hungarian method, then CB or PP;
- :class:`MultiVoronoiPursuit`: Pierson, Wang and Schwager (RA-L 2017), each pursuer heads
  for the midpoint (centroid) of the boundary it shares with its nearest evader's Voronoi
  cell, or at that evader when they share none.

Every controller follows :class:`MultiController` and runs on numpy and scipy alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_choice
from gutopt.control import DecisionFailure, DecisionFallback, DecisionRecord, GUTPursuit
from gutopt.control.controllers.base import TACTIC_BOX
from gutopt.games import SolverError
from gutopt.geometry import Box
from gutopt.multi.decision import GroupDecision, GroupingRecord, MultiDecision
from gutopt.multi.grouping import (
    JOINT_APPROACHES,
    GroupingModel,
    GroupingSettings,
    build_grouping_tree,
)
from gutopt.multi.state import MultiState
from gutopt.pursuit import TACTICS, evader_cell, pure_pursuit, tactic_command
from gutopt.pursuit.formations import DEFAULT_FORMATION_SETTINGS, assign_slots
from gutopt.pursuit.tactics import tactic_points
from gutopt.tree import UtilityTree

__all__ = [
    "GreedyPursuit",
    "HungarianPursuit",
    "MultiCommand",
    "MultiController",
    "MultiGUTPursuit",
    "MultiVoronoiPursuit",
]


@dataclass(frozen=True)
class MultiCommand:
    """One control step's references for the pursuers.

    Attributes
    ----------
    references : numpy.ndarray, shape (2, P)
        Point each pursuer's tracker steers at [m].
    assignment : numpy.ndarray of int, shape (P,)
        The evader each pursuer chases (-1: none; only when every evader is captured).
    """

    references: NDArray[np.float64]
    assignment: NDArray[np.intp]


class MultiController(Protocol):
    """What the multi-evader loop needs from a controller.

    Attributes
    ----------
    name : str
        The method's name in results.
    decisions : sequence of GroupingRecord
        The grouping decisions since :meth:`reset` (empty for the baselines).
    failures : sequence of DecisionFailure
        Decisions that failed since :meth:`reset`, with what was done instead.
    """

    name: str
    decisions: Sequence[GroupingRecord]
    failures: Sequence[DecisionFailure]

    def reset(self) -> None:
        """Forget all state before a new episode."""
        ...

    def command(self, state: MultiState) -> MultiCommand:
        """Return the pursuers' references at ``state``."""
        ...


def _nearest(state: MultiState) -> NDArray[np.intp]:
    """Each pursuer's nearest free evader (-1 if none is free), shape (P,)."""
    active = state.active
    if active.size == 0:
        return np.full(state.n_pursuers, -1, dtype=np.intp)
    return active[np.argmin(state.distances()[:, active], axis=1)]


def _parked(state: MultiState) -> MultiCommand:
    """Every evader caught: every pursuer holds its position."""
    return MultiCommand(
        references=state.pursuer_positions.copy(),
        assignment=np.full(state.n_pursuers, -1, dtype=np.intp),
    )


class _Chase:
    """Pursuers chase their assigned evaders directly by one tactic."""

    name = ""
    decisions: tuple[GroupingRecord, ...] = ()
    failures: tuple[DecisionFailure, ...] = ()

    def __init__(self, tactic: str) -> None:
        self.tactic = check_choice(tactic, "tactic", TACTICS)

    def reset(self) -> None:
        """Nothing to forget."""

    def _assignment(self, state: MultiState) -> NDArray[np.intp]:
        raise NotImplementedError

    def command(self, state: MultiState) -> MultiCommand:
        """Steer every pursuer at its evader by the tactic (CB intercept or PP)."""
        if state.active.size == 0:
            return _parked(state)
        a = self._assignment(state)
        cmd = tactic_command(
            self.tactic,
            state.pursuer_positions,
            state.evader_positions[:, a],
            state.evader_velocities[:, a],
            state.pursuer_speed,
            box=TACTIC_BOX,
        )
        return MultiCommand(references=cmd.reference_points, assignment=a)


class GreedyPursuit(_Chase):
    """Greedy assignment: every pursuer chases its nearest free evader (CB or PP).

    Parameters
    ----------
    tactic : str
        ``"cb"`` or ``"pp"``.
    """

    def __init__(self, tactic: str = "pp") -> None:
        super().__init__(tactic)
        self.name = f"greedy-{tactic}"

    def _assignment(self, state: MultiState) -> NDArray[np.intp]:
        return _nearest(state)


class HungarianPursuit(_Chase):
    """Balanced assignment by the Hungarian method, then CB or PP.

    Groups of equal size (``P // E_free``, the first free evaders one more), pursuers
    placed by the Hungarian method (minimum total distance), with the slot
    hysteresis of :func:`gutopt.pursuit.formations.assign_slots`.

    Parameters
    ----------
    tactic : str
        ``"cb"`` or ``"pp"``.
    """

    def __init__(self, tactic: str = "pp") -> None:
        super().__init__(tactic)
        self.name = f"hungarian-{tactic}"
        self.reset()

    def reset(self) -> None:
        """Forget the assignment in force."""
        self._columns: NDArray[np.intp] | None = None
        self._slots: NDArray[np.intp] | None = None

    def _assignment(self, state: MultiState) -> NDArray[np.intp]:
        active = state.active
        p, a = state.n_pursuers, active.size
        sizes = np.full(a, p // a)
        sizes[: p % a] += 1
        columns = np.repeat(active, sizes)
        previous = self._slots
        if self._columns is None or not np.array_equal(columns, self._columns):
            previous = None
        result = assign_slots(
            state.pursuer_positions,
            state.evader_positions[:, columns],
            previous=previous,
            settings=DEFAULT_FORMATION_SETTINGS,
        )
        self._columns, self._slots = columns, result.assignment
        return columns[result.assignment]


class MultiVoronoiPursuit:
    """Pierson, Wang and Schwager's multi-evader Voronoi pursuit (RA-L 2017).

    The free evaders and every pursuer generate a Voronoi partition of the arena. Each
    pursuer is assigned to its nearest free evader; if its cell shares an edge with that
    evader's cell it moves at full speed toward the edge's midpoint (the centroid of the
    shared boundary), which shrinks the evader's cell, otherwise at the evader itself.
    Cells come from :func:`gutopt.pursuit.evader_cell` with the other free evaders among
    the generators (captured evaders are obstacles, not generators).

    Attributes
    ----------
    fallbacks : int
        Evader cells since :meth:`reset` for which the clipping failed (their pursuers head at
        the evader).
    """

    name = "voronoi"
    decisions: tuple[GroupingRecord, ...] = ()
    failures: tuple[DecisionFailure, ...] = ()

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the fallback count."""
        self.fallbacks = 0

    def command(self, state: MultiState) -> MultiCommand:
        """Steer each pursuer at its Voronoi reference (see the class notes)."""
        active = state.active
        if active.size == 0:
            return _parked(state)
        p, e = state.pursuer_positions, state.evader_positions
        a = _nearest(state)
        targets = e[:, a].copy()
        n = state.n_pursuers
        for j in active.tolist():
            mine = np.flatnonzero(a == j)
            if mine.size == 0:
                continue
            others = active[active != j]
            cell = evader_cell(np.hstack((p, e[:, others])), e[:, j], state.box)
            self.fallbacks += int(cell.fallback)
            share = mine[cell.neighbours[mine]]
            targets[:, share] = cell.edge_midpoints[:, share]
        assert targets.shape == (2, n)
        cmd = pure_pursuit(p, targets, state.evader_velocities[:, a], state.pursuer_speed)
        return MultiCommand(references=cmd.reference_points, assignment=a)


@dataclass
class _Group:
    """One group: its formation pursuers (at most ``max_group``), their GUT, extra chasers."""

    evader: int
    pursuers: tuple[int, ...]
    start: float
    controller: GUTPursuit
    chasers: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.members = np.array(self.pursuers, dtype=np.intp)  # index arrays, made once
        self.extra = np.array(self.chasers, dtype=np.intp)


class MultiGUTPursuit:
    """The three-level multi-evader GUT.

    Level 0, every ``decision_period`` and at once after a capture: the grouping game
    (:mod:`gutopt.multi.grouping`) chooses how the team splits; the groups in force are
    kept unless the new split is predicted better, against the evaders' equilibrium mix,
    by more than ``max(regroup_threshold, regroup_fraction * current)`` (hysteresis), or
    one of their evaders was caught. Levels 1 and 2, per group: the paper's formation and
    tactic games, run by one :class:`~gutopt.control.GUTPursuit` per group on the group's
    own clock (time since its evader was first chased: the formation radius schedule runs
    on it). A group whose membership and evader survive a regrouping keeps its controller
    (formation, slot hysteresis, decision clock). A group larger than the grouping
    model's ``max_group`` keeps its ``max_group`` pursuers nearest to the evader in the
    formation (a larger circle could not close within the capture distance) and sends the
    others straight at the evader by pure pursuit (chasers).

    A grouping game that cannot be solved keeps the groups in force (before the first
    decision: the ``proximity`` split) and is logged in :attr:`failures`.

    Parameters
    ----------
    group_tree : UtilityTree
        The two-level pursuit GUT of one group (:func:`gutopt.pursuit.build_pursuit_gut`).
    model : GroupingModel
        The grouping payoffs.
    decision_period : float
        Time between decisions [s] (grouping and each group's).
    regroup_threshold : float
        Absolute hysteresis [m].
    regroup_fraction : float
        Relative hysteresis.
    rule : str
        Decision rule of the grouping tree (:data:`gutopt.tree.RULES`).
    formations : bool
        True (default): levels 1-2 per group. False: the ablation ``"gut-split-pp"``, the
        grouping level alone, every pursuer of a group chasing its evader by pure pursuit.
    name : str
        The method's name in results.
    """

    name = "gut"

    def __init__(
        self,
        group_tree: UtilityTree,
        model: GroupingModel | None = None,
        decision_period: float = 1.0,
        regroup_threshold: float = 0.1,
        regroup_fraction: float = 0.15,
        rule: str = "path",
        formations: bool = True,
        name: str = "gut",
    ) -> None:
        self.formations = bool(formations)
        self.name = name
        self.group_tree = group_tree
        self.model = model or GroupingModel(GroupingSettings())
        self.tree = build_grouping_tree(self.model, rule)
        self.decision_period = float(decision_period)
        self.regroup_threshold = float(regroup_threshold)
        self.regroup_fraction = float(regroup_fraction)
        self.reset()

    def reset(self) -> None:
        """Forget decisions, failures and groups."""
        self.decisions: list[GroupingRecord] = []
        self.failures: list[DecisionFailure] = []
        self._assignment: NDArray[np.intp] | None = None
        self._groups: dict[int, _Group] = {}
        self._retired: list[_Group] = []
        self._starts: dict[int, float] = {}
        self._next = -math.inf

    @property
    def assignment(self) -> NDArray[np.intp] | None:
        """The evader each pursuer chases now (``None`` before the first command)."""
        return None if self._assignment is None else self._assignment.copy()

    def group_records(self) -> list[tuple[int, DecisionRecord]]:
        """Every group decision taken so far: ``(evader, record)``, by group then time."""
        out: list[tuple[int, DecisionRecord]] = []
        for group in self._retired + list(self._groups.values()):
            out.extend((group.evader, r) for r in group.controller.decisions)
        return out

    def current(self) -> MultiDecision | None:
        """Return the three levels in force (``None`` before the first grouping decision)."""
        if not self.decisions:
            return None
        groups = tuple(
            GroupDecision(evader=g.evader, pursuers=g.pursuers, record=g.controller.current)
            for g in sorted(self._groups.values(), key=lambda g: g.evader)
        )
        return MultiDecision(grouping=self.decisions[-1], groups=groups)

    def _forced(self, state: MultiState) -> str | None:
        if self._assignment is None:
            return "first"
        chased = self._assignment[self._assignment >= 0]
        if chased.size and np.any(state.captured[chased]):
            return "capture"
        return None

    def _regroup(self, state: MultiState, forced: str | None) -> None:
        self._next = state.time + self.decision_period - 1e-9
        try:
            decision = self.tree.decide(state)
        except SolverError as exc:
            self.failures.append(
                DecisionFailure(time=state.time, error=str(exc), fallback=DecisionFallback.KEPT)
            )
            if forced is not None:
                self._apply(state, self.model.assignment(state, "proximity"))
            return
        split = decision.team_path[0]
        level = decision.chosen[0]
        y = level.equilibrium.col_strategy
        row = level.team_strategies.index(split)
        predicted = float(y @ -level.payoff[row])
        new = self.model.assignment(state, split)
        current_cost: float | None = None
        reason = forced
        if forced is None:
            assert self._assignment is not None
            current_cost = float(y @ self.model.cost(state, self._assignment))
            need = max(self.regroup_threshold, self.regroup_fraction * current_cost)
            better = current_cost - predicted > need
            reason = "better" if better and not np.array_equal(new, self._assignment) else "kept"
        regrouped = reason != "kept"
        if regrouped:
            self._apply(state, new)
        assert self._assignment is not None
        self.decisions.append(
            GroupingRecord(
                time=state.time,
                split=split,
                probability=decision.probability,
                approach=JOINT_APPROACHES[int(np.argmax(y))],
                assignment=tuple(int(k) for k in self._assignment),
                regrouped=regrouped,
                reason=str(reason),
                predicted_cost=predicted,
                current_cost=current_cost,
                decision=decision,
            )
        )

    def _apply(self, state: MultiState, assignment: NDArray[np.intp]) -> None:
        old = self._groups
        cap = self.model.settings.max_group
        dist = state.distances()
        groups: dict[int, _Group] = {}
        for j in np.unique(assignment[assignment >= 0]).tolist():
            members = np.flatnonzero(assignment == j)
            members = members[np.argsort(dist[members, j], kind="stable")]
            formation = tuple(sorted(int(i) for i in members[:cap]))
            chasers = tuple(sorted(int(i) for i in members[cap:]))
            kept = old.get(j)
            if kept is not None and kept.pursuers == formation:
                groups[j] = _Group(j, formation, kept.start, kept.controller, chasers)
                continue
            start = self._starts.setdefault(j, state.time)
            controller = GUTPursuit(tree=self.group_tree, decision_period=self.decision_period)
            groups[j] = _Group(j, formation, start, controller, chasers)
        for j, g in old.items():
            if j not in groups or groups[j].controller is not g.controller:
                self._retired.append(g)
        self._groups = groups
        self._assignment = assignment.copy()

    def command(self, state: MultiState) -> MultiCommand:
        """Regroup if due (or forced by a capture), then run each group's formation GUT."""
        if state.active.size == 0:
            return _parked(state)
        forced = self._forced(state)
        if forced is not None or state.time >= self._next:
            self._regroup(state, forced)
        assert self._assignment is not None
        refs = np.empty((2, state.n_pursuers))
        if not self.formations:
            a = self._assignment
            cmd = pure_pursuit(
                state.pursuer_positions,
                state.evader_positions[:, a],
                state.evader_velocities[:, a],
                state.pursuer_speed,
            )
            return MultiCommand(references=cmd.reference_points, assignment=a.copy())
        # Each group's command(sub).references, the tactic applied once to all the groups
        # with the same tactic (an elementwise law: the same numbers as group by group).
        batches: dict[tuple[str, Box], list[tuple[NDArray[np.intp], ...]]] = {}
        for g in self._groups.values():
            members = g.members
            sub = state.group_state(members, g.evader, max(state.time - g.start, 0.0))
            tactic, p, targets, velocities, _ = g.controller.targets(sub)
            batch = batches.setdefault((tactic, g.controller.tactic_box), [])
            batch.append((members, p, targets, velocities))
            if g.chasers:
                extra = g.extra
                cmd = pure_pursuit(
                    state.pursuer_positions[:, extra],
                    state.evader_positions[:, g.evader],
                    state.evader_velocities[:, g.evader],
                    state.pursuer_speed,
                )
                refs[:, extra] = cmd.reference_points
        for (tactic, box), parts in batches.items():
            if len(parts) == 1:
                members, p, targets, velocities = parts[0]
            else:
                members, p, targets, velocities = (
                    np.concatenate(arrays, axis=-1) for arrays in zip(*parts, strict=True)
                )
            refs[:, members] = tactic_points(
                tactic, p, targets, velocities, state.pursuer_speed, box
            )
        return MultiCommand(references=refs, assignment=self._assignment.copy())
