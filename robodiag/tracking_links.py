"""Links into the MLflow UI that open the machine-learning layout (not the GenAI one)."""

from __future__ import annotations

import json
import time

#: Query that makes the MLflow 3 UI show an experiment's runs table, not its GenAI view.
ML_LAYOUT = "workflowType=machine_learning"
#: The saved view of the runs table robodiag keeps in each experiment (an experiment tag
#: ``mlflow.sharedViewState.<key>``, as the UI's own "Save view" writes): the verdict columns.
VIEW_KEY = "robodiag-verdicts"
VIEW_TAG = f"mlflow.sharedViewState.{VIEW_KEY}"
VIEW_NAME = "robodiag verdicts"
#: The run tags shown as the first columns, in this order (a tag no run has is no column).
VERDICT_COLUMNS = ("verdict", "diagnosis", "rhi_level", "joint", "robot.unit", "model")
#: The UI's own columns kept after them.
UI_COLUMNS = ("Dataset", "Source", "Models")


def view_state() -> dict[str, list[str]]:
    """The runs table's layout: the verdict tags as the first columns, then the UI's own."""
    columns = [*(f"tags.`{t}`" for t in VERDICT_COLUMNS),
               *(f"attributes.`{a}`" for a in UI_COLUMNS)]
    return {"selectedColumns": columns, "columnOrder": columns}


def shared_view(created_ms: int | None = None) -> str:
    """The experiment tag's value: the saved-view record of the MLflow 3 UI (name, times,
    the layout as JSON) that also holds the layout's own keys, which UIs without named views
    read directly."""
    now = int(time.time() * 1000) if created_ms is None else int(created_ms)
    state = view_state()
    return json.dumps({"name": VIEW_NAME, "createdAt": now, "updatedAt": now,
                       "state": json.dumps(state), **state})


def view_is_current(value: str | None) -> bool:
    """Whether a stored tag value already is robodiag's view (so it is not rewritten)."""
    try:
        stored = json.loads(value or "")
        return isinstance(stored, dict) and json.loads(stored.get("state", "")) == view_state()
    except (TypeError, ValueError):
        return False


def _local_ui(uri: str) -> bool:
    """Whether the UI is ``mlflow ui`` started on this machine (a SQLite file or a database),
    not a tracking server's own."""
    from robodiag.tracking_server import is_database

    return uri.startswith("sqlite:///") or is_database(uri)


def ui_base(uri: str, port: int = 5000) -> str:
    """Where the UI of a store answers: a server's own address, or ``mlflow ui`` on this
    machine (on `port`) for the embedded store or a database the UI is started on."""
    if _local_ui(uri):
        return f"http://127.0.0.1:{int(port)}"
    return uri.rstrip("/")


def ui_links(uri: str, experiment_id: str, run_id: str | None, port: int = 5000
             ) -> dict[str, str]:
    """The runs table of the experiment (``ui_runs``) and the run itself (``ui_run``), both in
    the machine-learning layout; for the embedded store the command that starts the UI."""
    base = ui_base(uri, port)
    links = {}
    if _local_ui(uri):
        port_flag = "" if int(port) == 5000 else f" --port {int(port)}"
        links["ui_command"] = f"mlflow ui --backend-store-uri {uri}{port_flag}"
    # the runs tab's own share-link form (the experiment's bare page redirects to the runs
    # tab without the view): it opens the runs table with the verdict columns
    links["ui_runs"] = (f"{base}/#/experiments/{experiment_id}/runs?{ML_LAYOUT}"
                        f"&viewStateShareKey={VIEW_KEY}")
    if run_id:
        links["ui_run"] = f"{base}/#/experiments/{experiment_id}/runs/{run_id}?{ML_LAYOUT}"
    return links
