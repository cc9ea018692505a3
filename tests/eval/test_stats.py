"""hsuav.eval.stats: bootstrap intervals cover at their level, the paired test holds its size and
has power, and a scored run carries intervals and pairwise tests into its outputs.

Synthetic scores with a known spread: per-sequence AUCs drawn from Beta(2, 5) (bounded and
skewed like real AUCs; true mean 2/7), seeded so that every rate below is reproducible."""

import json

import numpy as np
import pytest

from hsuav.eval import bench as B
from hsuav.eval import leaderboard as lb
from hsuav.eval import stats as S
from hsuav.eval.metrics_file import read_metrics
from hsuav.testing.plugin import PLUGIN, make_moving_target_dataset

DRAWS = 400  # repeated experiments per rate; binomial sd of a 0.95 rate over 400 is 0.011


def test_bootstrap_interval_covers_the_true_mean_at_about_95_percent():
    rng = np.random.default_rng(1)
    true_mean = 2 / 7
    hits = 0
    for i in range(DRAWS):
        lo, hi = S.mean_interval(rng.beta(2, 5, 30), seed=i)
        hits += lo <= true_mean <= hi
    assert 0.92 <= hits / DRAWS <= 0.975, hits / DRAWS


def test_interval_width_shrinks_like_one_over_root_n():
    rng = np.random.default_rng(2)
    widths = {}
    for n in (25, 100):
        lo, hi = S.mean_interval(rng.normal(0, 1, n))
        widths[n] = hi - lo
    # 2 * 1.96 / sqrt(n): 0.78 and 0.39
    assert widths[25] == pytest.approx(2 * 1.96 / 5, rel=0.2)
    assert widths[25] / widths[100] == pytest.approx(2.0, rel=0.25)


def test_curve_band_is_the_columnwise_interval_and_nan_rows_are_dropped():
    rng = np.random.default_rng(3)
    curves = rng.uniform(0, 1, (12, 5))
    lo, hi = S.mean_interval(curves, seed=7)
    for k in range(5):
        lk, hk = S.mean_interval(curves[:, k], seed=7)  # same resamples, same column
        assert lo[k] == pytest.approx(lk) and hi[k] == pytest.approx(hk)
    assert (lo <= curves.mean(0)).all() and (curves.mean(0) <= hi).all()
    with_nan = np.vstack([curves, np.full((1, 5), np.nan)])
    np.testing.assert_allclose(S.mean_interval(with_nan, seed=7)[0], lo)
    # seeded: the same call gives the same interval
    np.testing.assert_array_equal(S.mean_interval(curves, seed=7)[1], hi)
    # an infinite CLE makes the upper end infinite, not NaN
    lo_i, hi_i = S.mean_interval(np.array([1.0, 2.0, np.inf]))
    assert np.isfinite(lo_i) and np.isinf(hi_i)
    assert np.isnan(S.mean_interval(np.array([np.nan]))[0])


def _paired(rng, n, shift):
    """Two trackers on the same n sequences: a shared per-sequence difficulty, own noise."""
    difficulty = rng.beta(2, 5, n)
    a = difficulty + rng.normal(0, 0.05, n)
    b = difficulty + rng.normal(0, 0.05, n) - shift
    return a, b


def test_paired_test_keeps_a_null_difference_at_about_the_nominal_rate():
    rng = np.random.default_rng(4)
    rejected = sum(S.paired_test(*_paired(rng, 30, 0.0), seed=i).p < 0.05 for i in range(DRAWS))
    assert 0.02 <= rejected / DRAWS <= 0.08, rejected / DRAWS
    # skewed, one-sided differences with mean 0 (one tracker sometimes loses the target badly)
    rng = np.random.default_rng(9)
    rejected = sum(
        S.paired_test(rng.exponential(0.1, 15) - 0.1, np.zeros(15), seed=i).p < 0.05
        for i in range(DRAWS)
    )
    assert rejected / DRAWS <= 0.09, rejected / DRAWS


def test_paired_test_rejects_a_true_difference():
    rng = np.random.default_rng(5)
    # shift 0.04 with difference sd 0.07 over 30 sequences: t about 3.1, power about 0.87
    rejected = [S.paired_test(*_paired(rng, 30, 0.04), seed=i).p < 0.05 for i in range(DRAWS)]
    assert np.mean(rejected) >= 0.8, np.mean(rejected)
    # pairing is what gives that power: the same shift is buried in the spread of difficulties
    # when the sequences are not the same (Beta(2,5) sd 0.16)
    a, b = _paired(rng, 30, 0.04)
    lo_a, hi_a = S.mean_interval(a)
    lo_b, hi_b = S.mean_interval(b)
    assert lo_a < hi_b and lo_b < hi_a  # the two intervals overlap ...
    t = S.paired_test(a, b)
    assert t.p < 0.05 and t.lo > 0  # ... but the paired difference is clearly positive


def test_paired_test_edge_cases():
    same = np.array([0.3, 0.5, 0.7])
    t = S.paired_test(same, same)
    assert t.mean_diff == 0 and t.p == 1.0  # identical trackers: no evidence at all
    t = S.paired_test(same + 0.1, same)  # the same gain on every sequence
    assert t.mean_diff == pytest.approx(0.1) and t.p < 0.01
    assert S.paired_test(same + 0.1, same, alternative="less").p == 1.0
    assert np.isnan(S.paired_test(np.array([1.0, np.inf]), np.array([1.0, 2.0])).p)
    t = S.paired_test(np.array([1.0, np.nan, 2.0]), np.array([0.5, 0.5, 1.5]))
    assert t.n == 2 and t.mean_diff == pytest.approx(0.5)
    with pytest.raises(ValueError, match="equal 1-d shapes"):
        S.paired_test(np.zeros(3), np.zeros(4))


def test_holm():
    np.testing.assert_allclose(S.holm(np.array([0.01, 0.04, 0.03])), [0.03, 0.06, 0.06])
    out = S.holm(np.array([0.5, np.nan, 0.9]))
    assert np.isnan(out[1]) and out[0] == pytest.approx(1.0) and out[2] == pytest.approx(1.0)


def test_a_scored_run_carries_intervals_and_pairwise_tests(tmp_path):
    ds = make_moving_target_dataset(tmp_path / "ds", n_seq=4, n_frames=10)
    run = tmp_path / "run"
    B.bench(ds, ["tmpl-test"], run, workers=1, plugins=[PLUGIN])
    scores = lb.score_run(run, n_resamples=200, seed=3)
    st = scores.statistics
    o, gi = scores.trackers["tmpl-test"].overall, st.overall["tmpl-test"]
    assert gi.n_sequences == 4 and gi.auc[0] <= o.auc <= gi.auc[1]
    assert gi.cle[0] <= o.cle <= gi.cle[1]
    assert gi.success[0].shape == o.success.shape
    assert set(st.per_background["tmpl-test"]) == {"sky", "wood"}
    assert set(st.per_attribute["tmpl-test"]) == {"FM", "OCC"}
    lb.write_outputs(scores)
    m = json.loads((run / "metrics.json").read_text())
    assert m["statistics"]["n_resamples"] == 200 and m["statistics"]["seed"] == 3
    assert m["statistics"]["trackers"]["tmpl-test"]["overall"]["auc"] == list(gi.auc)
    m = read_metrics(run)  # with the curves file: the bands
    assert len(m["statistics"]["trackers"]["tmpl-test"]["overall"]["success_band"][0]) == 21
    md = (run / "leaderboard.md").read_text()
    assert "AUC [95 % CI]" in md and f"{o.auc:.3f} [{gi.auc[0]:.3f}, {gi.auc[1]:.3f}]" in md
    assert "auc_ci_lo" in (run / "leaderboard.csv").read_text().splitlines()[0]
    # same seed, same intervals
    again = lb.score_run(run, n_resamples=200, seed=3).statistics.overall["tmpl-test"]
    assert again.auc == gi.auc


def test_pairwise_table_separates_a_degraded_copy(tmp_path):
    """A tracker and its jittered copy on the same sequences: the pair table reports the
    difference and calls it separated (every sequence is worse)."""
    from hsuav.eval.metrics import Summary

    rng = np.random.default_rng(6)

    def summ(auc):
        return Summary("otb", 1, 10, auc, auc, 10 * (1 - auc), auc, np.full(21, auc), np.zeros(51))

    base = rng.uniform(0.5, 0.9, 20)

    class TS:
        def __init__(self, aucs):
            self.per_sequence = {f"s{i}": summ(v) for i, v in enumerate(aucs)}
            self.per_background, self.attribute_sequences = {}, {}

    class Run:
        protocol = lb.M.get_protocol("otb")
        backgrounds = {}
        trackers = {"good": TS(base), "worse": TS(base - 0.05 - rng.uniform(0, 0.02, 20))}

    st = S.run_statistics(Run(), n_resamples=500)
    c = st.comparison("good", "worse", "auc")
    assert c.better == "good" and c.p_holm < 0.01
    assert st.comparison("good", "worse", "cle_px").better == "good"
    head, rows = S.pairwise_table(st, ["good", "worse"])
    assert rows[0][0] == "good vs worse" and rows[0][1] == "20" and rows[0][2].startswith("+0.0")
    assert "auc (good)" in rows[0][-1]
