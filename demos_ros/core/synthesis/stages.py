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
    advanced over ``ticks`` ticks, its stages spread evenly over the ``free`` ones among them.

    ``busy`` names the advances (1-based) that should run no stage (ticks expected to be heavy
    for another reason); the others are free.  With f free advances, the r-th free one ends with
    the first ceil(r total / f) stages run and a busy one runs none; the last free advance, and
    the ``ticks``-th whatever ``busy`` says, run it to its end, whatever ``total`` said.  With no
    busy advance: at the k-th advance the first ceil(k total / ticks) stages have run.
    Deterministic: a slice is a number of stages, not a time budget."""

    stages: Generator
    total: int                   # stages the generator runs: its yields from now + 1
    ticks: int                   # advances over which they are spread (>= 1)
    busy: frozenset = frozenset()   # advances (1..ticks) that run no stage unless the job is due
    done: int = 0                # stages run so far (that yielded)
    age: int = 0                 # advances so far

    def _free(self) -> list[int]:
        free = [k for k in range(1, self.ticks + 1) if k not in self.busy]
        return free or list(range(1, self.ticks + 1))

    def advance(self) -> tuple[bool, Any]:
        """Run this tick's slice: ``(True, result)`` once the generator has returned, else ``(False, None)``."""
        self.age += 1
        free = self._free()
        rank = sum(1 for k in free if k <= self.age)                               # free advances so far
        last = self.age >= self.ticks or self.age >= free[-1]
        want = min(self.total, -(-rank * self.total // len(free)))                # ceil(rank total / f)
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
        return self.age + 1 >= min(self.ticks, self._free()[-1])

    def close(self) -> None:
        """Drop the job (a newer one supersedes it)."""
        self.stages.close()
