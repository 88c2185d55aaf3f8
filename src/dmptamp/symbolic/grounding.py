"""Parsing and grounding for the in-process engine, cached across calls, exact for any STRIPS task.

pyperplan's grounder (``pyperplan.grounding.ground``) builds the ground operators from the
domain, the objects and the *static* facts of the initial state only (a static predicate occurs
in no action effect); the rest of the initial state and the goal do not change which operators
exist. It then prunes operators and effects by a backward relevance analysis from the goal. So
one call here

1. parses the domain once per domain text (the parsed domain is read-only to the problem parser
   and the grounder) and the problem every time;
2. grounds the operators once per *grounding key* = (domain text, typed objects, static facts of
   the initial state), without the goal, into a :class:`~dmptamp.symbolic.strips.StripsTask`
   skeleton (facts and operators in sorted order, as ``StripsTask.from_pyperplan``);
3. per call sets the initial state and goal bitmasks and re-does pyperplan's relevance analysis
   (least fixpoint: goal facts, plus the preconditions of every operator that adds or deletes a
   relevant fact; then effects are cut to relevant facts and operators without one dropped) on
   the bitmasks, once per goal (cached in the skeleton).

The result equals ``StripsTask.from_pyperplan(ground(problem))`` on every field the searches
read (the tests check it), so cached and uncached calls give the same plans. A goal fact that
no operator mentions makes the task fall back to the uncached route (pyperplan then adds it to
the facts). Caches are small LRU maps (:data:`MAX_CACHED_GROUNDINGS` entries);
:func:`clear_caches` empties them.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmptamp.errors import InputError, SymbolicError
from dmptamp.symbolic.strips import StripsTask

#: How many grounded skeletons (and parsed domains) stay cached, least recently used dropped.
MAX_CACHED_GROUNDINGS = 8
#: How many relevance-pruned variants one skeleton keeps (keyed by the relevant-fact set); the
#: relevant-fact set of up to 16x as many goals is kept too.
MAX_PRUNED_VARIANTS = 16


class PddlParseError(SymbolicError, InputError):
    """pyperplan's parser cannot read a PDDL domain or problem."""


@dataclass(frozen=True)
class ParsedProblem:
    """A pyperplan problem together with the domain text it was parsed against.

    Attributes:
        domain_text: The PDDL domain text (part of the grounding key).
        problem: The ``pyperplan.pddl.Problem``.
    """

    domain_text: str
    problem: Any


@dataclass(frozen=True)
class Grounded:
    """A grounded task ready for the bitmask searches.

    Attributes:
        task: The task in index form.
        cached: True when the operators came from the cache (no grounding in this call).
    """

    task: StripsTask
    cached: bool


@dataclass
class _Skeleton:
    """Operators of one grounding key, goal-free, with the index for the relevance analysis."""

    base: StripsTask
    index: dict[str, int]
    effect_mask: tuple[int, ...]  # add | del per operator
    touching: tuple[tuple[int, ...], ...]  # per fact: operators that add or delete it
    all_effects: int  # union of all effect masks
    variants: OrderedDict[int, StripsTask]  # relevant facts -> pruned operators
    relevant: OrderedDict[int, int]  # goal facts -> relevant facts


class _Lru:
    def __init__(self, size: int) -> None:
        self.size = size
        self.data: OrderedDict[Any, Any] = OrderedDict()

    def get(self, key: Any) -> Any:
        value = self.data.get(key)
        if value is not None:
            self.data.move_to_end(key)
        return value

    def put(self, key: Any, value: Any) -> None:
        self.data[key] = value
        self.data.move_to_end(key)
        while len(self.data) > self.size:
            self.data.popitem(last=False)


_lock = threading.Lock()
_domains = _Lru(MAX_CACHED_GROUNDINGS)
_skeletons = _Lru(MAX_CACHED_GROUNDINGS)
_counts = {"domain_hits": 0, "domain_misses": 0, "ground_hits": 0, "ground_misses": 0}


def clear_caches() -> None:
    """Forget every cached domain and grounding."""
    with _lock:
        _domains.data.clear()
        _skeletons.data.clear()
        for k in _counts:
            _counts[k] = 0


def cache_info() -> dict[str, int]:
    """Hit/miss counters and sizes of the caches (for benchmarks and tests)."""
    with _lock:
        return {**_counts, "domains": len(_domains.data), "groundings": len(_skeletons.data)}


def _parse_domain(domain_text: str) -> Any:
    from pyperplan.pddl.parser import Parser  # type: ignore[import-untyped]

    parser = Parser(None)
    parser.domInput = domain_text
    return parser.parse_domain(read_from_file=False)


def parse(domain_text: str, problem_text: str, cache: bool = True) -> ParsedProblem:
    """Parse PDDL with pyperplan's parser; the parsed domain is reused for the same text.

    Raises:
        PddlParseError: pyperplan cannot read the text.
    """
    from pyperplan.pddl.parser import Parser

    try:
        domain = None
        if cache:
            with _lock:
                domain = _domains.get(domain_text)
                _counts["domain_hits" if domain is not None else "domain_misses"] += 1
        if domain is None:
            domain = _parse_domain(domain_text)
            if cache:
                with _lock:
                    _domains.put(domain_text, domain)
        parser = Parser(None)
        parser.probInput = problem_text
        problem = parser.parse_problem(domain, read_from_file=False)
    except Exception as exc:  # pyperplan raises ValueError/SemanticError/ParseError alike
        raise PddlParseError(f"pyperplan cannot read the PDDL: {exc}") from None
    return ParsedProblem(domain_text, problem)


def _static_predicates(domain: Any) -> frozenset[str]:
    effects = {
        atom.name
        for action in domain.actions.values()
        for atom in action.effect.addlist | action.effect.dellist
    }
    return frozenset(p for p in domain.predicates if p not in effects)


def _build_skeleton(problem: Any) -> _Skeleton:
    from pyperplan.grounding import ground  # type: ignore[import-untyped]

    goal = problem.goal
    problem.goal = []  # the operators do not depend on it; the facts then are the operators'
    try:
        task = ground(problem, remove_irrelevant_operators=False)
    finally:
        problem.goal = goal
    full = StripsTask.from_pyperplan(task)
    # operators without any effect (e.g. moving a cube onto its own cell) never survive the
    # relevance analysis: drop them here once; the facts stay those of all operators
    keep = [o for o in range(len(full.op_names)) if full.add_mask[o] | full.del_mask[o]]
    base = _subset(full, keep, (1 << full.n_facts) - 1)
    effect = tuple(m_a | m_d for m_a, m_d in zip(base.add_mask, base.del_mask, strict=True))
    touching: list[list[int]] = [[] for _ in range(base.n_facts)]
    all_effects = 0
    for o, m in enumerate(effect):
        all_effects |= m
        while m:
            low = m & -m
            touching[low.bit_length() - 1].append(o)
            m ^= low
    return _Skeleton(
        base=base,
        index={f: i for i, f in enumerate(base.fact_names)},
        effect_mask=effect,
        touching=tuple(tuple(t) for t in touching),
        all_effects=all_effects,
        variants=OrderedDict(),
        relevant=OrderedDict(),
    )


def _relevant_facts(sk: _Skeleton, goal_idx: list[int]) -> int:
    """pyperplan's relevance fixpoint on bitmasks: goals + preconditions of relevant operators."""
    relevant = 0
    for g in goal_idx:
        relevant |= 1 << g
    seen_ops: set[int] = set()
    stack = list(goal_idx)
    pre = sk.base.pre_lists
    while stack:
        f = stack.pop()
        for o in sk.touching[f]:
            if o in seen_ops:
                continue
            seen_ops.add(o)
            for p in pre[o]:
                if not relevant >> p & 1:
                    relevant |= 1 << p
                    stack.append(p)
    return relevant


def _subset(base: StripsTask, keep: list[int], relevant: int) -> StripsTask:
    """The operators ``keep`` of ``base``, effects cut to the ``relevant`` facts (a bitmask)."""
    rel = np.zeros(base.n_facts + 1, dtype=bool)
    rel[[i for i in range(base.n_facts) if relevant >> i & 1]] = True
    rel[base.n_facts] = True  # the padding dummy
    keep_arr = np.array(keep, dtype=np.intp)
    add_idx = base.add_idx[keep_arr]
    return dataclasses.replace(
        base,
        op_names=tuple(base.op_names[o] for o in keep),
        pre_idx=base.pre_idx[keep_arr],
        add_idx=np.where(rel[add_idx], add_idx, base.n_facts),
        pre_mask=tuple(base.pre_mask[o] for o in keep),
        add_mask=tuple(base.add_mask[o] & relevant for o in keep),
        del_mask=tuple(base.del_mask[o] & relevant for o in keep),
        pre_lists=tuple(base.pre_lists[o] for o in keep),
    )


def _pruned(sk: _Skeleton, relevant: int) -> StripsTask:
    """Operators and effects of ``sk`` cut to the ``relevant`` facts (pyperplan's pruning)."""
    if sk.all_effects & ~relevant == 0:  # every effect is relevant: nothing to cut
        return sk.base
    hit = sk.variants.get(relevant)
    if hit is not None:
        sk.variants.move_to_end(relevant)
        return hit
    keep = [o for o, m in enumerate(sk.effect_mask) if m & relevant]
    pruned = _subset(sk.base, keep, relevant)
    sk.variants[relevant] = pruned
    while len(sk.variants) > MAX_PRUNED_VARIANTS:
        sk.variants.popitem(last=False)
    return pruned


def _uncached(problem: Any) -> StripsTask:
    from pyperplan.grounding import ground

    return StripsTask.from_pyperplan(ground(problem))


def ground_problem(parsed: ParsedProblem, cache: bool = True) -> Grounded:
    """Ground ``parsed`` into index form, reusing the operators of an earlier call when the
    grounding key (domain text, typed objects, static initial facts) matches.

    Args:
        parsed: From :func:`parse`.
        cache: False grounds from scratch with pyperplan and touches no cache.

    Returns:
        The grounded task, equal to ``StripsTask.from_pyperplan(pyperplan.grounding.ground(p))``
        up to padding of ``add_idx`` with the dummy fact.
    """
    from pyperplan.grounding import _get_partial_state

    problem = parsed.problem
    if not cache:
        return Grounded(_uncached(problem), cached=False)
    domain = problem.domain
    statics = _static_predicates(domain)
    init = _get_partial_state(problem.initial_state)
    static_init = frozenset(f for f in init if f[1:].split(" ", 1)[0].rstrip(")") in statics)
    objects = dict(problem.objects)
    objects.update(domain.constants)
    key = grounding_key(
        parsed.domain_text, ((name, t.name) for name, t in objects.items()), static_init
    )
    with _lock:
        sk = _skeletons.get(key)
        _counts["ground_hits" if sk is not None else "ground_misses"] += 1
    cached = sk is not None
    if sk is None:
        sk = _build_skeleton(problem)
        with _lock:
            _skeletons.put(key, sk)
    task = _instantiate(sk, init, _get_partial_state(problem.goal))
    if task is None:  # a goal fact no operator mentions: let pyperplan handle it
        return Grounded(_uncached(problem), cached=False)
    return Grounded(task, cached=cached)


def grounding_key(
    domain_text: str, objects: Iterable[tuple[str, str]], static_init: frozenset[str]
) -> tuple[str, frozenset[tuple[str, str]], frozenset[str]]:
    """What the ground operators depend on: the domain text, the typed objects and constants as
    ``(name, type)`` pairs, and the static facts of the initial state (pyperplan's fact
    strings, ``"(on cell-0-0 air)"``)."""
    return (domain_text, frozenset(objects), static_init)


def ground_cached(
    key: tuple[str, frozenset[tuple[str, str]], frozenset[str]],
    init: Iterable[str],
    goal: Iterable[str],
) -> Grounded | None:
    """The grounded task from the operators cached under ``key`` (:func:`grounding_key`) with
    this initial state and goal (pyperplan's fact strings), or None when nothing is cached
    under the key or a goal fact is one no operator mentions. The same task as
    :func:`ground_problem` on the parsed PDDL of the same problem (the tests check it), without
    writing or parsing the problem's text."""
    with _lock:
        sk = _skeletons.get(key)
        if sk is None:
            return None
        _counts["ground_hits"] += 1
    task = _instantiate(sk, init, goal)
    return None if task is None else Grounded(task, cached=True)


def _instantiate(sk: _Skeleton, init: Iterable[str], goals: Iterable[str]) -> StripsTask | None:
    """``sk``'s operators with this initial state and goal, relevance-pruned; None when a goal
    fact is one no operator mentions."""
    goal_idx = [sk.index.get(g, -1) for g in goals]
    if -1 in goal_idx:
        return None
    init_mask = 0
    for f in init:
        i = sk.index.get(f)
        if i is not None:
            init_mask |= 1 << i
    goal_mask = 0
    for g in goal_idx:
        goal_mask |= 1 << g
    with _lock:
        relevant = sk.relevant.get(goal_mask)
        if relevant is None:
            relevant = _relevant_facts(sk, goal_idx)
            sk.relevant[goal_mask] = relevant
            while len(sk.relevant) > MAX_PRUNED_VARIANTS * 16:
                sk.relevant.popitem(last=False)
        pruned = _pruned(sk, relevant)
    return dataclasses.replace(
        pruned,
        init=init_mask,
        goal=goal_mask,
        goal_idx=np.array(sorted(goal_idx), dtype=np.intp),
    )
