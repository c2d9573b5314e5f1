"""The trial statistics against scipy.stats as the reference: Wilson intervals, exact McNemar, Student t
and percentile-bootstrap intervals."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sstats

from neurojax.experiments import stats
from neurojax.sweeps import report


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 2000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_equals_scipy(kn):
    k, n = kn
    ref = sstats.binomtest(k, n).proportion_ci(0.95, method="wilson")
    lo, hi = stats.wilson_ci(k, n, stats._z(0.95))
    assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 300), st.integers(0, 300))
def test_mcnemar_equals_scipy_exact_binomial(b, c):
    ref = sstats.binomtest(b, b + c, 0.5).pvalue if b + c else 1.0
    assert report.mcnemar_p(b, c) == pytest.approx(ref, rel=1e-9, abs=1e-300)


@pytest.mark.parametrize("level", [0.9, 0.95, 0.99])
def test_t_interval_equals_scipy(level):
    x = np.random.default_rng(7).normal(3.0, 2.0, 37)
    est = stats.mean_ci(x, level, method="t")
    lo, hi = sstats.t.interval(level, x.size - 1, loc=x.mean(), scale=sstats.sem(x))
    assert est.lo == pytest.approx(lo, rel=1e-12) and est.hi == pytest.approx(hi, rel=1e-12)


@pytest.mark.parametrize("stat", ["mean", "median"])
def test_percentile_bootstrap_agrees_with_scipy(stat):
    """Different resampling streams, so the intervals agree to Monte-Carlo error: within 3 % of the width."""
    x = np.random.default_rng(11).exponential(4.0, 400)
    ours = (stats.mean_ci(x, method="bootstrap", n_boot=20000) if stat == "mean"
            else stats.median_ci(x, n_boot=20000))
    ref = sstats.bootstrap((x,), getattr(np, stat), n_resamples=20000, method="percentile",
                           random_state=np.random.default_rng(1)).confidence_interval
    width = ref.high - ref.low
    assert abs(ours.lo - ref.low) < 0.03 * width and abs(ours.hi - ref.high) < 0.03 * width
