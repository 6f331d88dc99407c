"""The DAG runner: plans the stages, runs or reuses each, tracks it, writes summary.json.

Cross-cutting work lives here, not in stages: fingerprints and reuse, atomic artifact files,
MLflow runs (FAILED on error), timing and the human summary.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import sys
import textwrap
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from robodiag import artifacts
from robodiag.atomic import write_text
from robodiag.config_yaml import yaml_text
from robodiag.context import StageContext
from robodiag.errors import BadInput, PipelineError, RobodiagError
from robodiag.fingerprint import code_version, file_digest, fingerprint, stage_package
from robodiag.pipeline import PlannedStage, plan, stage_map
from robodiag.plain import as_dict
from robodiag.stage_keys import check_declared, key_groups, select_plain
from robodiag.tracking import (
    COMPUTED_TAG,
    DIGEST_TAG,
    HEALTH_EVALUATED,
    TrackingLost,
    end_quietly,
)
from robodiag.tracking_verdicts import (
    DESCRIPTION_TAG,
    description,
    source_tags,
    verdict_tags,
)

# `model`: a trained model the tracker logs and registers (robodiag.models, ModelSpec keys)
RESERVED_OUTPUTS = {"metrics", "summary", "files", "text", "model", "tags"}
#: Tag listing the tags a stage set itself (copied to a run that reuses its result).
STAGE_TAGS = "robodiag.stage_tags"


class StageFailed(RobodiagError):
    """A stage raised an exception that is not bad input: a bug, exit code 1."""

    exit_code = 1


class FaultDetected(RobodiagError):
    """`fail_on_fault=true` and a judging stage found a fault: exit code 3."""

    exit_code = 3


def _group_names(plain: Mapping[str, Any]) -> dict[str, str]:
    """The ``name`` of each top-level group of a resolved config that has one."""
    return {key: node["name"] for key, node in plain.items()
            if isinstance(node, dict) and isinstance(node.get("name"), str)}


def _component_tags(names: Mapping[str, str], keys: set[str]) -> dict[str, str]:
    """``component.<group>: <name>`` for the named config groups among `keys` (`names`:
    :func:`_group_names` of the run's config)."""
    return {f"component.{key}": names[key] for key in sorted(keys)
            if key in names and key not in ("robot", "pipeline", "tracking")}


def _flat_params(resolved: Mapping[str, Any]) -> dict[str, str]:
    """Every leaf of a resolved mapping (a config node or plain dicts) as ``dotted.key``:
    its text, other values as JSON."""
    container = OmegaConf.to_container(resolved) if isinstance(resolved, DictConfig) else resolved
    flat: dict[str, str] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict) and value:
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif prefix:
            flat[prefix] = json.dumps(value) if not isinstance(value, str) else value

    walk("", container)
    return flat


#: Overrides that do not change what a run computes or judges (left out of run names).
_UNNAMED = ("+robot=", "robot=", "+stage=", "stage=", "tracking", "hydra", "quiet=", "force=",
            "fail_on_fault=")


def _asked(overrides: list[str]) -> list[str]:
    """What a run was asked beyond its robot's defaults: its overrides, in order."""
    return [o.lstrip("+~") for o in overrides if not o.lstrip("+~").startswith(_UNNAMED)
            and not o.startswith(_UNNAMED)]


#: Terminal width robodiag writes for.
WIDTH = 100


def fit_width(text: str, width: int = WIDTH) -> str:
    """Prose lines longer than `width` wrapped (continuations indented); table rows, which
    their stage must lay out itself, are left as they are."""
    lines = []
    for line in text.splitlines():
        if len(line) <= width or "   " in line.strip():
            lines.append(line)
        else:
            lines.append(textwrap.fill(line, width, subsequent_indent="    ",
                                       break_on_hyphens=False, break_long_words=False))
    return "\n".join(lines)


def _stage_tags(tags: Any, stage: str) -> dict[str, str]:
    """A stage's own tags (e.g. the judge that decided): str -> str, names not the runner's."""
    if tags is None:
        return {}
    if not isinstance(tags, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in tags.items()):
        raise StageFailed(f"stage '{stage}': 'tags' must map str to str, got {tags!r}")
    return {k: v for k, v in tags.items() if not k.startswith(("robodiag.", "mlflow."))}


def headline_metrics(summary: dict[str, Any]) -> dict[str, float]:
    """The numeric headline figures of a summary (a verdict as 0/1) for the parent run."""
    metrics = {}
    for key, value in summary.items():
        if isinstance(value, bool):
            metrics[key] = float(value)
        elif isinstance(value, (int, float)) and math.isfinite(value):
            metrics[key] = float(value)
    return metrics


def _write_json(path: Path, data: dict[str, Any]) -> None:
    write_text(path, json.dumps(data, indent=2, default=artifacts.json_default))


def _stage_plain(resolved: dict[str, Any], keys: tuple[str, ...],
                 fleet_wide: bool = False) -> dict[str, Any]:
    """The keys a stage reads (whole groups or dotted sub-keys), from the already resolved
    config as plain dicts (not copied); without ``robot.unit`` for a `fleet_wide` stage (its
    result serves every unit)."""
    node = select_plain(resolved, keys)
    robot = node.get("robot")
    if fleet_wide and isinstance(robot, dict) and "unit" in robot:
        node["robot"] = {k: v for k, v in robot.items() if k != "unit"}
    return node


#: A config path :func:`_select` walks itself: dotted keys, no brackets or relative parts.
_DOTTED = re.compile(r"[^.\[\]]+(\.[^.\[\]]+)*")


def _select(resolved: dict[str, Any], path: str) -> Any:
    """``OmegaConf.select(<resolved as a config node>, path, default=None)`` on the plain
    resolved config: the value, its mapping or list as plain containers (not copied)."""
    node: Any = resolved
    if _DOTTED.fullmatch(path):
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                return None
            node = node[part]
        if not isinstance(node, str) or ("${" not in node and node != "???"):
            return node
    # another path, or a value OmegaConf would read again (missing, an interpolation)
    found = OmegaConf.select(OmegaConf.create(resolved), path, default=None)
    return OmegaConf.to_container(found) if OmegaConf.is_config(found) else found


class Runner:
    """Runs one pipeline execution for a composed, validated config."""

    def __init__(self, cfg: DictConfig, run_dir: Path, multirun: bool = False,
                 job: str | None = None, choices: dict[str, Any] | None = None,
                 overrides: list[str] | None = None, checked: bool = False,
                 resolved: dict[str, Any] | None = None) -> None:
        """`checked`: the planned stages' own checks passed on this very config (the gate's
        preflight, robodiag.guard); they are not run again. `resolved`: `cfg` with every
        value resolved as plain dicts, where the caller has it (kept, not copied: a run's
        follow-ups update it)."""
        self.cfg = cfg
        self.choices = {g: str(o) for g, o in (choices or {}).items()
                        if o is not None and not g.startswith("hydra/")}
        self.asked = _asked(overrides or [])
        self.multirun = multirun
        # every line a sweep job prints says which job it is
        self.tag = f"robodiag[job {job}]: " if multirun and job is not None else "robodiag: "
        self.computed: list[str] = []  # stages whose results this run wrote to its run dir
        #: the run's config with every value resolved, as plain dicts (follow-ups update it);
        #: each stage gets a config node of the keys it reads
        self._plain = as_dict(cfg) if resolved is None else resolved
        self._names = _group_names(self._plain)
        self.run_dir = run_dir
        self.quiet = bool(cfg.get("quiet", False))
        pipeline = cfg.pipeline
        self.pipeline_name = str(pipeline.name)
        self.target = str(cfg.stage)
        self.stages = stage_map(pipeline.get("stages") or {}, self.pipeline_name)
        self.order: list[PlannedStage] = plan(self.stages, self.target, self.pipeline_name)
        check_declared(self.stages.values())  # a plugin's sub-keys name real settings
        self._check_follow_ups(pipeline.get("follow_ups") or {})
        for ps in self.order:  # settings a stage can judge alone are judged before any runs
            if ps.definition.check is not None and not checked:
                # the keys it reads, as the stage gets them, without a node of the whole
                ps.definition.check(OmegaConf.create(_stage_plain(self._plain,
                                                                  ps.definition.config)))
        robot = cfg.get("robot")
        self.robot = str(robot.get("name")) if isinstance(robot, DictConfig) else "none"
        unit = robot.get("unit") if isinstance(robot, DictConfig) else None
        self.unit = str(unit) if unit not in (None, "") else None
        #: the verdicts of the stages run so far, for the parent run (later stages win)
        self.verdicts: dict[str, str] = {}
        #: the run that computed (or reused) each artifact made so far
        self.producers: dict[str, str] = {}

    def execute(self) -> dict[str, Any]:
        """Run the planned stages; return the summary (also written to summary.json)."""
        from robodiag.tracking import make_tracker

        # The plugin listing must stay fast: it never opens the store.
        tracking = {"backend": "none"} if self.target == "plugins" else self.cfg.tracking
        tracker: Any = make_tracker(tracking)  # duck-typed, as in the methods below
        schedule = self._work_hours(tracker)
        summary: dict[str, Any] = {
            "robot": self.robot,
            "pipeline": self.pipeline_name,
            "stage": self.target,
            **({"unit": self.unit} if self.unit else {}),
            "status": "running",
            "run_dir": str(self.run_dir),
            "code_version": code_version(),
            "tracking_uri": tracker.uri,
            "run_ids": {},
            "stages": {},
            **schedule,
        }
        base_tags = {
            "robot": self.robot,
            "pipeline": self.pipeline_name,
            "stage": self.target,
            "code_version": code_version(),
            **({"robot.unit": self.unit} if self.unit else {}),
            **_component_tags(self._names, key_groups(k for ps in self.order
                                                     for k in ps.definition.config)),
        }
        config_yaml = yaml_text(self._plain)
        base_tags.update({f"choice.{g}": o for g, o in self.choices.items()})
        base_tags["asked"] = " ".join(self.asked) or "defaults"
        if self.unit is not None:
            base_tags["robot.unit"] = self.unit
        base_tags.update(source_tags())
        parent = tracker.start_parent(
            self._run_name(self.target),
            {**base_tags, "robodiag.kind": "pipeline",
             DESCRIPTION_TAG: self._command()},
            self._chosen_params(),
            config_yaml,
        )
        summary["run_ids"]["parent"] = parent
        produced: dict[str, Any] = {}
        fingerprints: dict[str, str] = {}
        try:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            write_text(self.run_dir / "resolved_config.yaml", config_yaml)
            for ps in self.order:
                self._run_stage(ps, tracker, base_tags, produced, fingerprints, summary,
                                headline=ps.name == self.target)
            for ps in self._follow_ups(summary):
                self._run_stage(ps, tracker, base_tags, produced, fingerprints, summary,
                                headline=ps.name == summary["follow_up"]["run"])
        except BaseException as exc:
            end_quietly(tracker, parent, "FAILED")
            summary["status"] = "failed"
            summary["error"] = f"{type(exc).__name__}: {exc}"
            with contextlib.suppress(OSError):  # a run dir that could not be made
                _write_json(self.run_dir / "summary.json", summary)
            if isinstance(exc, TrackingLost):
                raise TrackingLost(f"{exc}; {self._kept_results()}") from None
            raise
        if self.unit:  # the unit's hours count again from a run that evaluated its health
            done = summary.get("follow_up") or {}
            summary[HEALTH_EVALUATED] = (done.get("when") == "schedule.health_due"
                                         and done.get("status") == "run")
        try:
            what = f"{self.robot} · {self.pipeline_name} · {self.target}"
            tracker.log_stage(parent, headline_metrics(summary), None, {
                **self.verdicts, DESCRIPTION_TAG: f"{self._command()}: "
                                                  f"{description(what, self.verdicts)}"})
            tracker.end(parent, "FINISHED")
        except TrackingLost as exc:
            summary["status"] = "failed"
            summary["error"] = f"{type(exc).__name__}: {exc}"
            _write_json(self.run_dir / "summary.json", summary)
            raise TrackingLost(f"{exc}; {self._kept_results()}") from None
        summary["status"] = "finished"
        summary.update(tracker.ui_links(parent))
        _write_json(self.run_dir / "summary.json", summary)
        self._print_summary(summary)
        if self.cfg.get("fail_on_fault") and summary.get("fault_detected"):
            message = f"fault detected by stage '{self.target}' (fail_on_fault=true)"
            if not self.multirun:
                raise FaultDetected(message)
            self._say(f"{message}; the sweep goes on and exits 3 when all jobs have run")
        return summary

    def _work_hours(self, tracker: Any) -> dict[str, Any]:
        """Fill unset ``schedule.work_hours``: a unit's hours from the store plus this run's
        ``session_hours`` (0 without a unit); for a unit, the figures its summary records."""
        schedule = self._plain.get("schedule")
        if not isinstance(schedule, dict):
            return {}
        session = float(schedule.get("session_hours") or 0.0)
        if schedule.get("work_hours") is None:
            stored = tracker.unit_hours(self.robot, self.unit) if self.unit else 0.0
            schedule["work_hours"] = stored + session
            due = schedule["work_hours"] >= float(schedule.get("health_every_work_hours", 0.0))
            schedule["health_due"] = due
        if not self.unit:
            return {}
        return {"work_hours": float(schedule["work_hours"]), "session_hours": session}

    def _command(self) -> str:
        """The command this run answers, from what was asked (for its description)."""
        robot = [f"+robot={self.robot}"] if self.robot != "none" else []
        return " ".join(["robodiag", *robot, f"+stage={self.target}", *self.asked])[:300]

    def _chosen_params(self) -> dict[str, str]:
        """The settings the user chose, as the parent's params: every resolved value of a
        config group whose option was asked for, and each ``key=value`` asked (the whole
        resolved config is the run's config.yaml)."""
        params: dict[str, str] = {}
        for override in self.asked:
            key = override.partition("=")[0].replace("/", ".")
            value = _select(self._plain, key) if key else None
            if isinstance(value, dict):
                params.update({f"{key}.{k}": v for k, v in _flat_params(value).items()})
            elif key:
                params[key] = value if isinstance(value, str) else json.dumps(value)
        return params

    def _run_name(self, stage: str) -> str:
        """A run name that says what differs, shortest first for the UI's narrow column:
        ``detect · friction_j5 · delta_drv90l`` (a group's option by its name, a setting as
        key=value)."""
        asked = [a.split("=", 1)[1] if "." not in a.split("=", 1)[0] else a
                 for a in self.asked]
        return " · ".join([stage, *asked, self.robot])[:250]

    def _kept_results(self) -> str:
        """Where the results computed before a tracking failure are, for the user."""
        if not self.computed:
            return f"nothing was computed yet; the run dir is {self.run_dir}"
        return (f"the results of {', '.join(self.computed)} are kept in "
                f"{self.run_dir / 'stages'}; "
                "restart the tracking store or server and run again")

    # ------------------------------------------------------------------ stages
    def _run_stage(self, ps: PlannedStage, tracker: Any, base_tags: dict[str, str],
                   produced: dict[str, Any], fingerprints: dict[str, str],
                   summary: dict[str, Any], headline: bool = False) -> None:
        """Run or reuse one stage; its summary goes to ``stages.<name>.summary``, and to the
        top of `summary` too for the stage asked for and a follow-up (`headline`)."""
        sd = ps.definition
        plain_cfg = _stage_plain(self._plain, sd.config, sd.fleet_wide)
        stage_cfg = OmegaConf.create(plain_cfg)
        inputs = {name: produced[name] for name in sd.needs}
        input_fps = {name: fingerprints[name] for name in sd.needs}
        sources = list(sd.sources(stage_cfg)) if sd.sources else []
        robot = stage_cfg.get("robot")
        if isinstance(robot, DictConfig) and robot.get("file"):  # a URDF/MJCF description
            sources.append(str(robot.file))
        for path in sources:
            input_fps[f"file:{path}"] = file_digest(str(path))
        if self.unit and not sd.fleet_wide:  # a unit's result is its own, whatever it reads
            input_fps["robot.unit"] = self.unit
        fp = fingerprint(sd.name, as_dict(stage_cfg), input_fps)
        stage_dir = self.run_dir / "stages" / ps.name
        tags = {k: v for k, v in base_tags.items() if not k.startswith("component.")}
        tags.update(_component_tags(self._names, key_groups(sd.config)))
        tags.update({"stage": ps.name, "plugin": sd.name, "fingerprint": fp,
                     "robodiag.kind": "stage",
                     "code_version": code_version(stage_package(sd.name))})
        # parallel jobs with one fingerprint compute (and register) it once: the others wait,
        # then reuse what the first stored
        lock = tracker.fingerprint_lock(fp) if sd.cache else contextlib.nullcontext()
        with lock:
            self._run_locked(ps, tracker, tags, fp, stage_cfg, stage_dir, inputs, input_fps,
                             produced, fingerprints, summary, headline)

    def _run_locked(self, ps: PlannedStage, tracker: Any, tags: dict[str, str], fp: str,
                    stage_cfg: DictConfig, stage_dir: Path, inputs: dict[str, Any],
                    input_fps: dict[str, str], produced: dict[str, Any],
                    fingerprints: dict[str, str], summary: dict[str, Any],
                    headline: bool) -> None:
        """Reuse or compute one stage whose fingerprint is `fp` (its lock held)."""
        parent_id = summary["run_ids"].get("parent")
        sd = ps.definition
        started = time.perf_counter()
        reuse = None
        if sd.cache and not self.cfg.get("force", False):
            reuse = tracker.find_result(fp, stage_dir / ".reused")
        outputs: dict[str, Any] = {}
        stage_summary: dict[str, Any] = {}
        digests: dict[str, str] = {}
        if reuse is not None:
            try:
                # Verified against the digests the computing run recorded: a damaged, swapped
                # or replaced artifact is recomputed, never trusted.
                digests = {name: reuse.tags.get(f"{DIGEST_TAG}.{name}", "") for name in sd.makes}
                outputs = {
                    name: artifacts.load(reuse.path / f"{name}{artifacts.suffix(t)}", t,
                                         expected=digests[name])
                    for name, t in sd.makes.items()
                }
                stage_summary = json.loads((reuse.path / "summary.json").read_text())
                if not isinstance(stage_summary, dict) or (
                        sd.judges and not isinstance(stage_summary.get("fault_detected"), bool)):
                    raise ValueError("its summary has no verdict (fault_detected)")
            except (BadInput, OSError, ValueError) as exc:
                self._say(f"{ps.name}: cached result of run {reuse.run_id} is unreadable ({exc}); "
                          "recomputing")
                reuse = None
        # a reusing run records where its result is from; its settings and choices are the
        # source run's (compare reads those of computing runs)
        if reuse is None:
            run_id = tracker.start_stage(self._run_name(ps.name), tags, _flat_params(stage_cfg))
        else:
            run_id = tracker.start_stage(self._run_name(ps.name), {
                k: v for k, v in tags.items() if not k.startswith("choice.")})
        info: dict[str, Any] = {"plugin": sd.name, "fingerprint": fp, "run_id": run_id}
        try:
            for name, type_name in sd.needs.items():  # recordings read: the run's datasets
                if type_name == artifacts.RECORDING_TYPE:
                    tracker.log_recording(run_id, name, input_fps[name], inputs[name],
                                          self.producers.get(name))
            if reuse is not None:
                source_run, local = reuse.run_id, reuse.path
                info["reused_from"] = source_run
                # the reusing run shows the figures of the run it reuses, and links to it
                link = tracker.ui_links(source_run).get("ui_run", source_run)
                own = {k: reuse.tags[k] for k in reuse.tags.get(STAGE_TAGS, "").split(",")
                       if k in reuse.tags}
                verdicts = verdict_tags(stage_summary)
                tracker.log_stage(run_id, reuse.metrics, None, {
                    "reused_from": source_run, "reused_from_url": link, **own, **verdicts,
                    DESCRIPTION_TAG: description(f"{ps.name} ({sd.name})", verdicts,
                                                 source_run)})
                tracker.link_artifacts(run_id, source_run)
                tracker.log_stage(parent_id, {}, None, own)
                self._say(f"{ps.name}: reused result of run {source_run} (force=true recomputes)")
                text = local / "text.txt"
                if text.is_file() and not self.quiet:
                    print(fit_width(f"reused {text.read_text().rstrip()} (from run "
                                    f"{source_run})"))
            else:
                outputs, stage_summary = self._compute(ps, inputs, stage_cfg, stage_dir, tracker)
                self.computed.append(ps.name)
                if outputs.get("model") is not None:  # registry facts join the stage summary
                    stage_summary.update(tracker.log_model(run_id, outputs["model"]))
                    _write_json(stage_dir / "logged" / "artifacts" / "summary.json", stage_summary)
                seconds = time.perf_counter() - started
                # the stage's verdict and headline figures are metrics too (fault_detected 0/1)
                metrics = {**headline_metrics(stage_summary), **outputs.get("metrics", {}),
                           "seconds": seconds}
                tracker.log_stage(run_id, metrics, stage_dir / "files")
                digests = {name: artifacts.digest(outputs[name], t) for name, t in sd.makes.items()}
                own = _stage_tags(outputs.get("tags"), ps.name)
                verdicts = verdict_tags(stage_summary)
                tracker.log_stage(run_id, {}, stage_dir / "logged", {
                    COMPUTED_TAG: "true", **{f"{DIGEST_TAG}.{n}": d for n, d in digests.items()},
                    **own, STAGE_TAGS: ",".join(own), **verdicts,
                    DESCRIPTION_TAG: description(f"{ps.name} ({sd.name})", verdicts)})
                tracker.log_stage(parent_id, {}, None, own)
            self.verdicts.update(verdicts)
            tracker.end(run_id, "FINISHED")
        except BaseException:
            end_quietly(tracker, run_id, "FAILED")
            raise
        info["seconds"] = round(time.perf_counter() - started, 3)
        info["reused"] = reuse is not None
        info["summary"] = stage_summary
        summary["stages"][ps.name] = info
        summary["run_ids"][ps.name] = run_id
        if headline:
            summary.update(stage_summary)
        for name in sd.makes:
            if (producer := reuse.run_id if reuse is not None else run_id) is not None:
                self.producers[name] = str(producer)
            produced[name] = outputs[name]
            fingerprints[name] = digests[name]

    def _compute(self, ps: PlannedStage, inputs: dict[str, Any], stage_cfg: DictConfig,
                 stage_dir: Path, tracker: Any = None) -> tuple[dict[str, Any], dict[str, Any]]:
        sd = ps.definition
        ctx = StageContext(stage=ps.name, plugin=sd.name, run_dir=self.run_dir, quiet=self.quiet,
                           models=tracker)
        self._say(f"{ps.name}: running {sd.name}")
        try:
            outputs = sd.fn(inputs, stage_cfg, ctx)
        except BadInput:
            raise
        except Exception as exc:
            raise StageFailed(f"stage '{ps.name}' ({sd.name}) failed: {type(exc).__name__}: {exc}"
                              ) from exc
        if not isinstance(outputs, dict):
            raise StageFailed(f"stage '{ps.name}' ({sd.name}) returned {type(outputs).__name__}, "
                              "not a dict")
        missing = [name for name in sd.makes if name not in outputs]
        unknown = [k for k in outputs if k not in sd.makes and k not in RESERVED_OUTPUTS]
        if missing or unknown:
            raise StageFailed(f"stage '{ps.name}' ({sd.name}): missing outputs {missing}, "
                              f"undeclared outputs {unknown}")
        stage_summary = dict(outputs.get("summary", {}))
        if sd.judges and "fault_detected" not in stage_summary:
            raise StageFailed(f"stage '{ps.name}' ({sd.name}) judges a robot but did not set "
                              "summary['fault_detected']")
        # Write everything into a temporary directory, then rename it: a failed stage leaves
        # nothing that a later run would trust.
        tmp = stage_dir.with_name(f".{stage_dir.name}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            logged = tmp / "logged" / "artifacts"
            for name, type_name in sd.makes.items():
                artifacts.check_type(name, type_name, outputs[name], sd.name)
                artifacts.save(outputs[name], type_name, logged, name)
            logged.mkdir(parents=True, exist_ok=True)
            _write_json(logged / "summary.json", stage_summary)
            if outputs.get("text"):
                artifacts.write_file(logged, "text.txt", str(outputs["text"]))
            for filename, value in outputs.get("files", {}).items():
                artifacts.write_file(tmp / "files", filename, value)
            if outputs.get("text"):
                artifacts.write_file(tmp / "files", "output.txt", str(outputs["text"]))
            (tmp / "files").mkdir(parents=True, exist_ok=True)
            if stage_dir.exists():
                shutil.rmtree(stage_dir)
            os.replace(tmp, stage_dir)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if outputs.get("text") and not self.quiet:
            print(fit_width(str(outputs["text"])))
        return outputs, stage_summary

    def _check_follow_ups(self, follow_ups: Mapping[str, Any]) -> None:
        """Malformed or unplannable follow-up rules fail before anything runs."""
        for after, rules in follow_ups.items():
            ok = OmegaConf.is_list(rules) and all(
                OmegaConf.is_dict(r) and {"when", "run"} <= set(r.keys()) <= {
                    "when", "run", "with"}
                and (r.get("with") is None or OmegaConf.is_dict(r.get("with"))) for r in rules)
            if not ok:
                raise PipelineError(
                    f"pipeline '{self.pipeline_name}': follow_ups.{after} must be a list of "
                    "{when: <summary key or config path>, run: <stage>, with: {<config path>: "
                    "<summary key>} (optional)}"
                )
            for rule in rules:
                if rule.run in self.stages:
                    plan(self.stages, str(rule.run), self.pipeline_name)

    def _condition(self, name: str, summary: dict[str, Any]) -> bool:
        if name in summary:
            return bool(summary[name])
        return bool(_select(self._plain, name))

    def _follow_ups(self, summary: dict[str, Any]) -> list[PlannedStage]:
        """Stages a pipeline runs after the target when a condition holds (first match)."""
        rules = (self.cfg.pipeline.get("follow_ups") or {}).get(self.target) or []
        for rule in rules:
            when, then = str(rule.get("when", "")), str(rule.get("run", ""))
            if not self._condition(when, summary):
                continue
            summary["follow_up"] = {"when": when, "run": then}
            if then not in self.stages:
                summary["follow_up"]["status"] = "not in pipeline"
                self._say(f"{when}: next step is '{then}', which pipeline "
                          f"'{self.pipeline_name}' has no stage for yet; reported only")
                return []
            done = {ps.name for ps in self.order}
            passed = {str(path): summary.get(str(key))
                      for path, key in (rule.get("with") or {}).items()}
            if passed:  # what the judging stage found, for the next, as OmegaConf sets it
                node = OmegaConf.create(self._plain)
                for path, value in passed.items():
                    OmegaConf.update(node, path, value, force_add=True)
                self._plain = as_dict(node, resolve=False)
                summary["follow_up"]["with"] = passed
            self._say(f"{when}: running follow-up stage '{then}'"
                      + (f" with {', '.join(f'{k}={v}' for k, v in passed.items())}"
                         if passed else ""))
            summary["follow_up"]["status"] = "run"
            planned = [ps for ps in plan(self.stages, then, self.pipeline_name)
                       if ps.name not in done]
            for ps in planned:  # the settings passed on are judged before the stages run
                if passed and ps.definition.check is not None:
                    ps.definition.check(OmegaConf.create(_stage_plain(
                        self._plain, ps.definition.config)))
            return planned
        return []

    # ----------------------------------------------------------------- output
    def _say(self, message: str) -> None:
        if not self.quiet:
            print(f"{self.tag}{message}", file=sys.stderr)

    def _print_summary(self, summary: dict[str, Any]) -> None:
        """The verdict first, then the headline figures, wrapped to the terminal width."""
        if self.quiet:
            return
        skip = {"run_ids", "stages", "run_dir", "code_version", "tracking_uri", "ui_command",
                "ui_runs", "ui_run", "robot", "pipeline", "stage", "status"}
        verdict = summary.get("fault_detected")
        what = (f"{self.robot} · {self.pipeline_name} · {self.target}" if self.robot != "none"
                else self.target)
        first = f"{what}: {summary['status']}"
        if isinstance(verdict, bool):
            first += "; FAULT DETECTED" if verdict else "; no fault detected"
        parts = []
        for key, value in summary.items():
            if key in skip or key == "fault_detected" or value is None or isinstance(
                    value, (dict, list)):
                continue
            if isinstance(value, bool):
                value = "yes" if value else "no"
            parts.append(f"{key}={value:.4g}" if isinstance(value, float) else f"{key}={value}")
        print(self.tag + first)
        if parts:
            print(textwrap.fill("  ".join(parts), WIDTH, initial_indent=self.tag,
                                subsequent_indent=" " * len(self.tag), break_on_hyphens=False))
        print(f"{self.tag}summary {self.run_dir / 'summary.json'}")
        if summary.get("ui_run"):
            print(f"{self.tag}runs table {summary['ui_runs']}")
            print(f"{self.tag}this run   {summary['ui_run']}")
            if "ui_command" in summary:
                print(f"{self.tag}(start the UI: {summary['ui_command']})")
