"""Replay buffer of agent transitions (discriminator inputs) for the discriminators' fake batches."""

from __future__ import annotations

import torch


class ReplayBuffer:
    """Fixed-capacity ring buffer of rows (N, size); the oldest rows are overwritten first."""

    def __init__(self, capacity: int, size: int, dtype: torch.dtype = torch.float32):
        self.capacity = capacity
        self.data = torch.zeros(capacity, size, dtype=dtype)
        self.ptr = 0
        self.count = 0

    def __len__(self) -> int:
        return self.count

    def add(self, rows: torch.Tensor) -> None:
        rows = rows.detach().to(self.data.dtype).cpu().reshape(-1, self.data.shape[1])
        if rows.shape[0] > self.capacity:
            rows = rows[-self.capacity :]
        n = rows.shape[0]
        end = self.ptr + n
        if end <= self.capacity:
            self.data[self.ptr : end] = rows
        else:
            first = self.capacity - self.ptr
            self.data[self.ptr :] = rows[:first]
            self.data[: n - first] = rows[first:]
        self.ptr = end % self.capacity
        self.count = min(self.capacity, self.count + n)

    def sample(self, n: int, generator: torch.Generator) -> torch.Tensor:
        if self.count == 0:
            raise RuntimeError("sample from an empty replay buffer")
        idx = torch.randint(0, self.count, (n,), generator=generator)
        return self.data[idx]

    def state_dict(self) -> dict:
        return {"data": self.data[: self.count].clone(), "ptr": self.ptr, "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        count = state["count"]
        if state["data"].shape[1] != self.data.shape[1] or count > self.capacity:
            raise ValueError(
                f"replay state has rows of {state['data'].shape[1]} and {count} rows; "
                f"this buffer holds rows of {self.data.shape[1]}, capacity {self.capacity}"
            )
        self.data[:count] = state["data"]
        self.ptr = state["ptr"]
        self.count = count
