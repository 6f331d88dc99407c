"""Arithmetic on entries, recorded once and replayed over many samples.

An entry is a constant (a float) or a symbol: a quantity with one value per sample, a
register of its tape, possibly negated. Running a computation on entries folds what the
constants decide (a product with 0.0 vanishes, with 1.0 is its other factor, constants
combine, a sign moves into the next sum as a difference) and records only the operations
left on registers, in order, as a `Program`. Replaying the program on arrays (S,) does those
operations alone, so a formula written for the general case costs, per sample, what its
non-trivial terms cost.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class Symbol:
    """A quantity with one value per sample: register `index` of its tape, negated or not."""

    __slots__ = ("index", "negated", "tape")

    def __init__(self, tape: Tape, index: int, negated: bool = False) -> None:
        self.tape, self.index, self.negated = tape, index, negated

    def __neg__(self) -> Symbol:
        return Symbol(self.tape, self.index, not self.negated)


#: A constant or a symbol.
Entry = float | Symbol

#: An operation of a program: (numpy function, output register, first and second operand
#: (a register or a constant), registers no later step reads).
Step = tuple[Callable[..., Any], int, int | float, int | float, tuple[int, ...]]


@dataclass
class Tape:
    """The operations recorded so far, on `inputs` input registers."""

    inputs: int
    steps: list[tuple[Callable[..., Any], int, int | float, int | float]] = field(
        default_factory=list)

    def __post_init__(self) -> None:
        self.size = self.inputs
        self._made: dict[tuple[Any, ...], int] = {}  # each operation recorded once

    def symbols(self) -> list[Symbol]:
        """The input symbols, in register order."""
        return [Symbol(self, i) for i in range(self.inputs)]

    def record(self, fn: Callable[..., Any], a: int | float, b: int | float,
               negated: bool = False) -> Symbol:
        """The symbol of ``fn(a, b)`` (registers or constants), negated if asked; an operation
        recorded before (sums and products in either order) gives its register again."""
        operands = [(type(x) is int, x) for x in (a, b)]  # a register is never a constant
        if fn is np.add or fn is np.multiply:
            operands.sort()
        key = (fn, *operands)
        found = self._made.get(key)
        if found is None:
            found = self._made[key] = self.size
            self.size += 1
            self.steps.append((fn, found, a, b))
        return Symbol(self, found, negated)

    def program(self, outputs: Any) -> Program:
        """The program computing `outputs` (nested lists of entries) from the inputs; steps
        whose results nothing reads are left out."""
        outputs = self._signs_applied(outputs, {})
        wanted = {e.index for e in _flatten(outputs) if isinstance(e, Symbol)}
        needed = set(wanted)
        kept = []
        for fn, out, a, b in reversed(self.steps):
            if out in needed:
                kept.append((fn, out, a, b))
                needed.update(x for x in (a, b) if type(x) is int)
        kept.reverse()
        last: dict[int, int] = {}
        for k, (_, _, a, b) in enumerate(kept):
            for x in (a, b):
                if type(x) is int:
                    last[x] = k
        dead: list[list[int]] = [[] for _ in kept]
        for register, k in last.items():
            if register not in wanted:
                dead[k].append(register)
        steps = [(fn, out, a, b, tuple(d)) for (fn, out, a, b), d in zip(kept, dead,
                                                                          strict=True)]
        return Program(self.inputs, self.size, steps, _registers(outputs))

    def _signs_applied(self, nested: Any, done: dict[int, Symbol]) -> Any:
        """`nested` with every negated symbol replaced by a register holding its value."""
        if isinstance(nested, (list, tuple)):
            return [self._signs_applied(item, done) for item in nested]
        if isinstance(nested, Symbol) and nested.negated:
            if nested.index not in done:
                done[nested.index] = self.record(np.subtract, 0.0, nested.index)
            return done[nested.index]
        return nested


def _flatten(nested: Any) -> list[Any]:
    if isinstance(nested, (list, tuple)):
        return [e for item in nested for e in _flatten(item)]
    return [nested]


def _registers(nested: Any) -> Any:
    if isinstance(nested, (list, tuple)):
        return [_registers(item) for item in nested]
    return nested.index if isinstance(nested, Symbol) else float(nested)


@dataclass(frozen=True)
class Program:
    """Recorded operations: `run` replays them on one array per input."""

    inputs: int
    size: int
    steps: list[Step]
    outputs: Any  # nested lists of registers (int) and constants (float)

    def run(self, values: Sequence[np.ndarray]) -> list[Any]:
        """The outputs, nested as recorded: arrays (S,) and constants (float)."""
        if len(values) != self.inputs:
            raise ValueError(f"the program takes {self.inputs} inputs, got {len(values)}")
        regs: list[Any] = [*values, *([None] * (self.size - self.inputs))]
        for fn, out, a, b, dead in self.steps:
            regs[out] = fn(regs[a] if type(a) is int else a, regs[b] if type(b) is int else b)
            for register in dead:
                regs[register] = None
        return _values(self.outputs, regs)


def _values(nested: Any, regs: list[Any]) -> Any:
    if isinstance(nested, list):
        return [_values(item, regs) for item in nested]
    return regs[nested] if type(nested) is int else nested


def is_zero(x: Entry) -> bool:
    return type(x) is float and x == 0.0


def mul(a: Entry, b: Entry) -> Entry:
    """``a * b``; exact zeros and ones of a constant factor are folded, signs carried."""
    if is_zero(a) or is_zero(b):
        return 0.0
    if isinstance(a, Symbol) and isinstance(b, Symbol):
        return a.tape.record(np.multiply, a.index, b.index, a.negated != b.negated)
    if isinstance(a, Symbol):
        return _times_constant(a, b)
    if isinstance(b, Symbol):
        return _times_constant(b, a)
    return a * b


def _times_constant(x: Symbol, factor: Entry) -> Symbol:
    """``x * factor`` for a constant factor: its sign carried, a unit factor folded."""
    assert not isinstance(factor, Symbol)
    negated = x.negated != (factor < 0)
    if abs(factor) == 1.0:
        return Symbol(x.tape, x.index, negated)
    return x.tape.record(np.multiply, x.index, abs(factor), negated)


def add(a: Entry, b: Entry) -> Entry:
    """``a + b``; an exact zero term is dropped, a negated term makes a difference."""
    if is_zero(a):
        return b
    if is_zero(b):
        return a
    if not isinstance(a, Symbol) and not isinstance(b, Symbol):
        return float(a) + float(b)
    if not isinstance(a, Symbol):
        a, b = b, a
    assert isinstance(a, Symbol)
    tape = a.tape
    if not isinstance(b, Symbol):  # a register and a constant
        if a.negated:  # c - x
            return tape.record(np.subtract, float(b), a.index)
        return tape.record(np.add, a.index, float(b))
    if a.negated and b.negated:  # -(x + y)
        return tape.record(np.add, a.index, b.index, negated=True)
    if a.negated:  # y - x
        return tape.record(np.subtract, b.index, a.index)
    if b.negated:  # x - y
        return tape.record(np.subtract, a.index, b.index)
    return tape.record(np.add, a.index, b.index)


def sub(a: Entry, b: Entry) -> Entry:
    """``a - b``."""
    return add(a, -b)


Vector = list[Entry]
Matrix = list[list[Entry]]


def dot(row: Sequence[Entry], col: Sequence[Entry]) -> Entry:
    """Sum over c of ``row[c] * col[c]``, the terms in order."""
    out: Entry = 0.0
    for x, y in zip(row, col, strict=True):
        out = add(out, mul(x, y))
    return out


def plus(a: Vector, b: Vector) -> Vector:
    return [add(x, y) for x, y in zip(a, b, strict=True)]


def minus(a: Vector, b: Vector) -> Vector:
    return [sub(x, y) for x, y in zip(a, b, strict=True)]


def scaled(a: Vector, factor: Entry) -> Vector:
    return [mul(x, factor) for x in a]


def cross(a: Vector, b: Vector) -> Vector:
    """``a x b``."""
    return [sub(mul(a[1], b[2]), mul(a[2], b[1])), sub(mul(a[2], b[0]), mul(a[0], b[2])),
            sub(mul(a[0], b[1]), mul(a[1], b[0]))]


def rotate(rot: Sequence[Sequence[Entry]], v: Sequence[Entry]) -> Vector:
    """``rot @ v``."""
    return [dot(row, v) for row in rot]


def rotate_back(rot: Sequence[Sequence[Entry]], v: Sequence[Entry]) -> Vector:
    """``rot.T @ v``."""
    return [dot([rot[0][b], rot[1][b], rot[2][b]], v) for b in range(3)]


def times(rot: Sequence[Sequence[Entry]], mat: Sequence[Sequence[Entry]]) -> Matrix:
    """``rot @ mat`` of two 3 x 3 matrices."""
    return [[dot(row, [mat[0][b], mat[1][b], mat[2][b]]) for b in range(3)] for row in rot]
