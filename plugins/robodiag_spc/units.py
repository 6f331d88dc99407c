"""The baselines of several units of one robot type, for a monitor watching them side by side:
each unit's own, the latest its ``+stage=baseline robot.unit=<id>`` computed in the store."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robodiag import artifacts
from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.robot.schema import UNIT_NAME
from robodiag.tracking import COMPUTED_TAG, DIGEST_TAG

BASELINE = "spc_baseline"


def unit_list(node: Any) -> list[str]:
    """``monitor.units`` as unit ids (plain names, no repeats); [] when unset."""
    if node is None:
        return []
    units = [node] if isinstance(node, str) else list(node)
    for unit in units:
        if not isinstance(unit, str) or not UNIT_NAME.fullmatch(unit):
            raise ConfigError(f"monitor.units: {str(unit)[:80]!r} is not a plain unit name "
                              "(letters, digits, '-', '_', '.'), e.g. monitor.units=[cell3-arm07,"
                              "cell3-arm08]")
    if len(set(units)) != len(units):
        raise ConfigError(f"monitor.units: a unit is listed twice in {units}")
    return units


def stored_baseline(ctx: StageContext, robot: str, unit: str, where: Path) -> Any:
    """The latest spc baseline computed for `unit` of `robot` in the store, checked against
    the digest its run recorded; ConfigError with the command that builds it when none."""
    import mlflow.artifacts

    build = (f"build it: python -m robodiag +robot={robot} +stage=baseline robot.unit={unit} "
             "(with that unit's own healthy cycles)")
    if ctx.tracking_uri is None:
        raise ConfigError(f"monitor.units: unit '{unit}' needs its baseline from the tracking "
                          "store, and tracking is off; " + build)
    runs = ctx.search_runs(
        f"tags.robot = '{robot}' and tags.plugin = 'spc.baseline' and "
        f"tags.`robot.unit` = '{unit}' and tags.`{COMPUTED_TAG}` = 'true' and "
        "attributes.status = 'FINISHED'", max_results=1)
    if not runs:
        raise ConfigError(f"monitor.units: unit '{unit}' of {robot} has no spc baseline in the "
                          f"store {ctx.tracking_uri}; {build}")
    run = runs[0]
    name = f"{BASELINE}{artifacts.suffix(BASELINE)}"
    folder = where / unit
    folder.mkdir(parents=True, exist_ok=True)
    path = mlflow.artifacts.download_artifacts(
        run_id=run.run_id, artifact_path=f"artifacts/{name}", dst_path=str(folder),
        tracking_uri=ctx.tracking_uri)
    return artifacts.load(Path(path), BASELINE, expected=run.tags.get(f"{DIGEST_TAG}.{BASELINE}"))
