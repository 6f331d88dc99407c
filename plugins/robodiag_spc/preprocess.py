"""The 19 SPC channels of paper 001 (§3.1.1) and their shift/scale normalisation."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_spc.vibration import band_rms, check_nyquist, check_vibration

VELOCITY_SOURCES = ("from_angles", "channels")
#: Cycles per chunk in `SpcChannels.chunks` (8 x 2411 samples x 19 channels: 2.9 MB).
CHUNK_CYCLES = 8


def _difference(out: np.ndarray, cols: slice) -> None:
    """Replace columns `cols` of cycles `out` (cycles, samples, channels) by their difference
    over t±1, all cycles at once.

    Interior: H(t+1) − H(t−1), one subtraction over the flat cycles (contiguous), the rows that
    straddle two cycles then overwritten by the ends: 2·(H(1) − H(0)) and 2·(H(−1) − H(−2)).
    """
    if not out.flags.c_contiguous:
        work = np.ascontiguousarray(out)
        _difference(work, cols)
        out[...] = work
        return
    width = out.shape[-1]
    first = 2.0 * (out[:, 1, cols] - out[:, 0, cols])
    last = 2.0 * (out[:, -1, cols] - out[:, -2, cols])
    flat = out.reshape(-1)
    inner = flat[2 * width :] - flat[: flat.size - 2 * width]
    out.reshape(-1, width)[1:-1, cols] = inner.reshape(-1, width)[:, cols]
    out[:, 0, cols] = first
    out[:, -1, cols] = last


#: Cost of one more product in `product_blocks`, in multiply-adds per sample.
BLOCK_OVERHEAD = 32


def product_blocks(w: np.ndarray) -> tuple[tuple[slice, slice], ...]:
    """(raw rows, output columns) blocks that hold every non-zero of `w`, at the least cost.

    ``x @ w`` is then the products ``x[:, rows] @ w[rows, cols]`` of the blocks, each written
    into its columns: the terms left out are exact zeros, so the result is the same, for fewer
    multiply-adds (the q, tau and accelerometer channels read disjoint raw channels). The
    columns are split into consecutive runs, each costing its rows x columns plus
    `BLOCK_OVERHEAD`, at the least total cost. A run with no non-zero gets empty rows.
    """
    n_rows, n_cols = w.shape
    nonzero = w != 0
    some = nonzero.any(axis=0)
    lo = np.where(some, nonzero.argmax(axis=0), n_rows).tolist()  # first row read, per column
    hi = np.where(some, n_rows - nonzero[::-1].argmax(axis=0), 0).tolist()  # past the last
    best, cut = [0] * (n_cols + 1), [0] * (n_cols + 1)
    for stop in range(1, n_cols + 1):  # a few dozen columns: plain integers
        first, end = n_rows, 0
        best[stop] = -1
        for start in range(stop - 1, -1, -1):
            first, end = min(first, lo[start]), max(end, hi[start])
            cost = best[start] + max(end - first, 0) * (stop - start) + BLOCK_OVERHEAD
            if best[stop] < 0 or cost < best[stop]:
                best[stop], cut[stop] = cost, start
    blocks = []
    stop = n_cols
    while stop > 0:
        start = cut[stop]
        first, end = min(lo[start:stop]), max(hi[start:stop])
        blocks.append((slice(first, max(end, first)), slice(start, stop)))
        stop = start
    return tuple(reversed(blocks))


def _product(x: np.ndarray, w: np.ndarray, blocks: tuple[tuple[slice, slice], ...],
             out: np.ndarray) -> None:
    """``out = x @ w`` (2-D) as the products of `blocks` (see `product_blocks`)."""
    for rows, cols in blocks:
        if rows.stop > rows.start:
            np.matmul(x[:, rows], w[rows, cols], out=out[:, cols])
        else:
            out[:, cols] = 0.0


def _mix_cycle(rec: Recording, cyc: int, w: np.ndarray, used: np.ndarray,
               part: np.ndarray) -> None:
    """``part = cycle @ w`` for one cycle; NaN/inf in unused channels ignored, else DataError."""
    cycle = np.asarray(rec.data[cyc], dtype=np.float64)  # one cycle at a time
    with np.errstate(invalid="ignore", over="ignore"):
        np.matmul(cycle, w, out=part)
        finite = np.isfinite(part.sum())  # False on NaN/inf anywhere (or overflow)
    if finite:
        return
    with np.errstate(invalid="ignore", over="ignore"):  # unused channels aside
        np.matmul(cycle[:, used], w[used], out=part)
    if not np.isfinite(part).all():
        check_finite(rec, [rec.channel_names[i] for i in used])
        raise DataError(
            f"{rec.meta.get('source', 'recording')}: cycle {cyc} overflows in the SPC "
            "channels (values near the float64 limit); check the units"
        )


def _mix_cycles(rec: Recording, picked: range, w: np.ndarray, used: np.ndarray,
                out: np.ndarray, blocks: tuple[tuple[slice, slice], ...] | None = None) -> None:
    """``out = cycles @ w`` for the cycles `picked`, in one product per block of `w` (BLAS
    calls, not one per cycle; `blocks` from `product_blocks`, one block by default); on a
    non-finite result, cycle by cycle for the error (`_mix_cycle`)."""
    if len(picked) == 0:
        return
    if not out.flags.c_contiguous:
        for part, cyc in zip(out, picked, strict=True):
            _mix_cycle(rec, cyc, w, used, part)
        return
    if picked.step == 1:
        raw = np.asarray(rec.data[picked.start : picked.stop], dtype=np.float64)
    else:
        raw = np.asarray(rec.data[list(picked)], dtype=np.float64)
    flat = out.reshape(-1, out.shape[-1])  # out is contiguous: a view, written in place
    with np.errstate(invalid="ignore", over="ignore"):
        _product(raw.reshape(-1, raw.shape[-1]), w,
                 ((slice(0, w.shape[0]), slice(0, w.shape[1])),) if blocks is None else blocks,
                 flat)
        finite = np.isfinite(flat.sum())
    if not finite:
        for part, cyc in zip(out, picked, strict=True):
            _mix_cycle(rec, cyc, w, used, part)


@dataclass(frozen=True)
class _Mixing:
    """The affine map of `SpcChannels._errors`: raw @ w + offset, then the velocity differences
    of columns `qd` (when `grad`); `used` the raw channels it reads, `blocks` the products of
    w (`product_blocks`), `shift`/`scale` those of the channels."""

    w: np.ndarray
    offset: np.ndarray
    used: np.ndarray
    blocks: tuple[tuple[slice, slice], ...]
    grad: bool
    qd: slice
    scale: np.ndarray
    shift: np.ndarray


def check_finite(rec: Recording, names: list[str]) -> None:
    """DataError naming the first channel of `names` with NaN/inf values."""
    cols = [rec.index(n) for n in names]
    finite = np.isfinite(rec.data[:, :, cols])
    if finite.all():
        return
    bad = ~finite
    per_channel = bad.sum(axis=(0, 1))
    col = int(np.argmax(per_channel > 0))
    cyc, smp = np.argwhere(bad[:, :, col])[0]
    raise DataError(
        f"{rec.meta.get('source', 'recording')}: channel '{names[col]}' has "
        f"{int(per_channel[col])} NaN/inf values (first at cycle {cyc}, sample {smp}); "
        "clean the data or drop those cycles"
    )


@component("preprocess", "spc_channels")
class SpcChannels:
    """q_err, qd_err, tau_err per joint plus accelerometers, shifted and scaled on normal data.

    q_err = q_cmd − q_fb; qd_err = d(q_err)/dt from the angles (``velocity: from_angles``) or
    qd_cmd − qd_fb (``velocity: channels``); tau_err = tau_ref − tau_fb with tau_ref the
    per-sample mean of tau_fb over the normal reference cycles; accelerometer channels as they
    are. With ``vibration`` set, one more channel per accelerometer, ``vib_<name>``: the
    rolling RMS of its band-passed signal (see `robodiag_spc.vibration.band_rms`). Shift and
    scale are the mean and standard deviation of each channel over all normal samples.

    Args:
        joints: 1-based joints to use; None: every joint with a q_cmd channel; []: none
            (an accelerometer-only chart).
        velocity: ``from_angles`` or ``channels``.
        acc: include the accelerometer (kind ``acc``) channels.
        vibration: None (paper 001's channels) or ``{band_hz: [low, high], window: samples,
            order: 4}``: add the band RMS channel of every accelerometer (needs ``acc``).
    """

    def __init__(
        self, joints: list | None = None, velocity: str = "from_angles", acc: bool = True,
        vibration: dict | None = None,
    ) -> None:
        self.joints = joints
        self.velocity = velocity
        self.acc = acc
        self.vibration = vibration
        self._vibration = check_vibration(vibration)
        if self._vibration is not None and not acc:
            raise ConfigError(
                "preprocess.vibration is computed from the accelerometer channels; set "
                "preprocess.acc=true or vibration=null"
            )
        if velocity not in VELOCITY_SOURCES:
            raise ConfigError(
                f"preprocess.velocity: '{velocity}' is not one of {', '.join(VELOCITY_SOURCES)}"
            )
        if joints is not None and not all(
            isinstance(j, int) and not isinstance(j, bool) and j >= 1 for j in joints
        ):
            raise ConfigError(f"preprocess.joints: {joints!r} must be 1-based joint numbers")
        if joints == [] and not acc:
            raise ConfigError("preprocess: joints [] and acc false leave no channel; select some")

    # ------------------------------------------------------------------ channels
    def _joints(self, rec: Recording) -> list[int]:
        if self.joints is not None:
            return sorted(set(self.joints))
        found = sorted({c.joint for c in rec.of_kind("q_cmd") if c.joint is not None})
        if not found:
            raise DataError(
                f"{rec.meta.get('source', 'recording')}: no q_cmd_<i> channels; the SPC "
                "channels need q_cmd_i, q_fb_i and tau_fb_i per joint"
            )
        return found

    def _input_names(self, joints: list[int], acc_names: list[str]) -> list[str]:
        names = []
        for j in joints:
            names += [f"q_cmd_{j}", f"q_fb_{j}"]
            if self.velocity == "channels":
                names += [f"qd_cmd_{j}", f"qd_fb_{j}"]
            names.append(f"tau_fb_{j}")
        return names + acc_names

    def _check_inputs(self, rec: Recording, names: list[str]) -> None:
        have = set(rec.channel_names)
        missing = [n for n in names if n not in have]
        if missing:
            raise DataError(
                f"{rec.meta.get('source', 'recording')} lacks channel(s) {', '.join(missing)} "
                f"that preprocess 'spc_channels' needs; it has: {', '.join(rec.channel_names)}"
            )

    def errors(self, rec: Recording) -> np.ndarray:
        """Unscaled channels (cycles, samples, channels) in `channel_names_` order."""
        self._check_usable(rec)
        return self._errors(rec, self.joints_, self.tau_ref_)

    def _check_usable(self, rec: Recording) -> None:
        """DataError unless fitted and `rec` has the inputs and cycle length it was fitted on."""
        self._check_fitted()
        self._check_inputs(rec, self.input_channels_)
        self._check_length(rec)

    def _check_length(self, rec: Recording) -> None:
        if rec.n_samples != self.tau_ref_.shape[0]:
            raise DataError(
                f"{rec.meta.get('source', 'recording')} has {rec.n_samples} samples per cycle, "
                f"the normal reference {self.tau_ref_.shape[0]}; use cycles of the same task"
            )

    def mixing(self, names: list[str] | tuple[str, ...], joints: list[int]) -> np.ndarray:
        """W (len(names), channels): the affine part of every channel is ``raw @ W``.

        q_err = q_cmd − q_fb, qd_err = qd_cmd − qd_fb (``velocity: channels``; from angles its
        columns are 0, the derivative is taken afterwards), tau_err's −tau_fb, accelerometers
        as they are. Vibration columns are 0 (band RMS is not affine).
        """
        col = {n: i for i, n in enumerate(names)}
        nj, na = len(joints), len(self.acc_channels_)
        w = np.zeros((len(names), 3 * nj + na + len(self.vibration_channels_)))
        for a, j in enumerate(joints):
            w[col[f"q_cmd_{j}"], a], w[col[f"q_fb_{j}"], a] = 1.0, -1.0
            if self.velocity == "channels":
                w[col[f"qd_cmd_{j}"], nj + a], w[col[f"qd_fb_{j}"], nj + a] = 1.0, -1.0
            w[col[f"tau_fb_{j}"], 2 * nj + a] = -1.0
        for b, name in enumerate(self.acc_channels_):
            w[col[name], 3 * nj + b] = 1.0
        return w

    def _gradient(self, rec: Recording, nj: int) -> tuple[bool, slice]:
        """Whether the velocity columns are differences of the angles, and those columns."""
        grad = self.velocity == "from_angles" and nj > 0
        if grad and rec.n_samples < 2:
            raise DataError("preprocess: velocity from angles needs >= 2 samples per cycle")
        return grad, slice(nj, 2 * nj)

    def _affine(self, rec: Recording, joints: list[int], tau_ref: np.ndarray,
                scale: np.ndarray | None, shift: np.ndarray | None
                ) -> tuple[np.ndarray, np.ndarray]:
        """(W, offset): the channels before the velocity differences are ``raw @ W + offset``.

        W (raw channels, channels) is the scaled mixing matrix, offset (samples, channels) the
        per-sample part (tau_ref, shift); see `_errors` for the velocity columns.
        """
        nj = len(joints)
        grad, qd = self._gradient(rec, nj)
        w = self.mixing(rec.channel_names, joints)
        n_ch = w.shape[1]
        scale = np.ones(n_ch) if scale is None else np.asarray(scale, dtype=np.float64)
        shift = np.zeros(n_ch) if shift is None else np.asarray(shift, dtype=np.float64)
        offset = np.broadcast_to(-shift / scale, (rec.n_samples, n_ch)).copy()
        offset[:, 2 * nj : 3 * nj] += tau_ref / scale[2 * nj : 3 * nj]
        if grad:
            w[:, qd] = w[:, :nj] / (2.0 * rec.sample_time)
            offset[:, qd] = np.arange(rec.n_samples)[:, None] * (-shift[qd] / (2.0 * scale[qd]))
        w /= scale
        return w, offset

    def scores(self, rec: Recording, loadings: np.ndarray) -> np.ndarray:
        """``transform(rec) @ loadings.T``, (cycles, samples, k), without building the channels.

        Mixing, offsets and the velocity differences are linear in the raw samples, so they
        fold into the k loadings: one product of the raw samples with a (raw channels, 2k)
        matrix, then the differences of k columns. Equal to the product of the channels up to
        rounding. Not for vibration channels (not linear): ValueError. DataError as
        `transform`.
        """
        self._check_usable(rec)
        if self.vibration_channels_:
            raise ValueError("SpcChannels.scores: the vibration channels are not linear; "
                             "project transform(rec) instead")
        loadings = np.atleast_2d(np.asarray(loadings, dtype=np.float64))
        k = loadings.shape[0]
        nj = len(self.joints_)
        grad, qd = self._gradient(rec, nj)
        w, offset = self._affine(rec, self.joints_, self.tau_ref_, self.scale_, self.shift_)
        plain = np.ones(w.shape[1], dtype=bool)
        if grad:
            plain[qd] = False
        fold = w[:, plain] @ loadings[:, plain].T
        base = offset[:, plain] @ loadings[:, plain].T  # (samples, k)
        if grad:
            fold = np.concatenate([fold, w[:, qd] @ loadings[:, qd].T], axis=1)
            h_offset = offset[:, qd] @ loadings[:, qd].T
        used = np.flatnonzero(np.abs(w).sum(axis=1) > 0)
        out = np.empty((rec.n_cycles, rec.n_samples, k))
        u = np.empty((min(CHUNK_CYCLES, rec.n_cycles), rec.n_samples, fold.shape[1]))
        for start in range(0, rec.n_cycles, CHUNK_CYCLES):
            picked = range(start, min(start + CHUNK_CYCLES, rec.n_cycles))
            part, y = u[: len(picked)], out[picked.start : picked.stop]
            _mix_cycles(rec, picked, fold, used, part)
            np.add(part[..., :k], base, out=y)
            if grad:
                h = part[..., k:]
                h += h_offset
                y[:, 1:-1] += h[:, 2:] - h[:, :-2]
                y[:, 0] += 2.0 * (h[:, 1] - h[:, 0])
                y[:, -1] += 2.0 * (h[:, -1] - h[:, -2])
        return out

    def _errors(self, rec: Recording, joints: list[int], tau_ref: np.ndarray,
                scale: np.ndarray | None = None, shift: np.ndarray | None = None,
                cycles: slice = slice(None), out: np.ndarray | None = None,
                mix: _Mixing | None = None) -> np.ndarray:
        """Channels (cycles, samples, channels) of `cycles`, as (x − shift)/scale when given.

        One product of the raw samples with the scaled mixing matrix and one per-sample offset
        (tau_ref, shift). Velocity from angles: the qd columns first hold
        H = q_err/(2·dt·scale) plus a ramp t·κ, κ = −shift/(2·scale), so that H(t+1) − H(t−1)
        is the scaled central difference and 2·(H(1) − H(0)) the one-sided edge, as
        np.gradient. Then the vibration channels. Written into `out` when given (its first
        len(cycles) rows). `mix`: the `_mixing` of the same arguments, when the caller has it
        (a chunked pass builds it once). DataError on non-finite inputs.
        """
        if mix is None:
            mix = self._mixing(rec, joints, tau_ref, scale, shift)
        n_ch = mix.w.shape[1]
        picked = range(rec.n_cycles)[cycles]
        if out is None:
            out = np.empty((len(picked), rec.n_samples, n_ch))
        if out.shape[0] < len(picked) or out.shape[1:] != (rec.n_samples, n_ch):
            raise ValueError(f"out {out.shape} cannot hold {len(picked)} cycles of "
                             f"({rec.n_samples}, {n_ch})")
        out = out[: len(picked)]
        _mix_cycles(rec, picked, mix.w, mix.used, out, mix.blocks)
        out += mix.offset
        if mix.grad:
            _difference(out, mix.qd)
        if self.vibration_channels_:
            first = 3 * len(joints) + len(self.acc_channels_)
            vib = self.vibration_of(rec, cycles)
            vib -= mix.shift[first:]
            vib /= mix.scale[first:]
            out[:, :, first:] = vib
        return out

    def _mixing(self, rec: Recording, joints: list[int], tau_ref: np.ndarray,
                scale: np.ndarray | None, shift: np.ndarray | None) -> _Mixing:
        """What `_errors` applies to every cycle of `rec` (see `_affine`)."""
        grad, qd = self._gradient(rec, len(joints))
        w, offset = self._affine(rec, joints, tau_ref, scale, shift)
        n_ch = w.shape[1]
        return _Mixing(
            w=w, offset=offset, used=np.flatnonzero(np.abs(w).sum(axis=1) > 0),
            blocks=product_blocks(w), grad=grad, qd=qd,
            scale=np.ones(n_ch) if scale is None else np.asarray(scale, dtype=np.float64),
            shift=np.zeros(n_ch) if shift is None else np.asarray(shift, dtype=np.float64))

    def vibration_of(self, rec: Recording, cycles: slice = slice(None)) -> np.ndarray:
        """Unscaled ``vib_<acc>`` channels (cycles, samples, accelerometers) of `rec`."""
        v = self._vibration
        if v is None:
            return np.empty((len(range(rec.n_cycles)[cycles]), rec.n_samples, 0))
        if rec.n_samples < 2:
            raise DataError("preprocess.vibration: needs >= 2 samples per cycle")
        acc = rec.data[cycles][:, :, [rec.index(n) for n in self.acc_channels_]]
        return band_rms(acc, rec.sample_time, v["band_hz"], v["window"], v["order"])

    @property
    def vibration_channels_(self) -> list[str]:
        """Names of the vibration channels (empty when ``vibration`` is off)."""
        return [f"vib_{n}" for n in self.acc_channels_] if self._vibration is not None else []

    # ------------------------------------------------------------------ fit/transform
    def fit(self, reference: Recording) -> SpcChannels:
        """Learn tau_ref (per-sample mean torque) and shift/scale from normal cycles."""
        joints = self._joints(reference)
        if self._vibration is not None:
            check_nyquist(self._vibration["band_hz"], reference.sample_time)
        self.acc_channels_ = [c.name for c in reference.of_kind("acc")] if self.acc else []
        names = self._input_names(joints, self.acc_channels_)
        self._check_inputs(reference, names)
        self.joints_ = joints
        self.input_channels_ = names
        self.channel_names_ = (
            [f"q_err_{j}" for j in joints]
            + [f"qd_err_{j}" for j in joints]
            + [f"tau_err_{j}" for j in joints]
            + list(self.acc_channels_)
            + self.vibration_channels_
        )
        self.channel_joints_ = joints * 3 + [0] * (len(self.channel_names_) - 3 * len(joints))
        self.tau_ref_ = reference.data[:, :, [reference.index(f"tau_fb_{j}") for j in joints]].mean(
            axis=0
        )
        raw = self._errors(reference, joints, self.tau_ref_)
        flat = raw.reshape(-1, raw.shape[-1])
        self.shift_ = flat.mean(axis=0)
        std = flat.std(axis=0)
        self.scale_ = np.where(std > 1e-12 * max(float(np.abs(flat).max()), 1e-300), std, 1.0)
        return self

    def transform(self, rec: Recording, cycles: slice = slice(None),
                  out: np.ndarray | None = None) -> np.ndarray:
        """Normalised channels of `cycles` (all by default), shape (cycles, samples, channels_).

        With `out` (at least that many cycles, same samples and channels) they are written into
        it and its leading part is returned.
        """
        self._check_usable(rec)
        return self._errors(rec, self.joints_, self.tau_ref_, self.scale_, self.shift_, cycles, out)

    def chunks(self, rec: Recording,
               size: int = CHUNK_CYCLES) -> Iterator[tuple[slice, np.ndarray]]:
        """(cycle slice, normalised channels) for `size` cycles at a time, in one reused buffer.

        Each chunk overwrites the previous one: use it before asking for the next. Keeps the
        work in cache and the memory bounded whatever the number of cycles.
        """
        self._check_usable(rec)
        buffer = np.empty((min(size, rec.n_cycles), rec.n_samples, len(self.channel_names_)))
        mix = self._mixing(rec, self.joints_, self.tau_ref_, self.scale_, self.shift_)
        for start in range(0, rec.n_cycles, size):
            cycles = slice(start, min(start + size, rec.n_cycles))
            yield cycles, self._errors(rec, self.joints_, self.tau_ref_, self.scale_,
                                       self.shift_, cycles, buffer, mix)

    def _check_fitted(self) -> None:
        if not hasattr(self, "scale_"):
            raise DataError("preprocess 'spc_channels' is not fitted; run the spc baseline first")
