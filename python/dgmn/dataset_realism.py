"""Cross-checks of the dataset realism test (:func:`dgmn.compare_dataset`) with scikit-learn.

The Rust side (``dgmn_measure::twosample``) reimplements the classifiers it uses; this module
runs the same grouped cross-validation with scikit-learn's own ``StratifiedGroupKFold``,
``LogisticRegression`` and ``RandomForestClassifier`` on the feature vectors that
``dgmn.compare_dataset(..., return_features=True)`` returns, so that the two can be compared.
The folds are not the same draws (the shuffles come from different generators), so the AUCs
agree within the cross-validation's own spread, not to the digit.

scikit-learn is optional: ``pip install 'dgmn[sklearn]'`` (or ``pip install scikit-learn``).
It is imported only when a function here needs it.
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = ["feature_table", "sklearn_classifier_test", "cross_check"]


def _sklearn() -> Any:
    try:
        import sklearn  # noqa: F401
        from sklearn import ensemble, linear_model, metrics, model_selection, pipeline, preprocessing
    except ImportError as e:  # pragma: no cover - the message is what matters
        raise ImportError(
            "dgmn.dataset_realism needs scikit-learn for its cross-check: "
            "pip install 'dgmn[sklearn]' (or pip install scikit-learn)"
        ) from e
    return {
        "ensemble": ensemble,
        "linear_model": linear_model,
        "metrics": metrics,
        "model_selection": model_selection,
        "pipeline": pipeline,
        "preprocessing": preprocessing,
    }


def feature_table(
    result: Mapping[str, Any], feature_set: str
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, List[str]]:
    """The rows of one feature set of a ``compare_dataset(..., return_features=True)`` result
    whose values were all measured (as the Rust tests use them): ``(X, labels, groups, names)``
    with ``labels`` True for a sample."""
    tables = result.get("features")
    if tables is None:
        raise ValueError("the result holds no features: call compare_dataset(..., return_features=True)")
    for t in tables:
        if t["feature_set"] == feature_set:
            x = np.array(
                [[np.nan if v is None else v for v in row] for row in t["rows"]], dtype=np.float64
            )
            keep = np.all(np.isfinite(x), axis=1)
            labels = np.asarray(t["labels"], dtype=bool)[keep]
            groups = np.asarray(t["groups"], dtype=np.int64)[keep]
            names = [n for n, k in zip(t["names"], keep) if k]
            return x[keep], labels, groups, names
    known = [t["feature_set"] for t in tables]
    raise ValueError(f"no feature set {feature_set!r} in the result (it has {known})")


def sklearn_classifier_test(
    features: Any,
    labels: Sequence[bool],
    groups: Sequence[int],
    *,
    classifier: str = "logistic",
    n_splits: int = 5,
    repeats: int = 3,
    seed: int = 0,
    trees: int = 100,
    c: float = 1.0,
    pooling: str = "within_fold",
) -> Dict[str, Any]:
    """The classifier two-sample test with scikit-learn: for each repeat ``r``,
    ``StratifiedGroupKFold(n_splits, shuffle=True, random_state=seed + r)`` splits the rows (a
    group never in training and test at once; ``n_splits`` clamped to the number of groups and,
    with ``pooling="within_fold"``, to the groups of the class with fewer), the classifier
    (``"logistic"``: ``StandardScaler`` + ``LogisticRegression(C=c)``; ``"forest"``:
    ``RandomForestClassifier(trees, random_state=seed + r)``) is fitted on each training fold,
    and the repeat's AUC is that of the pairs within each test fold (``"within_fold"``, the
    Rust default: ``Σ U_f / Σ n₊ n₋`` over the folds holding both classes) or of the pooled
    out-of-fold probabilities (``"pooled"``, biased below 0.5 with few groups). Returns ``auc``
    (the mean), ``repeat_aucs`` and ``folds``."""
    sk = _sklearn()
    x = np.asarray(features, dtype=np.float64)
    y = np.asarray(labels, dtype=bool)
    g = np.asarray(groups)
    if x.ndim != 2 or len(x) != len(y) or len(y) != len(g):
        raise ValueError(
            f"features {x.shape}, labels {y.shape}, groups {g.shape}: one row, label and group "
            "per sample"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("features must be finite (drop the rows with unmeasured values)")
    if y.all() or not y.any():
        raise ValueError("both classes are needed")
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    if pooling not in ("within_fold", "pooled"):
        raise ValueError(f"pooling {pooling!r} (expected 'within_fold' or 'pooled')")
    k = min(n_splits, len(np.unique(g)))
    if pooling == "within_fold":
        k = max(2, min(k, len(np.unique(g[y])), len(np.unique(g[~y]))))
    if k < 2:
        raise ValueError("at least 2 groups are needed for a grouped cross-validation")
    aucs = []
    for r in range(repeats):
        cv = sk["model_selection"].StratifiedGroupKFold(
            n_splits=k, shuffle=True, random_state=seed + r
        )
        scores = np.full(len(y), np.nan)
        u = pairs = 0.0
        for train, test in cv.split(x, y, g):
            if classifier == "logistic":
                model = sk["pipeline"].make_pipeline(
                    sk["preprocessing"].StandardScaler(),
                    sk["linear_model"].LogisticRegression(C=c, max_iter=1000),
                )
            elif classifier == "forest":
                model = sk["ensemble"].RandomForestClassifier(
                    n_estimators=trees, random_state=seed + r
                )
            else:
                raise ValueError(f"classifier {classifier!r} (expected 'logistic' or 'forest')")
            model.fit(x[train], y[train])
            scores[test] = model.predict_proba(x[test])[:, list(model.classes_).index(True)]
            n = float(y[test].sum() * (~y[test]).sum())
            if n > 0:
                u += sk["metrics"].roc_auc_score(y[test], scores[test]) * n
                pairs += n
        if pooling == "pooled":
            aucs.append(float(sk["metrics"].roc_auc_score(y, scores)))
        elif pairs == 0:
            raise ValueError("no test fold holds both classes: no pair to compare within a fold")
        else:
            aucs.append(u / pairs)
    return {"auc": float(np.mean(aucs)), "repeat_aucs": aucs, "folds": k}


def cross_check(
    result: Mapping[str, Any], *, feature_sets: Optional[Sequence[str]] = None, **options: Any
) -> List[Dict[str, Any]]:
    """Every test of a ``compare_dataset(..., return_features=True)`` result beside
    :func:`sklearn_classifier_test` on the same rows (``options`` go to it; the result's own
    folds, repeats, seed, trees and C by default): a list of dicts with ``feature_set``,
    ``classifier``, ``auc`` (Rust) and ``sklearn_auc``."""
    o = result["options"]
    defaults = {
        "n_splits": o["folds"],
        "repeats": o["repeats"],
        "seed": o["seed"],
        "trees": o["trees"],
        "c": o["logistic_c"],
        "pooling": o.get("auc_pooling", "pooled"),
    }
    defaults.update(options)
    out = []
    for t in result["tests"]:
        if feature_sets is not None and t["feature_set"] not in feature_sets:
            continue
        x, y, g, _ = feature_table(result, t["feature_set"])
        sk = sklearn_classifier_test(x, y, g, classifier=t["classifier"], **defaults)
        out.append(
            {
                "feature_set": t["feature_set"],
                "classifier": t["classifier"],
                "auc": t["auc"],
                "sklearn_auc": sk["auc"],
            }
        )
    return out
