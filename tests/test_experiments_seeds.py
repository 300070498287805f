"""Held-out evaluation by construction: the seed ranges never meet, every shipped grid's datasets stay in
the collection range, and the check on evaluated seeds fires on any overlap with a real dataset."""

import pytest

from point_lerobot import seeds
from point_lerobot.data.recorder import recorded_seeds
from point_lerobot.experiments.grid import load, shipped_grids


def test_the_ranges_are_disjoint():
    seeds.check_ranges_disjoint()
    ranges = sorted(seeds.RANGES.values(), key=lambda r: r.start)
    assert all(a.stop <= b.start for a, b in zip(ranges, ranges[1:], strict=False))
    seeds.RANGES["overlapping"] = range(seeds.TEST.start - 5, seeds.TEST.start + 5)
    try:
        with pytest.raises(AssertionError, match="overlap"):
            seeds.check_ranges_disjoint()
    finally:
        del seeds.RANGES["overlapping"]
    assert seeds.LEROBOT_EVAL_SEED in seeds.LEROBOT_EVAL and seeds.SCRIPTED_START == seeds.COLLECTION.start


@pytest.mark.parametrize("name", shipped_grids())
def test_every_shipped_dataset_draws_its_layouts_from_the_collection_range(name):
    for d in load(name).datasets:
        span = range(d.seed, d.seed + seeds.SEED_STRIDE * d.demos)
        assert seeds.COLLECTION.start <= span.start and span.stop <= seeds.COLLECTION.stop
        for held_out in (seeds.TEST, seeds.VALIDATION, seeds.LEROBOT_EVAL):
            assert span.stop <= held_out.start or held_out.stop <= span.start


def test_distinct_tasks_get_distinct_layout_blocks():
    starts = sorted({d.seed for d in load("table1").datasets})
    assert len(starts) == 5 and all(b - a >= 1_000_000 for a, b in zip(starts, starts[1:], strict=False))


def test_the_check_fires_on_overlap_with_a_real_dataset(scripted_run):
    recorded = recorded_seeds(scripted_run["root"], "local/test")
    assert recorded and all(s in seeds.COLLECTION for s in recorded)
    test_seeds = list(range(seeds.TEST.start, seeds.TEST.start + 200))
    seeds.assert_held_out(test_seeds, recorded, seeds.TEST, "fine")
    with pytest.raises(seeds.SeedOverlapError, match="also demonstration layouts"):
        seeds.assert_held_out(test_seeds, recorded + [seeds.TEST.start + 1], seeds.TEST, "a dataset in TEST")
    with pytest.raises(seeds.SeedOverlapError, match="outside"):
        seeds.assert_held_out([*test_seeds, recorded[0]], recorded, seeds.TEST, "leak")
    with pytest.raises(seeds.SeedOverlapError, match="outside"):
        seeds.assert_held_out([seeds.LEROBOT_EVAL_SEED], [], seeds.TEST, "default eval seeds")


def test_a_dataset_may_not_leave_the_collection_range():
    with pytest.raises(ValueError, match="outside the collection range"):
        seeds.check_collection_span(seeds.KEYBOARD_START - 5000, 10, "late")
