"""Synthetic 6-axis Recordings for the SPC tests (no twin needed), and checks of the generator."""

from __future__ import annotations

import numpy as np

from robodiag.recording import ChannelSpec, Recording, make_labels

N_SAMPLES, DT, JOINTS = 2411, 0.006, 6


def channels(joints: int = JOINTS) -> tuple[ChannelSpec, ...]:
    specs = []
    for kind in ("q_cmd", "q_fb", "qd_cmd", "qd_fb", "tau_fb"):
        specs += [ChannelSpec(f"{kind}_{j}", kind, j) for j in range(1, joints + 1)]
    return tuple(specs) + (ChannelSpec("acc_z", "acc", None, "m/s^2", "z"),)


def make_recording(
    n_cycles: int,
    fault: str = "none",
    severity: float = 1.0,
    seed: int = 0,
    n_samples: int = N_SAMPLES,
    robot: str = "delta_drv90l",
    fault_joint: int = 5,
) -> Recording:
    """Cycles of a smooth three-point task; `fault` is none, friction or belt on `fault_joint`."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) * DT
    period = t[-1] + DT
    j = np.arange(1, JOINTS + 1)
    amp = 0.4 + 0.1 * j
    phase = 0.3 * j
    w = 2 * np.pi * 3 / period  # three moves per cycle
    amp_c = amp * (1 + 0.002 * rng.standard_normal((n_cycles, 1, JOINTS)))
    arg = w * t[None, :, None] + phase
    q_cmd = amp_c * np.sin(arg)
    qd_cmd = amp_c * w * np.cos(arg)
    qdd = -amp_c * w * w * np.sin(arg)
    lag = 0.004 * np.ones(JOINTS)
    q_err = lag * qd_cmd + 2e-5 * rng.standard_normal(q_cmd.shape)
    tau = 2.0 * qdd + 5.0 * np.cos(q_cmd) + 0.8 * np.tanh(50 * qd_cmd)
    tau = tau + 0.05 * rng.standard_normal(tau.shape)
    acc = 0.3 * np.sin(2 * np.pi * 7 * t)[None, :]
    acc = acc + 0.02 * rng.standard_normal((n_cycles, n_samples))
    k = fault_joint - 1
    if fault == "friction":
        extra = severity * (1.5 * np.tanh(50 * qd_cmd[:, :, k]) + 2.0 * qd_cmd[:, :, k])
        tau[:, :, k] += extra
        q_err[:, :, k] += 2e-4 * extra
    elif fault == "belt":
        ripple = severity * np.sin(2 * np.pi * 11 * t)[None, :] * np.abs(qd_cmd[:, :, k])
        q_err[:, :, k] += 8e-4 * ripple + severity * 3e-4 * np.sign(qd_cmd[:, :, k])
        tau[:, :, k] += 0.6 * ripple
        acc += 0.2 * severity * np.sin(2 * np.pi * 11 * t)[None, :]
    elif fault != "none":
        raise ValueError(fault)
    q_fb = q_cmd - q_err
    qd_fb = np.gradient(q_fb, DT, axis=1)
    data = np.concatenate([q_cmd, q_fb, qd_cmd, qd_fb, tau, acc[:, :, None]], axis=2)
    labels = make_labels(n_cycles, "normal" if fault == "none" else fault, fault,
                         0.0 if fault == "none" else severity,
                         seeds=np.arange(n_cycles) + 1000 * seed)
    return Recording(data=data, channels=channels(), sample_time=DT, labels=labels,
                     meta={"robot": robot, "source": f"synthetic[{fault}, seed {seed}]"}).validate()


def test_generator_shapes_and_fault_effect() -> None:
    normal = make_recording(3, seed=1)
    faulty = make_recording(3, "friction", seed=1)
    assert normal.data.shape == (3, N_SAMPLES, 31)
    assert normal.channel_names[-1] == "acc_z"
    # the friction fault changes only joint 5's torque and tracking error
    diff = np.abs(faulty.data - normal.data).max(axis=(0, 1))
    changed = {normal.channel_names[i] for i in np.flatnonzero(diff > 1e-9)}
    assert changed == {"q_fb_5", "qd_fb_5", "tau_fb_5"}
