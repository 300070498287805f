"""Per-frame results keyed by the batch's dataset `index`: POINT's target maps (valid until the next
target copy) and OREO's code maps (fixed once its VQ-VAE is pre-trained), computed once per frame."""

import torch
from torch import Tensor


class IndexCache:
    """Rows (capacity, *shape) of `dtype` by dataset frame index, each valid once stored until `clear`."""

    def __init__(self, dtype: torch.dtype = torch.float32) -> None:
        self.dtype = dtype
        self.rows: Tensor | None = None  # (capacity, *shape)
        self.valid: Tensor | None = None  # (capacity,) bool

    def lookup(self, index: Tensor, shape: tuple[int, ...]) -> tuple[Tensor, Tensor]:
        """-> (rows (B, *shape), hit mask (B,)); rows that missed hold garbage."""
        needed = int(index.max()) + 1
        if self.rows is None or self.rows.shape[0] < needed:
            capacity = max(needed, 2 * (0 if self.rows is None else self.rows.shape[0]))
            rows = torch.zeros(capacity, *shape, dtype=self.dtype, device=index.device)
            valid = torch.zeros(capacity, dtype=torch.bool, device=index.device)
            if self.rows is not None:
                rows[: self.rows.shape[0]] = self.rows
                valid[: self.valid.shape[0]] = self.valid
            self.rows, self.valid = rows, valid
        return self.rows[index], self.valid[index]

    def store(self, index: Tensor, rows: Tensor) -> None:
        self.rows[index] = rows.to(self.dtype)
        self.valid[index] = True

    def clear(self) -> None:
        if self.valid is not None:
            self.valid.zero_()
