"""A logistic-regression pair classifier over :mod:`groupleader.roles.pair_features` (ours).

The probability that two people walk in one group is ``sigmoid(b + w . z)`` of the pair's
features ``z`` standardised by the training mean and spread, fitted with an L2 penalty on ``w``
by Newton's method (iteratively reweighted least squares), which is deterministic: the same
labelled pairs give the same coefficients to the last bit on one machine. A pair is linked at
``p >= tau``; groups are the connected components of the links (as ``tracks.groups=pairs``).
Yamaguchi, Berg, Ortiz and Berg 2011 ("Who are you with and where are you going?", CVPR) train
a linear classifier on such pair features the same way, on labelled sequences.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from groupleader.roles.pair_evidence import PairLink
from groupleader.roles.pair_features import FEATURES, pair_features, settings

#: The model ``tracks.groups=learned`` uses unless ``tracks.pair_model`` names another file.
SHIPPED = Path(__file__).with_name("pair_model.json")


def sigmoid(t: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * t))  # no overflow for large |t|


def fit_logistic(x: np.ndarray, y: np.ndarray, *, l2: float, weight: np.ndarray | None = None,
                 iterations: int = 100, tol: float = 1e-10) -> tuple[np.ndarray, float]:
    """(w, b) minimising the (``weight``-ed) sum of log losses + l2 / 2 * |w|^2 (b not
    penalised), by Newton steps from zero; ``x`` (N, D), ``y`` (N,) in {0, 1}."""
    n, d = x.shape
    weight = np.ones(n) if weight is None else np.asarray(weight, float)
    a = np.c_[x, np.ones(n)]
    theta = np.zeros(d + 1)
    penalty = np.full(d + 1, float(l2))
    penalty[-1] = 0.0
    for _ in range(iterations):
        prob = sigmoid(a @ theta)
        grad = a.T @ (weight * (prob - y)) + penalty * theta
        hess = (a * (weight * prob * (1 - prob))[:, None]).T @ a + np.diag(penalty) + 1e-12 * np.eye(d + 1)
        step = np.linalg.solve(hess, grad)
        theta -= step
        if np.abs(step).max() < tol:
            break
    return theta[:-1], float(theta[-1])


@dataclass(frozen=True)
class PairModel:
    """Coefficients on standardised features, the link threshold ``tau``, the feature settings
    they were fitted with (``settings``, :func:`groupleader.roles.pair_features.settings`) and
    how they were produced (``provenance``: free text, training sequences, command)."""

    features: tuple
    mean: tuple
    scale: tuple
    weights: tuple
    bias: float
    tau: float
    l2: float
    settings: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    def probability(self, x: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, float) - np.array(self.mean)) / np.array(self.scale)
        return sigmoid(z @ np.array(self.weights) + self.bias)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self), indent=1) + "\n")


def fit(x: np.ndarray, y: np.ndarray, *, l2: float, tau: float, settings: dict, provenance: dict,
        weight: np.ndarray | None = None) -> PairModel:
    """A :class:`PairModel` from labelled pairs (features standardised on these pairs)."""
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale[scale <= 0] = 1.0  # a constant feature carries no weight
    w, b = fit_logistic((x - mean) / scale, y.astype(float), l2=l2, weight=weight)
    return PairModel(tuple(FEATURES), tuple(mean.tolist()), tuple(scale.tolist()), tuple(w.tolist()), b, float(tau),
                     float(l2), dict(settings), dict(provenance))


def load(path: str | Path = SHIPPED) -> PairModel:
    data = json.loads(Path(path).read_text())
    model = PairModel(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
    if tuple(model.features) != FEATURES:
        raise ValueError(f"{path}: fitted on features {model.features}, this version computes {FEATURES}")
    return model


def learned_links(frame: np.ndarray, ids: np.ndarray, xywh: np.ndarray, *, fps: float, params) -> tuple[list, dict]:
    """``tracks.groups=learned``: the candidate pairs the model links (as
    :class:`groupleader.roles.pair_evidence.PairLink`, ``together`` their seconds walking together)
    and the tracks; the model is ``params.pair_model`` or the shipped one, and must have been
    fitted with the feature settings of ``params``."""
    path = params.pair_model or SHIPPED
    model = load(path)
    wanted = settings(params)
    differ = {k: (model.settings.get(k), v) for k, v in wanted.items() if model.settings.get(k) != v}
    if differ:
        raise ValueError(f"{path} was fitted with other feature settings (fitted, now): {differ}; refit it "
                         "(benchmarks/groups_learned.py) or set them back")
    feats = pair_features(frame, ids, xywh, fps=fps, params=params)
    tau = params.pair_tau or model.tau
    prob = model.probability(feats.x) if len(feats.x) else np.zeros(0)
    links = [PairLink(int(a), int(b), 0.0, float(t), 0.0, linked=True)
             for (a, b), q, t in zip(feats.pairs.tolist(), prob, feats.together) if q >= tau]
    return links, feats.tracks
