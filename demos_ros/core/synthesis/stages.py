"""Work split into resumable stages, so that a long preparation can be spread over several ticks.

A staged job is a generator that yields (None) between its stages and returns its result;
:func:`drain` runs one through at once, :class:`StageRunner` a bounded slice of it per tick::

    graph = drain(ElevationGraph.build_stages(points, centre, z_floor, cfg))    # at once
    runner = StageRunner(stages, total=6, ticks=3)                              # over 3 ticks
    done, result = runner.advance()                                             # once per tick

Both run the same code in the same order, so the result is the same.
"""
from __future__ import annotations

from dataclasses import dataclass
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
    advanced over ``ticks`` ticks: at the k-th :meth:`advance` (k = 1, 2, ...) the first
    ceil(k total / ticks) stages have run, and at the ``ticks``-th it runs to its end, whatever
    ``total`` said.  Deterministic: a slice is a number of stages, not a time budget."""

    stages: Generator
    total: int                   # stages the generator runs: its yields from now + 1
    ticks: int                   # advances over which they are spread (>= 1)
    done: int = 0                # stages run so far (that yielded)
    age: int = 0                 # advances so far

    def advance(self) -> tuple[bool, Any]:
        """Run this tick's slice: ``(True, result)`` once the generator has returned, else ``(False, None)``."""
        self.age += 1
        want = min(self.total, -(-self.age * self.total // self.ticks))        # ceil(age total / ticks)
        while self.done < want or self.age >= self.ticks:
            try:
                next(self.stages)
            except StopIteration as finished:
                return True, finished.value
            self.done += 1
        return False, None

    @property
    def finishes_next(self) -> bool:
        """Whether the next :meth:`advance` runs the job to its end."""
        return self.age + 1 >= self.ticks

    def close(self) -> None:
        """Drop the job (a newer one supersedes it)."""
        self.stages.close()
