"""A synthetic store for the fleet tests: parent and stage runs with the summaries judging
stages write, as `robodiag.tracking.RunRecord`s."""

from __future__ import annotations

from typing import Any

from robodiag.tracking import RunRecord


class FakeStore:
    """Runs and summaries built session by session; `summary` is the store's look-up."""

    def __init__(self, robot: str = "delta_drv90l") -> None:
        self.robot = robot
        self.runs: list[RunRecord] = []
        self.summaries: dict[str, dict[str, Any]] = {}
        self.clock = 1_800_000_000_000

    def session(self, unit: str, *stages: tuple[str, dict[str, Any]], status: str = "FINISHED",
                seed: str | None = None, reuse: dict[str, str] | None = None) -> str:
        """One parent run of `unit` with a stage run per (stage name, summary)."""
        self.clock += 3_600_000
        parent = f"p{len(self.runs)}"
        tags = {"robot": self.robot, "robot.unit": unit, "robodiag.kind": "pipeline"}
        if seed is not None:
            tags["seed"] = seed
        self.runs.append(RunRecord(parent, status, self.clock, tags, {"work_hours": 8.0}))
        for i, (stage, summary) in enumerate(stages):
            run_id = f"{parent}s{i}"
            stage_tags = {**tags, "robodiag.kind": "stage", "stage": stage,
                          "mlflow.parentRunId": parent}
            if reuse and stage in reuse:
                stage_tags["reused_from"] = reuse[stage]
            else:
                self.summaries[run_id] = summary
            self.runs.append(RunRecord(run_id, "FINISHED", self.clock + i + 1, stage_tags, {}))
        return parent

    def parents(self) -> list[RunRecord]:
        return [r for r in self.runs if r.tags["robodiag.kind"] == "pipeline"]

    def stages(self) -> list[RunRecord]:
        return [r for r in self.runs if r.tags["robodiag.kind"] == "stage"]

    def summary(self, run_id: str) -> dict[str, Any] | None:
        return self.summaries.get(run_id)


def detect(fault: bool, joint: int | None = None) -> tuple[str, dict[str, Any]]:
    return "detect", {"fault_detected": fault, "most_responsible_joint": joint}


def health(rhi: float, level: str, weakest: int = 5) -> tuple[str, dict[str, Any]]:
    return "health", {"fault_detected": rhi < 0.5, "rhi": rhi, "rhi_level": level,
                      "weakest_joint": weakest}


def diagnose(diagnosis: str | None, joint: int) -> tuple[str, dict[str, Any]]:
    return "diagnose", {"diagnosis": diagnosis, "diagnosis_joint": joint}
