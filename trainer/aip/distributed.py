"""Training on several processes (torchrun): which process this is, and the collective steps the
agents take so that N processes train as one.

    torchrun --nproc_per_node=N trainer/train.py --config trainer/configs/<name>.toml

torchrun starts N copies of train.py with RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and
MASTER_PORT set; without them a run is one process (`SINGLE`), for which every step here is the
identity, so that a single-process run computes exactly what it computes without this module.

What each rank holds (docs/trainer.md, "Training on GPUs"):
- its own arena copies, seed (run.seed + rank) and random generators: its own rollouts;
- the same networks, optimisers, normalisers and discriminator replay buffers as every other
  rank: gradients are combined before each optimiser step, statistics are computed over the
  union of the ranks' rows, and every rank's new replay rows go into every rank's buffer.
Gradients are all-reduced by hand rather than through DistributedDataParallel: the updates step
each fighter's actor and the critic separately, and the discriminators' gradient penalty
differentiates twice, which DDP's hooks do not serve.

CPU tensors travel over gloo and CUDA tensors over NCCL (one process group with both, so that a
run on the CPU of a GPU machine works too); every rank of a run uses the same run.device.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import torch
import torch.distributed as dist
from torch import nn

# the variables torchrun sets for every process it starts
TORCHRUN_VARIABLES = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")


class _RankZeroFailed(SystemExit):
    """Ends the other ranks quietly, with status 2, when rank 0 failed in `Ranks.from_main`
    (rank 0 reports the error, once)."""


@dataclass(frozen=True)
class Ranks:
    """This process's place among the run's processes, and the collectives over all of them."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        """Rank 0: the one that reads the run folder, writes it and prints."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    # --- setting up ---------------------------------------------------------------------------

    @staticmethod
    def start() -> Ranks:
        """The ranks of this run: SINGLE without torchrun's variables, else the process group
        joined (gloo for CPU tensors, and NCCL for CUDA tensors where CUDA is present)."""
        if "WORLD_SIZE" not in os.environ:
            return SINGLE
        missing = [v for v in TORCHRUN_VARIABLES if v not in os.environ]
        if missing:
            raise RuntimeError(
                f"WORLD_SIZE is set but {', '.join(missing)} not: start several processes with torchrun"
            )
        ranks = Ranks(int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"]), int(os.environ["LOCAL_RANK"]))
        if ranks.world_size == 1:
            return SINGLE
        if torch.cuda.is_available():
            if ranks.local_rank < torch.cuda.device_count():
                torch.cuda.set_device(ranks.local_rank)
            dist.init_process_group("cpu:gloo,cuda:nccl")
        else:
            dist.init_process_group("gloo")
        return ranks

    def close(self) -> None:
        if self.distributed and dist.is_initialized():
            # every rank reaches the end first: a rank tearing gloo down while another still
            # talks to it aborts that one ("terminate called without an active exception")
            dist.barrier()
            dist.destroy_process_group()

    # --- objects (setting up, checkpoints) ---------------------------------------------------

    def from_main(self, fn: Callable):
        """fn() run on rank 0 and its result handed to every rank; an error in it is raised on
        rank 0 and ends the other ranks quietly (rank 0 reports it, once)."""
        if not self.distributed:
            return fn()
        result, error = None, None
        if self.is_main:
            try:
                result = fn()
            except Exception as e:  # handed on, then raised here as it was
                error = e
        box = [(result, error is not None)]
        dist.broadcast_object_list(box, src=0)
        if error is not None:
            raise error
        result, failed = box[0]
        if failed:
            raise _RankZeroFailed(2)
        return result

    def gather_object(self, obj) -> list | None:
        """Every rank's obj, in rank order, on rank 0 (None on the others)."""
        if not self.distributed:
            return [obj]
        out = [None] * self.world_size if self.is_main else None
        dist.gather_object(obj, out, dst=0)
        return out

    def broadcast_modules(self, modules: Iterable[nn.Module]) -> None:
        """Rank 0's weights and buffers into every rank's copy of the modules."""
        if not self.distributed:
            return
        with torch.no_grad():
            for module in modules:
                for t in module.state_dict().values():  # they share storage with the module
                    dist.broadcast(t, src=0)

    # --- numbers -----------------------------------------------------------------------------

    def _reduce(self, t: torch.Tensor, op) -> torch.Tensor:
        dist.all_reduce(t, op=op)  # small CPU tensors: over gloo
        return t

    def max_int(self, value: int) -> int:
        if not self.distributed:
            return value
        return int(self._reduce(torch.tensor([value], dtype=torch.int64), dist.ReduceOp.MAX))

    def min_int(self, value: int) -> int:
        if not self.distributed:
            return value
        return int(self._reduce(torch.tensor([value], dtype=torch.int64), dist.ReduceOp.MIN))

    def sum_(self, *tensors: torch.Tensor) -> None:
        """Each tensor replaced, in place, by its sum over the ranks."""
        if self.distributed:
            for t in tensors:
                dist.all_reduce(t)

    def cuda_device(self) -> torch.device:
        """This rank's GPU: its local rank's (one process, the current one)."""
        if not self.distributed:
            return torch.device("cuda")
        count = torch.cuda.device_count()
        if self.local_rank >= count:
            raise RuntimeError(
                f"run.device is CUDA on local rank {self.local_rank} but this machine has {count} "
                f"GPU(s): start at most {count} processes per machine (torchrun --nproc_per_node)"
            )
        return torch.device("cuda", self.local_rank)

    # --- rows, statistics and gradients ---------------------------------------------------------

    def gather_rows(self, x: torch.Tensor) -> torch.Tensor:
        """Every rank's rows (n_k, ...) concatenated in rank order, on every rank."""
        if not self.distributed:
            return x
        counts = [torch.zeros(1, dtype=torch.int64, device=x.device) for _ in range(self.world_size)]
        dist.all_gather(counts, torch.tensor([x.shape[0]], dtype=torch.int64, device=x.device))
        counts = [int(c) for c in counts]
        padded = x.new_zeros((max(counts),) + x.shape[1:])
        padded[: x.shape[0]] = x
        parts = [torch.empty_like(padded) for _ in range(self.world_size)]
        dist.all_gather(parts, padded.contiguous())
        return torch.cat([p[:n] for p, n in zip(parts, counts)])

    def moments(self, x: torch.Tensor) -> tuple[int, torch.Tensor | None, torch.Tensor | None]:
        """(count, mean, population variance) per column of the rows of x (n, size) of all
        ranks together; (0, None, None) when there are none. Two passes (the mean first, then
        the squared deviations from it), so that the result is the one the union gives."""
        if not self.distributed:
            n = x.shape[0]
            if n == 0:
                return 0, None, None
            return n, x.mean(0), x.var(0, unbiased=False)
        head = torch.cat([x.new_tensor([x.shape[0]]), x.sum(0)])
        dist.all_reduce(head)
        n = int(head[0])
        if n == 0:
            return 0, None, None
        mean = head[1:] / n
        m2 = ((x - mean) ** 2).sum(0)
        dist.all_reduce(m2)
        return n, mean, m2 / n

    def row_means(self, *xs: torch.Tensor) -> list[torch.Tensor]:
        """The column means of each of xs (n, size), over the union of the ranks' rows."""
        if not self.distributed:
            return [x.mean(0) for x in xs]
        n = xs[0].new_tensor([xs[0].shape[0]])
        sums = [x.sum(0) for x in xs]
        self.sum_(n, *sums)
        return [s / n for s in sums]

    def share(self, count: torch.Tensor) -> torch.Tensor | float:
        """The factor on a rank's mean loss over its `count` rows that makes the average of the
        ranks' gradients the gradient of the mean over all ranks' rows: world_size * count /
        total (1 on one process, and wherever the ranks hold as many rows each)."""
        if not self.distributed:
            return 1.0
        total = count.detach().float().reshape(1).clone()
        dist.all_reduce(total)
        return self.world_size * count.detach().float() / total.clamp(min=1.0)

    def average_grads(self, module: nn.Module) -> None:
        """Each parameter's gradient replaced by its mean over the ranks (one all-reduce); a
        parameter without a gradient counts as zero."""
        if not self.distributed:
            return
        params = [p for p in module.parameters() if p.requires_grad]
        flat = torch.cat([(p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1) for p in params])
        dist.all_reduce(flat)
        flat /= self.world_size
        for p, g in zip(params, flat.split([p.numel() for p in params])):
            p.grad = g.view_as(p)


SINGLE = Ranks()
"""A run of one process: every collective is the identity."""
