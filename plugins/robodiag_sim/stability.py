"""Is the twin's discrete closed loop stable? Judged before a cycle is simulated.

The twin integrates with explicit Euler (``eulerdamp`` off), and the servo's kp/kd, the joint
damping and the regularised Coulomb friction all act explicitly. Past the step's stability
limit (for one rigid joint of inertia M: ``(w h)^2 + 4 zeta w h < 4`` with ``w^2 = kp/M``,
``2 zeta w = kd/M``; with coupled links and belts a mode of M^-1 K sets it) every
disturbance grows step by step. The motor's torque limit then hides the growth as a bounded
chatter, so nothing flags it afterwards. So the physics step itself is linearised:
``mujoco.mjd_transitionFD`` gives the one-step transition matrix A of the full twin (rotors,
belts, friction, servos) at the start of the task, and a spectral radius of A above 1 means
an unstable loop. The gains of a bandwidth-derived controller scale as (w^2, w), so the
largest stable bandwidth is found by bisection on that scale and named in the error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.robot.control import Gains

#: Growth per physics step that counts as unstable (far above finite-difference noise, 1e-10).
MAX_GROWTH = 1e-6


def spectral_radius(twin: Any, gains: Gains) -> float:
    """Largest |eigenvalue| of the twin's one-step transition matrix at the task start."""
    import mujoco

    from robodiag_sim.faults import TwinParams

    n = twin.robot.n_joints
    params = TwinParams(n)
    m = twin.model(gains, np.ones(n), params)
    d = mujoco.MjData(m)
    state = twin.initial_state(m, d, params)
    mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.ctrl[:] = twin.start_controls(gains)
    size = 2 * m.nv + m.na
    a = np.zeros((size, size))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, a, None, None, None)
    return float(np.abs(np.linalg.eigvals(a)).max())


def _stable(twin: Any, gains: Gains, scale: float) -> bool:
    scaled = Gains(gains.kp * scale**2, gains.kd * scale, gains.feedforward)
    return spectral_radius(twin, scaled) <= 1 + MAX_GROWTH


def largest_stable_scale(twin: Any, gains: Gains, lowest: float) -> float | None:
    """Largest factor s < 1 with gains (s^2 kp, s kd) stable, to 1 %: halve s until the loop is
    stable, then bisect; None when no s down to `lowest` is stable."""
    hi = 1.0
    lo = hi / 2
    while not _stable(twin, gains, lo):
        hi, lo = lo, lo / 2
        if lo < lowest:
            return None
    while hi / lo > 1.01:
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if _stable(twin, gains, mid) else (lo, mid)
    return lo


def check_stable(twin: Any) -> None:
    """ConfigError naming the controller and timestep settings if the twin's loop is unstable."""
    rho = spectral_radius(twin, twin.gains)
    if rho <= 1 + MAX_GROWTH:
        return
    cfg = dict(twin.robot.config.get("controller") or {})
    step = f"robot.twin.timestep={twin.timestep:g} s"
    if cfg.get("kp") is not None or cfg.get("kd") is not None:
        fix = "lower robot.controller.kp/kd or robot.twin.timestep"
    else:
        bw = np.atleast_1d(np.asarray(cfg.get("bandwidth_hz", 5.0), dtype=float))
        # from 0.5 Hz up: below it the setpoint (q_ref + tau_ff / kp) is no longer a number
        scale = largest_stable_scale(twin, twin.gains, min(1.0, 0.5 / float(bw.max())))
        given = ", ".join(f"{v:g}" for v in bw)
        if scale is None:
            fix = (f"it stays unstable down to 0.5 Hz of bandwidth, so the servo "
                   f"(bandwidth_hz={given}) is not the cause: lower robot.twin.timestep or a "
                   "stiff setting (robot.joints[*].belt.stiffness, friction)")
        else:
            fix = (f"robot.controller.bandwidth_hz={given} is too high for this step: the "
                   "largest stable one is " + ", ".join(f"{v:.3g}" for v in scale * bw)
                   + " Hz; lower it or robot.twin.timestep")
    raise ConfigError(
        f"the twin of '{twin.robot.name}' is unstable at {step}: its discrete closed loop "
        f"grows x{rho:.3g} per physics step (spectral radius of the step > 1); {fix}"
    )


def check_masses(robot: Any) -> None:
    """ConfigError for a link without mass: the twin simulates dynamics, MuJoCo needs them."""
    for i, joint in enumerate(robot.chain.joints):
        if joint.mass <= 0:
            raise ConfigError(
                f"robot joint '{joint.name}' (robot.joints[{i}]) has no mass; the twin needs "
                "every moving link's mass (kg) and inertia"
            )
