"""Every layout-seed range the project uses, in one place, so that evaluation layouts are held out by
construction: demonstrations, LeRobot's default evaluation, validation and test never share a seed.

LeRobot seeds evaluation episode i with `--seed + i` (lerobot-eval and the in-training eval both default
to 1000). The scripted collector gives episode slot i the seeds `seed + SEED_STRIDE * i + attempt`; the
keyboard collector starts at KEYBOARD_START. The experiment engine draws its datasets from COLLECTION,
chooses checkpoints on VALIDATION and reports on TEST.
"""

from collections.abc import Iterable

LEROBOT_EVAL_SEED = 1000
"""lerobot-eval's and lerobot-train's default `--seed`: evaluation episode i is reset with 1000 + i."""
LEROBOT_EVAL = range(LEROBOT_EVAL_SEED, 100_000)
"""Reserved for LeRobot's default evaluation (and `--env.layout_seeds`, which maps 1000 + i to a list)."""
SCRIPTED_START = 100_000
"""`collect.scripted`'s default `--seed`; it refuses anything lower."""
SEED_STRIDE = 1000
"""Seeds per scripted episode slot: slot i tries seed + 1000 i, + 1, ... until the expert succeeds."""
KEYBOARD_START = 10_000_000
"""The keyboard collector's first layout seed; it continues upwards."""
COLLECTION = range(SCRIPTED_START, KEYBOARD_START)
"""Where the experiment engine's scripted datasets draw their layouts."""
KEYBOARD = range(KEYBOARD_START, 100_000_000)
"""Keyboard layouts (one seed per kept or discarded episode: 90 million is more than anyone records)."""
VALIDATION = range(900_000_000, 901_000_000)
"""Checkpoint choice (`checkpoint = "best-val"`): never a test, collection or default-eval seed."""
TEST = range(1_000_000_000, 1_001_000_000)
"""The held-out layouts every reported result is measured on. Below 2**31, so every RNG accepts it."""

RANGES = {
    "LeRobot's default evaluation": LEROBOT_EVAL,
    "scripted collection": COLLECTION,
    "keyboard collection": KEYBOARD,
    "validation": VALIDATION,
    "test": TEST,
}


def _overlap(a: range, b: range) -> bool:
    return max(a.start, b.start) < min(a.stop, b.stop)


def check_ranges_disjoint() -> None:
    """Internal invariant: no two ranges of RANGES meet."""
    names = list(RANGES)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not _overlap(RANGES[a], RANGES[b]), f"seed ranges {a} and {b} overlap"


check_ranges_disjoint()


class SeedOverlapError(AssertionError):
    """Evaluation layouts met demonstration layouts: the result would not measure generalisation."""


def assert_held_out(
    eval_seeds: Iterable[int], collection_seeds: Iterable[int], allowed: range, what: str
) -> None:
    """Fails when an evaluated seed lies outside `allowed` (TEST or VALIDATION) or was used by a dataset
    (its recorded `episode_seed`s)."""
    evaluated = set(eval_seeds)
    outside = sorted(s for s in evaluated if s not in allowed)
    if outside:
        raise SeedOverlapError(f"{what}: seeds {outside[:5]} are outside {allowed}")
    shared = sorted(evaluated & set(collection_seeds))
    if shared:
        raise SeedOverlapError(f"{what}: seeds {shared[:5]} are also demonstration layouts")


def check_collection_span(first_seed: int, episodes: int, what: str) -> None:
    """A scripted dataset of `episodes` slots from `first_seed` must stay inside COLLECTION."""
    last = first_seed + SEED_STRIDE * episodes
    if first_seed < COLLECTION.start or last > COLLECTION.stop:
        raise ValueError(
            f"{what}: {episodes} episodes from seed {first_seed} span up to {last}, outside the collection "
            f"range {COLLECTION.start}-{COLLECTION.stop - 1}"
        )


EVALUATION = {"LeRobot's default evaluation": LEROBOT_EVAL, "validation": VALIDATION, "test": TEST}


def check_demo_seeds(first: int, stop: int, flag: str = "--seed") -> None:
    """Demonstration layouts [first, stop) never meet a range kept for evaluation; raises ValueError."""
    if first < SCRIPTED_START:
        raise ValueError(
            f"{flag} must be >= {SCRIPTED_START}: seeds {LEROBOT_EVAL.start}-{LEROBOT_EVAL.stop - 1} are "
            f"kept for evaluation (lerobot-eval seeds episode i with {LEROBOT_EVAL_SEED} + i). Got {first}."
        )
    for name, kept in EVALUATION.items():
        if _overlap(range(first, stop), kept):
            raise ValueError(
                f"{flag} {first}: demonstration layouts up to {stop - 1} would reach the {name} layouts "
                f"({kept.start}-{kept.stop - 1}); pick a --seed outside them"
            )
