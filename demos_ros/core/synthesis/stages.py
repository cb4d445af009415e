"""Work split into resumable stages, so that a long preparation can be spread over several ticks.

A staged job is a generator that yields (None) between its stages and returns its result;
:func:`drain` runs one through at once, :class:`StageRunner` a bounded slice of it per tick::

    graph = drain(ElevationGraph.build_stages(points, centre, z_floor, cfg))    # at once
    runner = StageRunner(stages, total=6, ticks=3)                              # over 3 ticks
    done, result = runner.advance()                                             # once per tick

Both run the same code in the same order, so the result is the same.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import accumulate
from typing import Any, Generator

__all__ = ["StageRunner", "drain"]


def drain(stages: Generator) -> Any:
    """Run a generator of stages to its end; its return value."""
    while True:
        try:
            next(stages)
        except StopIteration as done:
            return done.value


@dataclass
class StageRunner:
    """A generator of ``total`` stages (from now: ``total`` - 1 yields, then it returns)
    advanced over ``ticks`` ticks, its stages spread over them in proportion to ``shares``.

    ``shares`` (one number >= 0 per advance, default all 1) weighs how much of the job each
    tick may take: a tick that is heavy for another reason gets less, 0 for none.  The k-th
    advance ends with the first ceil(total S_k / S) stages run (S_k the sum of the first k
    shares, S of all); the last advance with a share, and the ``ticks``-th whatever the shares
    say, run it to its end, whatever ``total`` said.  Equal shares: at the k-th advance the
    first ceil(k total / ticks) stages have run.  Deterministic: a slice is a number of stages,
    not a time budget."""

    stages: Generator
    total: int                   # stages the generator runs: its yields from now + 1
    ticks: int                   # advances over which they are spread (>= 1)
    shares: tuple = ()           # per advance (1..ticks), how much of the job it may take; () = all 1
    done: int = 0                # stages run so far (that yielded)
    age: int = 0                 # advances so far

    def __post_init__(self) -> None:
        w = [float(x) for x in self.shares][:self.ticks] + [1.0] * max(0, self.ticks - len(self.shares))
        w = w if sum(w) > 0 else [1.0] * self.ticks
        self._upto = [c / sum(w) for c in accumulate(w)]         # per advance: the share of the job done by its end
        self._end = max(k + 1 for k, x in enumerate(w) if x > 0)    # the advance that runs it to its end

    def advance(self) -> tuple[bool, Any]:
        """Run this tick's slice: ``(True, result)`` once the generator has returned, else ``(False, None)``."""
        self.age += 1
        last = self.age >= self._end
        upto = self._upto[min(self.age, self.ticks) - 1]                     # S_k / S
        want = min(self.total, math.ceil(self.total * upto - 1e-9))
        while self.done < want or last:
            try:
                next(self.stages)
            except StopIteration as finished:
                return True, finished.value
            self.done += 1
        return False, None

    @property
    def finishes_next(self) -> bool:
        """Whether the next :meth:`advance` runs the job to its end."""
        return self.age + 1 >= self._end

    def close(self) -> None:
        """Drop the job (a newer one supersedes it)."""
        self.stages.close()
