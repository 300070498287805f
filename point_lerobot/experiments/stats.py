"""The two intervals the report gives: a t-interval of the mean over training seeds (what varies between
replicates) and the pooled episode-level Wilson interval (what the evaluation episodes alone allow)."""

import math
from dataclasses import dataclass

from scipy import stats

Z95 = 1.959963984540054


@dataclass(frozen=True)
class Interval:
    mean: float
    low: float
    high: float

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2


def t_interval(values: list[float], level: float = 0.95) -> Interval | None:
    """Mean +- t_{(1+level)/2, n-1} * s / sqrt(n) over seeds; None for fewer than two values."""
    n = len(values)
    if n < 2:
        return None
    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf((1 + level) / 2, n - 1)) * sd / math.sqrt(n)
    return Interval(mean, mean - half, mean + half)


def wilson(mean: float, n: int, z: float = Z95) -> Interval:
    """Wilson score interval for a proportion `mean` over n episodes. Exact in its assumptions for binary
    success; for a score in [0, 1] it is conservative, since such a variable's variance is at most
    mean * (1 - mean)."""
    if n == 0:
        return Interval(mean, 0.0, 1.0)
    centre = (mean + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(mean * (1 - mean) / n + z * z / (4 * n * n))
    return Interval(mean, max(0.0, centre - half), min(1.0, centre + half))
