"""What ties a registered model version to the training run that made it: its archive's digest.

When a stage's model is registered (`robodiag.models.log_and_register`), the SHA-256 of the
skops archive as the store holds it is recorded twice: on the training run (the record) and on
the new version. Before a model is loaded (`robodiag.models.load_registered`), the archive
fetched from the store must match its training run's record: a version registered by hand (a
skops file of an untrained estimator, given the alias), one whose archive was replaced, or one
whose run is not a robodiag training run is refused in one line, never loaded.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any

from robodiag.errors import DataError

#: Tag of the training run and of the version: SHA-256 of the version's skops archive.
DIGEST_TAG = "robodiag.model_sha256"
#: Largest archive read (a model of robodiag's classifiers is a few MiB).
MAX_ARCHIVE_BYTES = 1 << 30


def archive_digest(path: Path) -> str:
    """SHA-256 of the file at `path`, read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def fetch_archive(client: Any, uri: str, name: str, version: str | int, tmp: str) -> Path:
    """Download the skops archive of version `version` of `name` (named by its MLmodel)."""
    import mlflow.artifacts
    import yaml

    location = client.get_model_version_download_uri(name, str(version)).rstrip("/")

    def fetch(file: str) -> Path:
        return Path(mlflow.artifacts.download_artifacts(
            artifact_uri=f"{location}/{file}", dst_path=tmp, tracking_uri=uri,
            registry_uri=uri))

    flavor = (yaml.safe_load(fetch("MLmodel").read_text()).get("flavors") or {}).get(
        "sklearn") or {}
    return fetch(Path(str(flavor.get("pickled_model", "model.skops"))).name)


def record(client: Any, uri: str, name: str, version: str | int, run_id: str) -> str:
    """Record the digest of a newly registered version's archive on its training run and on
    the version; returns it."""
    with tempfile.TemporaryDirectory() as tmp:
        digest = archive_digest(fetch_archive(client, uri, name, version, tmp))
    client.set_tag(run_id, DIGEST_TAG, digest)
    client.set_model_version_tag(name, str(version), DIGEST_TAG, digest)
    return digest


def verify(client: Any, mv: Any, archive: Path, where: str) -> None:
    """DataError unless `archive` (the fetched skops file of version `mv`) matches the digest
    its training run recorded, and that run is a robodiag training run."""
    from robodiag.filecheck import check_regular_file

    check_regular_file(archive, f"{where}: its archive", MAX_ARCHIVE_BYTES,
                       limit_name="the model archive limit")
    if not mv.run_id:
        raise DataError(f"{where} has no training run (it was registered by hand); robodiag "
                        "loads only models its training stage registered: train it again")
    try:
        run = client.get_run(mv.run_id)
    except Exception:  # noqa: BLE001 - a run id that names no run
        raise DataError(f"{where} names training run {mv.run_id}, which the store does not "
                        "hold; train it again") from None
    recorded = run.data.tags.get(DIGEST_TAG)
    if not recorded:
        raise DataError(f"{where}: its run {mv.run_id} is not a robodiag training run (it "
                        "recorded no model digest); robodiag loads only models its training "
                        "stage registered: train it again")
    actual = archive_digest(archive)
    tagged = (mv.tags or {}).get(DIGEST_TAG)
    if actual != recorded or (tagged is not None and tagged != recorded):
        raise DataError(f"{where}: its archive (sha256 {actual[:12]}...) is not the one its "
                        f"training run {mv.run_id} recorded ({recorded[:12]}...); it was "
                        "replaced or registered by hand: train it again")
