"""Links into the MLflow UI that open the machine-learning layout (not the GenAI one)."""

from __future__ import annotations

import json

#: Query that makes the MLflow 3 UI show an experiment's runs table, not its GenAI view.
ML_LAYOUT = "workflowType=machine_learning"
#: The shared view of the runs table robodiag keeps in each experiment (an experiment tag
#: ``mlflow.sharedViewState.<key>``, as the UI's own "Share" writes): the verdict columns.
VIEW_KEY = "robodiag-verdicts"
VIEW_TAG = f"mlflow.sharedViewState.{VIEW_KEY}"
#: The run tags shown as columns, after the UI's default ones.
VERDICT_COLUMNS = ("verdict", "diagnosis", "rhi_level", "joint", "robot.unit", "model", "robot")


def shared_view() -> str:
    """The JSON of the runs table's view with the verdict tags as columns."""
    defaults = ["attributes.`Source`", "attributes.`Models`", "attributes.`Dataset`"]
    return json.dumps({"selectedColumns": [*defaults, *(f"tags.`{t}`" for t in
                                                         VERDICT_COLUMNS)]})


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
    # the experiment page's own share-link form: it opens the runs table with the view
    links["ui_runs"] = (f"{base}/#/experiments/{experiment_id}?{ML_LAYOUT}"
                        f"&viewStateShareKey={VIEW_KEY}")
    if run_id:
        links["ui_run"] = f"{base}/#/experiments/{experiment_id}/runs/{run_id}?{ML_LAYOUT}"
    return links
