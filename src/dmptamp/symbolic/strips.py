"""A compact grounded STRIPS task (bitmask states, index arrays) and a vectorised FF heuristic.

General STRIPS machinery, not cube-world specific: it takes any task grounded by pyperplan.
States are Python integers (bit i = fact i holds), so successor states and duplicate detection
are single integer operations. The FF heuristic (Hoffmann & Nebel, JAIR 2001) builds the relaxed
planning graph layer by layer with numpy (all operators whose preconditions are reached fire at
once), records for every fact one achiever from the layer before it first appears, and extracts
a relaxed plan backwards from the goals; h = the relaxed plan's size, and the relaxed plan's
operators applicable in the state are the *helpful actions* (preferred operators).

:func:`lazy_gbfs_ff` is lazy greedy best-first search with preferred operators (Richter & Helmert,
ICAPS 2009), as in :mod:`dmptamp.symbolic.search`, on this representation. It evaluates hFF
about 100x faster than pyperplan's object-based implementation on the 5 x 5 cube world.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmptamp.symbolic.search import SearchOutcome, SearchResult


@dataclass(frozen=True)
class StripsTask:
    """A grounded STRIPS task in index form.

    Attributes:
        fact_names: Fact names, index = bit.
        op_names: Operator names, e.g. ``"(pickplace cell-0-0 cell-0-1 cube1)"``.
        init: Initial state as a bitmask.
        goal: Goal facts as a bitmask.
        goal_idx: Goal fact indices, shape (n_goals,).
        pre_idx: Precondition fact indices per operator, shape (n_ops, max_pre); padded with the
            always-true dummy fact ``n_facts``.
        add_idx: Add-effect indices per operator, shape (n_ops, max_add), padded likewise.
        pre_mask: Precondition bitmask per operator.
        add_mask: Add-effect bitmask per operator.
        del_mask: Delete-effect bitmask per operator.
        pre_lists: Precondition indices per operator as Python tuples (for plan extraction).
    """

    fact_names: tuple[str, ...]
    op_names: tuple[str, ...]
    init: int
    goal: int
    goal_idx: np.ndarray
    pre_idx: np.ndarray
    add_idx: np.ndarray
    pre_mask: tuple[int, ...]
    add_mask: tuple[int, ...]
    del_mask: tuple[int, ...]
    pre_lists: tuple[tuple[int, ...], ...]

    @property
    def n_facts(self) -> int:
        """Number of facts (without the dummy)."""
        return len(self.fact_names)

    @classmethod
    def from_pyperplan(cls, task: Any) -> StripsTask:
        """Index form of a ``pyperplan.task.Task`` (facts and operators kept in sorted order)."""
        facts = sorted(task.facts)
        index = {f: i for i, f in enumerate(facts)}
        n = len(facts)
        ops = sorted(task.operators, key=lambda o: o.name)

        def mask(fs: Any) -> int:
            m = 0
            for f in fs:
                m |= 1 << index[f]
            return m

        def padded(lists: list[list[int]]) -> np.ndarray:
            width = max([len(x) for x in lists] + [1])
            out = np.full((len(lists), width), n, dtype=np.intp)
            for i, x in enumerate(lists):
                out[i, : len(x)] = x
            return out

        pre_lists = [sorted(index[f] for f in o.preconditions) for o in ops]
        add_lists = [sorted(index[f] for f in o.add_effects) for o in ops]
        return cls(
            fact_names=tuple(facts),
            op_names=tuple(o.name for o in ops),
            init=mask(task.initial_state & task.facts),
            goal=mask(task.goals),
            goal_idx=np.array(sorted(index[f] for f in task.goals), dtype=np.intp),
            pre_idx=padded(pre_lists),
            add_idx=padded(add_lists),
            pre_mask=tuple(mask(o.preconditions) for o in ops),
            add_mask=tuple(mask(o.add_effects) for o in ops),
            # PDDL semantics: an atom both deleted and added stays true
            del_mask=tuple(mask(o.del_effects - o.add_effects) for o in ops),
            pre_lists=tuple(tuple(p) for p in pre_lists),
        )

    def facts_array(self, state: int) -> np.ndarray:
        """Boolean facts of ``state`` plus the always-true dummy, shape (n_facts + 1,)."""
        n = self.n_facts
        raw = np.frombuffer(state.to_bytes((n + 8) // 8, "little"), dtype=np.uint8)
        bits = np.unpackbits(raw, bitorder="little")[: n + 1].astype(bool)
        bits[n] = True
        return bits


class FFHeuristic:
    """The FF heuristic on a :class:`StripsTask` (see the module docstring).

    Calling it with a state returns ``(h, preferred, applicable)``: h (``inf`` for a dead end),
    the helpful operators and every applicable operator (indices).
    """

    def __init__(self, task: StripsTask) -> None:
        self.task = task

    def __call__(self, state: int) -> tuple[float, list[int], np.ndarray]:
        t = self.task
        reached = t.facts_array(state)
        applicable = np.flatnonzero(reached[t.pre_idx].all(axis=1))
        layer = np.where(reached, 0, -1)
        achiever = np.full(t.n_facts + 1, -1, dtype=np.intp)
        fired = np.zeros(len(t.op_names), dtype=bool)
        level = 0
        ops = applicable
        while not reached[t.goal_idx].all():
            if level:
                ops = np.flatnonzero(reached[t.pre_idx].all(axis=1) & ~fired)
            if ops.size == 0:
                return float("inf"), [], applicable
            fired[ops] = True
            adds = t.add_idx[ops]
            owners = np.repeat(ops, adds.shape[1])
            flat = adds.ravel()
            new = ~reached[flat]
            if not new.any():
                return float("inf"), [], applicable
            achiever[flat[new]] = owners[new]
            level += 1
            reached[flat[new]] = True
            layer[flat[new]] = level
        # backward extraction of a relaxed plan from the goals
        plan: set[int] = set()
        stack = [int(g) for g in t.goal_idx if layer[g] > 0]
        marked = set(stack)
        while stack:
            op = int(achiever[stack.pop()])
            if op in plan:
                continue
            plan.add(op)
            for p in t.pre_lists[op]:
                if layer[p] > 0 and p not in marked:
                    marked.add(p)
                    stack.append(p)
        app = set(applicable.tolist())
        return float(len(plan)), [o for o in plan if o in app], applicable


def lazy_gbfs_ff(task: StripsTask, deadline: float | None = None) -> SearchResult:
    """Lazy GBFS with hFF and preferred operators on ``task``; see the module docstring.

    Args:
        task: The grounded task.
        deadline: ``time.perf_counter()`` value at which to give up, or None.
    """
    t0 = time.perf_counter()
    h_ff = FFHeuristic(task)
    counter = itertools.count()
    goal = task.goal
    # entries: (parent's h, 0 if preferred else 1, order, state, parent entry index, op index)
    heap: list[tuple[float, int, int, int, int, int]] = [(0.0, 0, next(counter), task.init, -1, -1)]
    parents: dict[int, tuple[int, int]] = {}  # state -> (parent state, op); -1 for the root
    expanded = evaluated = 0
    while heap:
        _, _, _, pstate, _, op = heapq.heappop(heap)
        if op < 0:
            state = pstate
            if state in parents:
                continue
            parents[state] = (-1, -1)
        else:
            state = (pstate & ~task.del_mask[op]) | task.add_mask[op]
            if state in parents:
                continue
            parents[state] = (pstate, op)
        if state & goal == goal:
            ops: list[str] = []
            s = state
            while parents[s][1] >= 0:
                ps, o = parents[s]
                ops.append(task.op_names[o])
                s = ps
            ops.reverse()
            return SearchResult(
                SearchOutcome.SOLVED, tuple(ops), expanded, evaluated, time.perf_counter() - t0
            )
        h, preferred, applicable = h_ff(state)
        evaluated += 1
        if h == float("inf"):
            continue
        expanded += 1
        if deadline is not None and expanded % 16 == 0 and time.perf_counter() > deadline:
            return SearchResult(
                SearchOutcome.TIMEOUT, (), expanded, evaluated, time.perf_counter() - t0
            )
        pref = set(preferred)
        for o in applicable.tolist():
            heapq.heappush(heap, (h, 0 if o in pref else 1, next(counter), state, 0, o))
    return SearchResult(SearchOutcome.EXHAUSTED, (), expanded, evaluated, time.perf_counter() - t0)
