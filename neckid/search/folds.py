"""Cross-validation folds for neckid's searches.

Strategies (``cv.strategy`` in a grid config):

``kfold``
    scikit-learn's ``KFold(n_splits)`` with its default ``shuffle=False``: what
    ``GridSearchCV(cv=None)`` does, and so what the thesis's Table 5.3 search did.
    PITFALL: on data stored pose by pose (sorted by inclination level, as every
    collection grid is), contiguous folds hold out whole inclination levels, so
    the "CV score" measures extrapolation to unseen inclinations, not
    interpolation. The thesis-faithful config keeps it on purpose and says so.
``kfold-shuffled``
    ``KFold(shuffle=True, random_state=seed)``: samples of one pose land in both
    train and test folds, so the score is optimistic (near-duplicates leak).
``group``
    ``GroupKFold`` on the commanded pose (``pose_id``): no pose straddles a fold.
``group-shuffled``
    shuffled grouped folds: whole poses, assigned to folds at random (seeded), in
    sizes as equal as the poses allow. neckid's own searches use this.
``split``
    one fold: the dataset's own ``split`` column (train -> fit, val -> score), as in
    the thesis's 70/30 runs (Section 5.3.2).
"""

from __future__ import annotations

import numpy as np

from neckid.errors import ConfigError

__all__ = ["STRATEGIES", "make_folds", "fold_note"]

STRATEGIES = ("kfold", "kfold-shuffled", "group", "group-shuffled", "split")

_NOTES = {
    "kfold": ("KFold without shuffling (GridSearchCV's default): on pose-sorted data each fold "
              "holds out contiguous poses (whole inclination levels), so the CV score measures "
              "extrapolation to unseen inclinations"),
    "kfold-shuffled": "shuffled KFold: samples of one pose fall in train and test folds (optimistic)",
    "group": "GroupKFold by commanded pose: no pose straddles train and test",
    "group-shuffled": "shuffled folds of whole commanded poses (seeded): no pose straddles train and test",
    "split": "the dataset's own grouped train/val split (one fold)",
}


def fold_note(strategy: str) -> str:
    """One sentence saying what a fold strategy's score measures (goes into results)."""
    return _NOTES[strategy]


def make_folds(strategy: str, n_splits: int, *, groups: np.ndarray | None = None,
               split: np.ndarray | None = None, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """(train_idx, test_idx) pairs over rows 0..n-1, in row order within each.

    Args:
        strategy: one of :data:`STRATEGIES`.
        n_splits: folds (ignored for ``split``).
        groups: group key per row (pose ids); required for ``kfold*`` too, for n.
        split: "train"/"val" per row, for ``split``.
        seed: for the shuffled strategies.
    """
    if strategy not in STRATEGIES:
        raise ConfigError(f"cv.strategy: expected one of {', '.join(STRATEGIES)}, got {strategy!r}")
    if groups is None:
        raise ConfigError("make_folds: groups (pose ids) are required")
    groups = np.asarray(groups)
    n = groups.shape[0]
    rows = np.arange(n)
    if strategy == "split":
        if split is None:
            raise ConfigError("cv.strategy 'split' needs the dataset's split column")
        split = np.asarray(split)
        tr, te = rows[split == "train"], rows[split == "val"]
        if tr.size == 0 or te.size == 0:
            raise ConfigError("cv.strategy 'split': the dataset has no train or no val rows")
        return [(tr, te)]
    if not isinstance(n_splits, (int, np.integer)) or n_splits < 2:
        raise ConfigError(f"cv.n_splits: must be an integer >= 2, got {n_splits!r}")
    from sklearn.model_selection import GroupKFold, KFold

    if strategy == "kfold":
        return [(a, b) for a, b in KFold(n_splits).split(rows)]
    if strategy == "kfold-shuffled":
        return [(a, b) for a, b in KFold(n_splits, shuffle=True, random_state=seed).split(rows)]
    unique = np.unique(groups)
    if unique.size < n_splits:
        raise ConfigError(f"cv.n_splits={n_splits}: only {unique.size} poses to split")
    if strategy == "group":
        return [(a, b) for a, b in GroupKFold(n_splits).split(rows, groups=groups)]
    rng = np.random.default_rng(seed)
    order = rng.permutation(unique)
    fold_of = {g: k % n_splits for k, g in enumerate(order)}
    fold = np.array([fold_of[g] for g in groups.tolist()])
    return [(rows[fold != k], rows[fold == k]) for k in range(n_splits)]
