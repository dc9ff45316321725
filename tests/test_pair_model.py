"""Pair features and the learned pair classifier (``tracks.groups=learned``): hand-computed
features, a toy fit with a known answer, and pairs that must and must not link."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from test_ours_groups import _rows, _walk

from groupleader.cli.main import cli
from groupleader.roles.ours_groups import decide
from groupleader.roles.pair_features import FEATURES, lag_correlation, longest_run, pair_features, settings
from groupleader.roles.pair_model import SHIPPED, PairModel, fit, fit_logistic, learned_links, load, sigmoid
from groupleader.roles.params import TracksParams


def test_features_of_a_three_sample_pair_by_hand():
    # fps 1, three frames; 1 walks along x at 1 m/s; 2 beside at 0.85 m (0.5 heights), then
    # 2.55 m (1.5 heights) on the last frame. Velocities over +-1 row (0.8 s window -> 1 row).
    path = {1: lambda f: (float(f), 0.0), 2: lambda f: (float(f), (0.85, 0.85, 2.55)[f])}
    feats = pair_features(*_rows(path, [0, 1, 2]), fps=1.0)
    assert feats.pairs.tolist() == [[1, 2]]
    got = dict(zip(FEATURES, feats.x[0]))
    # 2's velocity (m/s): (1, 0), (1, 0.85) (over two rows), (1, 1.7); 1's: (1, 0)
    dy = np.array([0.0, 0.85, 1.7])
    sb = np.hypot(1.0, dy)
    cos = 1.0 / sb
    rel = np.abs(1.0 - sb) / (0.5 * (1.0 + sb))
    want = {"log_common": np.log(4.0), "walk_share": 1.0,
            "log_dist_median": np.log(0.5), "log_dist_q10": np.log(0.5), "log_dist_q90": np.log(0.5 + 0.8 * 1.0),
            "near_share": 2 / 3, "wide_share": 2 / 3,  # 1.5 heights is past 1.47
            # |dv| = 0, 0.85, 1.7 m/s against 0.8 x the mean speed: 0.8 x 1.16 m/s = 0.93 (row 1), 1.19 (row 2)
            "velocity_share": 2 / 3, "together_share": 2 / 3, "log_together": np.log(3.0),
            "heading": cos.mean(), "speed_diff": rel[1],
            "lag_corr": 1.0,  # 1's last heading (1, 0) against 2's first: tau = -2 rows
            "stand_near_share": 0.0, "nearest_share": 1.0, "log_longest": np.log(3.0)}
    for name in FEATURES:
        assert got[name] == pytest.approx(want[name]), name
    assert feats.together[0] == pytest.approx(2.0)


def test_lag_correlation_finds_the_follower_delay():
    east, north = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    ua = np.array([east] * 3 + [north] * 5)  # a turns north on row 3
    ub = np.array([east] * 5 + [north] * 3)  # b two rows later
    # C(2) pairs a(t) with b(t + 2): every one agrees
    assert lag_correlation(ua, ub, 2) == pytest.approx(1.0)
    assert lag_correlation(ua, ub, 1) == pytest.approx(6 / 7)  # C(1): one of seven disagrees
    assert lag_correlation(ua, ub, 0) == pytest.approx(6 / 8)
    nan = np.full((4, 2), np.nan)
    assert lag_correlation(nan, nan, 2) == 0.0  # nobody walks: no evidence
    assert longest_run(np.array([1, 1, 0, 1, 1, 1, 0], bool)) == 3 and longest_run(np.zeros(3, bool)) == 0


def test_fit_recovers_the_signs_and_is_a_stationary_point():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 3))
    y = (2.0 * x[:, 0] - 1.0 * x[:, 1] > 0).astype(float)  # column 2 is noise
    w, b = fit_logistic(x, y, l2=1.0)
    assert w[0] > 0 > w[1] and abs(w[2]) < 0.2 * abs(w[1])
    # the penalised log loss is at its minimum: its gradient vanishes
    prob = sigmoid(x @ w + b)
    np.testing.assert_allclose(x.T @ (prob - y) + 1.0 * w, 0.0, atol=1e-8)
    assert abs(np.sum(prob - y)) < 1e-8
    # deterministic, and a stronger penalty shrinks the weights
    assert (w == fit_logistic(x, y, l2=1.0)[0]).all()
    assert np.abs(fit_logistic(x, y, l2=100.0)[0]).sum() < np.abs(w).sum()
    # doubling a sample's weight = the sample twice
    w2, b2 = fit_logistic(np.r_[x, x[:1]], np.r_[y, y[:1]], l2=1.0)
    weight = np.ones(len(y))
    weight[0] = 2.0
    w3, b3 = fit_logistic(x, y, l2=1.0, weight=weight)
    np.testing.assert_allclose(np.r_[w2, b2], np.r_[w3, b3], atol=1e-9)


PEOPLE = {1: _walk(0.0), 2: _walk(0.8),  # abreast 0.8 m apart at 1.3 m/s for 20 s: a group
          3: lambda f: (30.0 - 1.3 * f / 25.0, 2.0),  # walks past them the other way
          4: _walk(3.2, speed=0.9)}  # slower, 3 m off to the side


def test_the_shipped_model_links_a_pair_abreast_and_no_stranger():
    frames = np.arange(1, 501)
    p = TracksParams(groups="learned")
    links, tracks = learned_links(*_rows(PEOPLE, frames), fps=25.0, params=p)
    assert {(k.a, k.b) for k in links} == {(1, 2)}
    assert links[0].together == pytest.approx(20.0)
    logic = decide(*_rows(PEOPLE, frames), fps=25.0, tracks=p)
    assert logic.group_of == {1: 0, 2: 0} and logic.primary == 0
    feats = pair_features(*_rows(PEOPLE, frames), fps=25.0, params=p)
    prob = dict(zip(map(tuple, feats.pairs.tolist()), load().probability(feats.x)))
    assert prob[(1, 2)] > 0.9 and max(v for k, v in prob.items() if k != (1, 2)) < 0.1


def _model(tmp_path, **changes) -> str:
    # links on near_share alone: p = sigmoid(10 (near_share - 0.5))
    n = len(FEATURES)
    w = [0.0] * n
    w[FEATURES.index("near_share")] = 10.0
    model = PairModel(FEATURES, (0.0,) * n, (1.0,) * n, tuple(w), -5.0, 0.5, 1.0, settings(TracksParams()), {})
    path = tmp_path / "model.json"
    dataclasses.replace(model, **changes).save(path)
    return str(path)


def test_a_model_file_its_threshold_and_its_feature_settings(tmp_path):
    frames = np.arange(1, 251)
    # 1-2 within 1.5 m (0.88 heights) all along; 1-5 for 40 % of the time, then 3.4 m apart; 2-5 never
    people = {1: _walk(0.0), 2: _walk(0.8), 5: lambda f: (1.3 * f / 25.0, -1.2 if f <= 100 else -3.4)}
    p = TracksParams(groups="learned", pair_model=_model(tmp_path))
    assert {(k.a, k.b) for k in learned_links(*_rows(people, frames), fps=25.0, params=p)[0]} == {(1, 2)}
    # tau 0.1 instead of the file's 0.5: near_share 0.4 gives p = 0.27, linked
    low = dataclasses.replace(p, pair_tau=0.1)
    assert {(k.a, k.b) for k in learned_links(*_rows(people, frames), fps=25.0, params=low)[0]} == {(1, 2), (1, 5)}
    with pytest.raises(ValueError, match="pair_near"):
        learned_links(*_rows(people, frames), fps=25.0, params=dataclasses.replace(p, pair_near=0.7))
    assert load(p.pair_model).tau == 0.5


def test_fit_wraps_standardisation_and_the_shipped_file_says_how_it_was_made():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, len(FEATURES))) * 5 + 3
    y = (x[:, 0] > 3).astype(int)
    model = fit(x, y, l2=1.0, tau=0.5, settings={}, provenance={})
    assert model.weights[0] > 0
    assert ((model.probability(x) >= 0.5) == y.astype(bool)).mean() > 0.95
    shipped = json.loads(SHIPPED.read_text())
    assert shipped["provenance"]["trained_on"] == ["ETH", "Hotel", "Zara01"]
    assert "groups_learned.py" in shipped["provenance"]["command"]
    assert shipped["settings"] == settings(TracksParams())


def test_analyze_tracks_learned(tmp_path):
    lines = []
    for f in range(1, 501, 10):  # a sample every 0.4 s
        for pid, where in sorted(PEOPLE.items()):
            x, y = where(f)
            lines.append(f"{f} {pid} {x:.4f} 0 {y:.4f} 0 0 0\n")
    (tmp_path / "obsmat.txt").write_text("".join(lines))
    res = CliRunner().invoke(cli, ["analyze-tracks", str(tmp_path / "obsmat.txt"), "--pedestrians", "--set",
                                   "tracks.groups=learned", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    import csv

    with open(tmp_path / "r" / "groups.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["track_id"] for r in rows} == {"1", "2"} and len({r["group_id"] for r in rows}) == 1
