"""The README's "Your own logs": its files and three commands, as written, work.

The section's ``yaml <path>`` blocks are written to those paths in a fresh directory, a
two-joint CSV log with the columns the map names is generated there (20 ok cycles, 3 with
three times the joint-2 friction), and each ``python -m robodiag`` line of its bash block runs
in-process from that directory.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np

import robodiag

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = "## Your own logs"


def section_blocks() -> tuple[dict[str, str], list[list[str]]]:
    text = README.read_text()
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    body = text[start:end if end > 0 else None]
    files, commands = {}, []
    for info, code in re.findall(r"```([^\n]*)\n(.*?)```", body, re.S):
        parts = info.split()
        if len(parts) == 2 and parts[0] == "yaml":
            files[parts[1]] = code
        elif parts == ["bash"]:
            for line in code.splitlines():
                line = line.split("#", 1)[0].strip()
                if line.startswith("python -m robodiag"):
                    commands.append(shlex.split(line)[3:])
    return files, commands


def write_log(path: Path, ok: int = 20, worn: int = 3, samples: int = 250) -> None:
    """Two joints moving back and forth; torque = inertia + friction (x3 on joint 2 if worn)."""
    rng = np.random.default_rng(7)
    dt = 0.004
    rows = []
    for c in range(ok + worn):
        t = np.arange(samples) * dt + rng.uniform(-2e-4, 2e-4, samples) * (np.arange(samples) > 0)
        row = [t, np.full(samples, c + 1), np.full(samples, "ok" if c < ok else "worn")]
        for j, (amp, coulomb) in enumerate(((40.0, 0.3), (25.0, 0.2)), start=1):
            w = 2 * np.pi * 0.5 * j
            q_cmd = amp * np.sin(w * t)
            qd = np.radians(amp * w * np.cos(w * t))
            q_fb = q_cmd - 0.02 * np.cos(w * t) + rng.normal(0, 0.003, samples)
            c_j = coulomb * (3.0 if (c >= ok and j == 2) else 1.0)
            tau = (-0.5 * np.radians(amp) * w**2 * np.sin(w * t) + c_j * np.tanh(qd / 0.05)
                   + 0.1 * qd + rng.normal(0, 0.01, samples))
            row += [q_cmd, q_fb, tau]
        rows.append(np.column_stack(row))
    table = np.concatenate(rows)
    header = "time_s,cycle,state,q1_cmd_deg,q1_deg,tau1_Nm,q2_cmd_deg,q2_deg,tau2_Nm"
    lines = [header] + [",".join(r) for r in table.tolist()]
    path.write_text("\n".join(lines) + "\n")


def test_readme_csv_to_detect_in_three_commands(tmp_path, monkeypatch, tracking_args):
    files, commands = section_blocks()
    assert set(files) == {"my_conf/data/my_arm.yaml", "my_conf/robot/my_arm.yaml"}
    assert [c[-1] for c in commands] == ["+stage=acquire", "+stage=baseline", "+stage=detect"]
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    write_log(tmp_path / "my_log.csv")
    monkeypatch.chdir(tmp_path)
    summaries = [robodiag.run([*args, *tracking_args, f"hydra.run.dir={tmp_path / f'run{k}'}",
                               "quiet=true"]) for k, args in enumerate(commands)]
    acquire, baseline, detect = summaries
    assert acquire["reference_cycles"] == 20 and acquire["cycles"] == 3
    assert acquire["channels"] == 6 and acquire["resampled"] is True
    assert baseline["status"] == "finished" and baseline["stages"]["acquire"]["reused"]
    assert detect["status"] == "finished" and detect["n_cycles"] == 3
    assert detect["fault_detected"] is True and detect["n_alarmed"] == 3
    assert detect["most_responsible_joint"] == 2
