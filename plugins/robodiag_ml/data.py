"""Labelled operations: class labels from a Recording, seeded stratified splits."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from robodiag.errors import DataError
from robodiag.recording import Recording


def labelled(rec: Recording, classes: list[str] | None, artifact: str, needed: int
             ) -> tuple[Recording, np.ndarray]:
    """The operations of `classes` (None: every class) and their labels (``condition``).

    DataError when a configured class has no operation, fewer than two classes remain, or a
    class has fewer than `needed` operations (the split needs that many).
    """
    if "condition" not in rec.labels:
        raise DataError(f"{artifact} has no 'condition' labels; each operation needs its class")
    y = np.asarray(rec.labels["condition"]).astype(str)
    found = sorted(set(y.tolist()))
    if classes is not None:
        missing = [c for c in classes if c not in found]
        if missing:
            raise DataError(f"class '{missing[0]}' has no operations in {artifact}; classes "
                            f"there: {', '.join(found)}; fix the classes setting or the data")
        keep = np.isin(y, classes)
        rec, y = rec.select_cycles(np.flatnonzero(keep)), y[keep]
        found = sorted(set(y.tolist()))
    if len(found) < 2:
        raise DataError(f"{artifact} holds {len(found)} class(es) ({', '.join(found)}); "
                        "a classifier needs at least two")
    counts = {c: int((y == c).sum()) for c in found}
    few = {c: n for c, n in counts.items() if n < needed}
    if few:
        c, n = next(iter(few.items()))
        raise DataError(f"class '{c}' has {n} operation(s) in {artifact}; the split needs >= "
                        f"{needed} per class; acquire more operations")
    return rec, y


def holdout(y: np.ndarray, test_size: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seeded stratified (train, test) indices."""
    from sklearn.model_selection import train_test_split

    idx = np.arange(len(y))
    train, test = train_test_split(idx, test_size=test_size, random_state=seed, stratify=y)
    return np.sort(train), np.sort(test)


def folds(y: np.ndarray, cv_folds: int, test_size: float, seed: int
          ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Seeded stratified k-fold (cv_folds >= 2) or one holdout split (cv_folds = 0)."""
    if cv_folds == 0:
        yield holdout(y, test_size, seed)
        return
    from sklearn.model_selection import StratifiedKFold

    splitter = StratifiedKFold(n_splits=cv_folds, shuffle=True, random_state=seed)
    yield from splitter.split(np.zeros(len(y)), y)
