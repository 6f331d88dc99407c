"""The MuJoCo digital twin: simulate cycles of a task with faults, without a Python step loop.

The robot is one unit of its type: its manufacturing spread is drawn once from its seed
(`robodiag_sim.variation`), and its friction drifts with the minutes of operation at each
cycle (gearbox warm-up). Each cycle is cut into time segments where the physics faults are
constant; each segment is one ``mujoco.rollout`` call over a control sequence precomputed for
every physics step (servo setpoint with the velocity and feedforward terms folded in,
disturbance torques, the motors' torque ripple from the planned motor angle), and the states
are sampled at the logger's jittered instants (linear between physics steps). The servo is a
MuJoCo ``general`` actuator per joint:

    tau = kp (ctrl - q_motor) - kd qd_motor,   ctrl = q_ref + (kd qd_ref + tau_ff) / kp

which is the PD + feedforward law of `robodiag.robot.control` evaluated every 0.5 ms step.
Belt joints have a rotor hinge (armature = reflected motor inertia) tied to the link joint by
a timing belt: a fixed tendon spring-damper (the span that stays taut; a two-value springlength
dead band where the teeth are not seated) plus a tendon actuator that is the same spring-damper
saturated at half the slack torque (the span that unloads when the torque exceeds it);
the servo and the encoder sit on the rotor. Coulomb friction is a saturated steep damper
(an actuator with ``forcerange``), viscous friction the joint damping, so the constraint solver
is off. Explicit Euler (``eulerdamp`` off) at 0.5 ms: the belt mode (~65 Hz) keeps w dt << 2.
The accelerometer is the tool velocity differentiated over one step, rotated into the tool
frame, minus gravity (MuJoCo's own accelerometer forces mj_rnePostConstraint every step).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.robot.control import Gains, feedforward
from robodiag.robot.motion import Trajectory, plan, task_samples
from robodiag_sim.config import plain
from robodiag_sim.faults import Fault, TwinParams
from robodiag_sim.mjcf_twin import (
    TwinOptions,
    belt_torque,
    sensor_slices,
    set_friction,
    span_joints,
    twin_mjcf,
)
from robodiag_sim.stability import check_masses, check_stable
from robodiag_sim.variation import Variation, draw_unit

#: compiled twin models a Twin keeps (one per set of segment parameters and gains)
MODEL_CACHE = 8
#: rows of the planned motion per block of the feedforward's inverse dynamics
FEEDFORWARD_BLOCK = 2048


@dataclass
class CycleSignals:
    """True signals of simulated cycles at the sample instants, arrays (cycles, samples, ...)."""

    t: np.ndarray
    traj: Trajectory  # desired motion at the sample instants
    q_link: np.ndarray
    qd_link: np.ndarray
    q_motor: np.ndarray
    qd_motor: np.ndarray
    tau: np.ndarray
    ee_pos: np.ndarray
    ee_vel: np.ndarray
    ee_acc: np.ndarray  # proper acceleration (a - g) in the tool frame
    tau_ff: np.ndarray


class Twin:
    """A robot + task + controller ready to simulate cycles.

    A twin simulates one cycle at a time: it keeps the compiled models, the control buffer
    and the physics data its cycles reuse (one twin per thread or process).

    Args:
        robot: RobotModel; task_cfg: the task node; gains: controller gains;
        timestep: physics step (s), must divide the task's sample time;
        variation: the variation model; seed: the robot unit (its manufacturing draw);
        torque_noise: random motor torque noise, N·m RMS per physics step (scalar or per
            joint); the periodic ripple is part of `variation`.
    """

    def __init__(
        self,
        robot: Any,
        task_cfg: Any,
        gains: Gains,
        timestep: float,
        variation: Variation,
        seed: int = 0,
        torque_noise: float | list[float] = 0.0,
    ) -> None:
        check_masses(robot)
        self.robot = robot
        self.gains = gains
        self.variation = variation
        self.unit = draw_unit(variation.robot, robot.n_joints, seed)
        self.variant = robot.with_parameters(mass_scale=self.unit.mass)
        noise = np.broadcast_to(np.asarray(torque_noise, dtype=float), (robot.n_joints,))
        if np.any(noise < 0) or not np.all(np.isfinite(noise)):
            raise ConfigError(
                "robot.twin.torque_noise must be >= 0 N·m (one value or one per joint)"
            )
        self.torque_noise = noise.copy()
        task_cfg = plain(task_cfg)  # converted once for the three readers below
        self.samples, self.sample_time = task_samples(task_cfg)
        if not timestep > 0:
            raise ConfigError(f"robot.twin.timestep must be > 0 s, got {timestep}")
        ratio = self.sample_time / timestep
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(
                f"sample time {self.sample_time} s is not a whole multiple of the physics step "
                f"{timestep} s (robot.twin.timestep); choose a step that divides it, e.g. "
                f"{self.sample_time / max(1, math.ceil(ratio)):.6g}"
            )
        self.ratio = int(round(ratio))
        self.timestep = self.sample_time / self.ratio
        self.fine = plan(robot, task_cfg, self.timestep)
        self.traj = plan(robot, task_cfg)
        self.tau_ff = _feedforward(robot, self.fine, gains.feedforward)
        self.steps = len(self.fine.t)
        self.ripple = self._ripple()
        self.cycle_minutes = self.samples * self.sample_time / 60.0
        self.coulomb_slope = self._coulomb_slope()
        n = robot.n_joints
        # what every cycle shares: zero servo, disturbance, friction and span columns and the
        # ripple, the velocity term of the twin's own gains' servo setpoint, the compiled
        # models by option set (`model`); made once a cycle runs: its control buffer and data
        self._controls0 = np.zeros((self.steps, 4 * n + len(span_joints(robot.chain))))
        self._controls0[:, 3 * n : 4 * n] = self.ripple
        self._kd_qd = gains.kd * self.fine.qd
        self._models: dict[tuple, Any] = {}
        self._cycle_controls: np.ndarray | None = None
        self._data: tuple[tuple[int, ...], Any] | None = None
        check_stable(self)

    def _coulomb_slope(self) -> list[float]:
        """Slope of the regularised Coulomb friction per joint: a quarter of the explicit
        stability limit 2 M / dt, with M the smallest link-side inertia along the motion."""
        robot = self.robot
        every = max(1, self.steps // 200)
        mass = robot.mass_matrix(self.fine.q[::every], armature=False)
        diag = np.diagonal(mass, axis1=-2, axis2=-1).min(axis=0)
        diag = diag + np.where(robot.belts, 0.0, robot.armature)
        return list(0.5 * np.maximum(diag, 1e-6) / self.timestep)

    # ------------------------------------------------------------- controls
    def controls(
        self, faults: list[Fault], gains: Gains, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Control sequence, one column per actuator of the twin's model: servo ctrl,
        disturbance torques, friction (unused, 0), motor torque ripple (n each), then the belts'
        slackening spans (unused, 0).

        With `rng`, the motor torque gets white noise of ``torque_noise`` N·m RMS per step
        (current-loop noise): it is part of the motor torque the servo applies. The ripple is
        periodic in the planned motor angle (``robot.twin.torque_ripple``).
        """
        return self._fill_controls(self._control_columns().copy(), faults, gains, rng)

    def start_controls(self, gains: Gains) -> np.ndarray:
        """``controls([], gains)[0]``: the controls of a healthy cycle's first physics step
        without noise (the operating point the stability check linearises at)."""
        n = self.robot.n_joints
        row = self._control_columns()[0].copy()
        rate = self._kd_qd[0] if gains is self.gains else gains.kd * self.fine.qd[0]
        row[:n] = self.fine.q[0] + (rate + self.tau_ff[0]) / gains.kp
        return row

    def _fill_controls(self, ctrl: np.ndarray, faults: list[Fault], gains: Gains,
                       rng: np.random.Generator | None, dirty: bool = False) -> np.ndarray:
        """`controls` written into `ctrl`, a copy of `_control_columns`; `dirty`: its
        disturbance columns may hold another cycle's (they are zeroed first)."""
        n = self.robot.n_joints
        t = self.fine.t
        q_ref = self.fine.q
        dist = ctrl[:, n : 2 * n]
        if dirty:
            dist[...] = 0.0
        for f in faults:
            off = f.setpoint(t, n)
            if off is not None:
                q_ref = q_ref + off
            d = f.disturbance(t, n)
            if d is not None:
                dist += d
        torque = self.tau_ff
        if rng is not None and np.any(self.torque_noise > 0):
            torque = torque + self.torque_noise * rng.standard_normal((self.steps, n))
        rate = self._kd_qd if gains is self.gains else gains.kd * self.fine.qd
        np.add(q_ref, (rate + torque) / gains.kp, out=ctrl[:, :n])
        return ctrl

    def _control_columns(self) -> np.ndarray:
        """The control columns that are the same every cycle (not to be written)."""
        return self._controls0

    def _ripple(self) -> np.ndarray:
        """Cogging + commutation ripple torque (steps, n), N·m, from the planned motor angle."""
        ripple = self.variation.ripple
        joints = self.robot.chain.joints
        amplitude = np.array([ripple.fraction * (j.torque_limit or 0.0) for j in joints])
        gear = np.array([j.gear_ratio for j in joints])
        angle = ripple.periods * gear * self.fine.q + self.unit.ripple_phase
        return amplitude * np.sin(angle)

    def segments(self, faults: list[Fault]) -> list[tuple[int, int, TwinParams]]:
        """(first step, end step, parameters) of each piece with constant physics faults."""
        n = self.robot.n_joints
        physics = [f for f in faults if f.where == "physics"]
        edges = {0, self.steps}
        for f in physics:
            for b in f.boundaries():
                step = int(round(b / self.timestep))
                if 0 < step < self.steps:
                    edges.add(step)
        edges_sorted = sorted(edges)
        out = []
        for a, b in zip(edges_sorted[:-1], edges_sorted[1:], strict=True):
            params = TwinParams(n)
            t0 = a * self.timestep
            for f in physics:
                if f.onset - 1e-12 <= t0 < f.end - 1e-12:
                    f.apply(params)
            out.append((a, b, params))
        return out

    # ------------------------------------------------------------ one cycle
    def friction_factors(self, minutes: float) -> np.ndarray:
        """Friction factor per joint of this robot at `minutes` of operation (unit x drift)."""
        return self.unit.friction * self.variation.friction_drift(np.asarray(minutes))

    def belt_state(self, params: TwinParams) -> tuple[np.ndarray, np.ndarray]:
        """(tension factor, dead band half-width rad) per joint of this robot in a segment."""
        return self.unit.belt_tension * params.belt_tension, self.unit.backlash + params.backlash

    def options(self, gains: Gains, fric: np.ndarray, params: TwinParams) -> TwinOptions:
        """The MJCF options of a segment with gains `gains`, friction factors `fric` and the
        fault parameters `params` (`model` compiles them)."""
        tension, band = self.belt_state(params)
        return TwinOptions(
            timestep=self.timestep,
            kp=list(gains.kp),
            kd=list(gains.kd),
            backlash=list(band),
            belt_tension=list(tension),
            friction_scale=[tuple(fric[i] * params.friction_scale[i]) for i in range(len(fric))],
            friction_add=[tuple(params.friction_add[i]) for i in range(len(fric))],
            coulomb_slope=self.coulomb_slope,
        )

    def model(self, gains: Gains, fric: np.ndarray, params: TwinParams,
              payload: float = 0.0) -> Any:
        """MuJoCo model of one segment: friction factors `fric`, `payload` kg more than nominal.

        Models that differ only in friction (the cycles of a run, as the friction drifts) are
        compiled once: each call gets a copy of that compiled model with its own friction
        written in (`set_friction`), a model equal to the one its MJCF text compiles to."""
        import copy

        import mujoco

        variant = self.variant
        robot = variant.with_parameters(
            length_scale=params.length_scale,
            payload=max(variant.chain.payload + params.payload + payload, 0.0),
        )
        opts = self.options(gains, fric, params)
        # every option but the friction (written into a copy below), and the robot it is of
        key = (repr(replace(opts, friction_scale=[], friction_add=[])), robot.chain.payload,
               np.asarray(params.length_scale).tobytes())
        cache = self._models
        if key not in cache:
            if len(cache) >= MODEL_CACHE:
                del cache[next(iter(cache))]
            cache[key] = mujoco.MjModel.from_xml_string(twin_mjcf(robot, opts))
            return copy.copy(cache[key])
        model = copy.copy(cache[key])
        set_friction(model, robot.chain, opts)
        return model

    def _physics_data(self, m: Any) -> Any:
        """The MjData the twin's cycles run on, made once for models of `m`'s sizes."""
        import mujoco

        sizes = (m.nq, m.nv, m.na, m.nu, m.nbody, m.njnt, m.ntendon, m.nsensordata, m.nbuffer,
                 m.narena)
        kept = self._data
        if kept is None or kept[0] != sizes:
            kept = self._data = (sizes, mujoco.MjData(m))
        return kept[1]

    def initial_state(self, m: Any, d: Any, params: TwinParams) -> np.ndarray:
        """Full physics state at rest on the trajectory start, belts pre-loaded by gravity."""
        import mujoco

        variant = self.variant
        tension, band = self.belt_state(params)
        q0 = self.fine.q[0]
        tau_g = self._start_gravity()
        mujoco.mj_resetData(m, d)
        for i in range(len(variant.chain.joints)):
            link_adr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}")]
            d.qpos[link_adr] = q0[i]
            rid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"rotor{i + 1}")
            if rid >= 0:
                stretch = self._stretch(i, float(tau_g[i]), float(tension[i]), float(band[i]))
                d.qpos[m.jnt_qposadr[rid]] = q0[i]
                d.qpos[link_adr] = q0[i] - stretch
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.zeros(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        return state

    def _start_gravity(self) -> np.ndarray:
        """Gravity torque of this robot unit at the trajectory start (the same every cycle)."""
        if getattr(self, "_gravity0", None) is None:
            self._gravity0 = self.variant.gravity_torque(self.fine.q[0])
        return self._gravity0

    def _stretch(self, i: int, torque: float, tension: float, band: float) -> float:
        """`_belt_stretch` of joint i, kept per (torque, tension, dead band): cycles of one
        unit start alike, so the bisection runs once per segment parameters, not per cycle."""
        cache = self.__dict__.setdefault("_stretches", {})
        key = (i, torque, tension, band)
        if key not in cache:
            cache[key] = _belt_stretch(torque, self.variant.chain.joints[i], tension, band)
        return cache[key]

    def simulate(self, faults: list[Fault], rng: np.random.Generator, minutes: float,
                 out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Sensordata of one cycle starting at `minutes` of operation at the sample instants,
        (samples, nsensordata), and the end-effector velocity one physics step after each
        instant, (samples, 3) (for the acceleration). `out`: the (samples, nsensordata) array
        to write the sensordata into."""
        import mujoco
        from mujoco import rollout

        gains = self.gains
        fric = self.friction_factors(minutes)
        per_cycle = self.variation.per_cycle
        payload = 0.0
        if per_cycle.payload > 0 and self.variant.chain.payload > 0:
            payload = per_cycle.payload * float(rng.standard_normal())
        # one cycle at a time: the control buffer and the physics data are the twin's own,
        # rewritten every cycle (initial_state resets the data)
        kept = self._cycle_controls
        if kept is None:
            kept = self._cycle_controls = self._control_columns().copy()
        ctrl = self._fill_controls(kept, faults, gains, rng, dirty=True)
        pieces = []
        state = None
        data = None
        for a, b, params in self.segments(faults):
            m = self.model(gains, fric, params, payload)
            if data is None:
                data = self._physics_data(m)
                state = self.initial_state(m, data, params)
            assert state is not None  # set with `data` on the first segment
            states, sens = rollout.rollout(m, data, state[None], ctrl[None, a:b])
            if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                raise ConfigError(
                    f"the twin of '{self.robot.name}' went unstable (bad qacc); lower "
                    "robot.twin.timestep or the belt stiffness / servo gains"
                )
            pieces.append(sens[0])
            state = states[0, -1]
        sens = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        # the sample instant and the step after it (for the acceleration), both at the logger's
        # jittered instant (linear between physics steps)
        at = np.arange(self.samples, dtype=float) * self.ratio
        if per_cycle.timing_jitter > 0:
            shift = per_cycle.timing_jitter * rng.standard_normal(self.samples) / self.timestep
            at = np.clip(at + np.clip(shift, -1.0, 1.0), 0.0, len(sens) - 2.0)
        if out is None:
            out = np.empty((self.samples, sens.shape[1]))
        _interpolate(sens, at, out)
        vel = sens[:, sensor_slices(self.robot.n_joints)["ee_vel"]]
        return out, _interpolate(vel, np.minimum(at + 1.0, len(sens) - 1.0),
                                 np.empty((self.samples, vel.shape[1])))

    def run(
        self,
        faults: list[Fault],
        rngs: Iterable[np.random.Generator],
        progress: Callable[[Iterable[Any]], Iterable[Any]] | None = None,
        *,
        start_min: float,
    ) -> CycleSignals:
        """Simulate one cycle per generator, back to back from `start_min` minutes of
        operation (the caller's ``acquire`` setting: no default here); true signals at the
        sample instants."""
        rngs = list(rngs)
        items = progress(rngs) if progress else rngs
        now: np.ndarray | None = None  # (c, samples, ns), filled cycle by cycle
        vel_next = np.empty((len(rngs), self.samples, 3))
        for k, rng in enumerate(items):
            sens, vel_next[k] = self.simulate(faults, rng, start_min + k * self.cycle_minutes,
                                              None if now is None else now[k])
            if now is None:
                now = np.empty((len(rngs),) + sens.shape)
                now[k] = sens
        n = self.robot.n_joints
        sl = sensor_slices(n)
        if now is None:  # no cycle
            now = np.empty((0, self.samples, 1 + max(int(v.max()) for v in sl.values())))
        vel_now = now[..., sl["ee_vel"]]
        acc_world = (vel_next - vel_now) / self.timestep - self.robot.gravity
        quat = now[..., sl["tool_quat"]]
        ee_acc = _rotate_inverse(quat, acc_world)
        ff = self.tau_ff[:: self.ratio][: self.samples]
        return CycleSignals(
            t=self.traj.t,
            traj=self.traj,
            q_link=now[..., sl["q_link"]],
            qd_link=now[..., sl["qd_link"]],
            q_motor=now[..., sl["q_motor"]],
            qd_motor=now[..., sl["qd_motor"]],
            tau=now[..., sl["tau"]],
            ee_pos=now[..., sl["ee_pos"]],
            ee_vel=vel_now,
            ee_acc=ee_acc,
            tau_ff=np.broadcast_to(ff, (len(rngs),) + ff.shape).copy(),
        )


def _feedforward(robot: Any, fine: Trajectory, kind: str) -> np.ndarray:
    """The feedforward torque at every physics step of `fine`, computed once per run of equal
    consecutive steps (a dwell repeats its row for thousands of steps): each row's torque is
    the one ``feedforward`` gives it on the whole trajectory, bit for bit."""
    rows = np.concatenate([fine.q, fine.qd, fine.qdd], axis=1)
    starts = np.ones(len(rows), dtype=bool)
    starts[1:] = (rows[1:] != rows[:-1]).any(axis=1)
    first = np.flatnonzero(starts)
    # in blocks of rows: the dynamics' temporaries stay small, in cache and reused, instead of
    # fresh memory for every one (row by row the same torques)
    torque = np.concatenate([
        feedforward(robot, fine.q[block], fine.qd[block], fine.qdd[block], kind)
        for block in np.array_split(first, max(1, -(-len(first) // FEEDFORWARD_BLOCK)))])
    return torque[np.cumsum(starts) - 1]


def _interpolate(rows: np.ndarray, at: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Rows at fractional indices `at` (linear between neighbours; exact at whole indices),
    written into `out` (len(at), columns)."""
    lo = np.minimum(np.floor(at).astype(int), len(rows) - 1)
    hi = np.minimum(lo + 1, len(rows) - 1)
    w = (at - lo)[:, None]
    np.multiply(rows[lo], 1.0 - w, out=out)
    out += rows[hi] * w
    return out


def _belt_stretch(torque: float, joint: Any, tension: float, band: float) -> float:
    """Tendon stretch (rad) at which the belt carries `torque` statically (bisection)."""
    k = joint.belt.stiffness
    lo, hi = -(abs(torque) / (0.5 * k) + band + 1e-9), abs(torque) / (0.5 * k) + band + 1e-9
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if belt_torque(mid, joint, tension, band) < torque:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _rotate_inverse(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Rotate world vectors into the frames of unit quaternions (w, x, y, z), vectorised."""
    w, u = quat[..., :1], -quat[..., 1:]
    t = 2.0 * np.cross(u, vec)
    return vec + w * t + np.cross(u, t)
