"""The per-stage timer the solvers record their stages with."""

import time

import pytest

from dmptamp.tamp.records import STAGES, StageTimer


def test_stage_timer_adds_each_use_to_its_stage_even_when_the_block_raises() -> None:
    timer = StageTimer()
    with timer("ik"):
        time.sleep(0.002)
    with timer("ik"):
        time.sleep(0.002)
    with pytest.raises(RuntimeError), timer("validate"):
        time.sleep(0.002)
        raise RuntimeError("inside the stage")
    times = timer.times()
    assert times.ik >= 0.004 and times.validate >= 0.002
    assert all(getattr(times, s) == 0.0 for s in STAGES if s not in ("ik", "validate"))


def test_stage_timer_names_the_stages_when_asked_for_an_unknown_one() -> None:
    with pytest.raises(ValueError, match=r"unknown stage 'iks'.*validate"):
        StageTimer()("iks")
