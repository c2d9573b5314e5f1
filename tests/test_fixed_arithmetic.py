"""Fixed-point arithmetic and the Loihi LIF step against a plain numpy (int64) reference."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neurojax.engine import fixed
from neurojax.engine.neurons import loihi_lif
from neurojax.engine.neurons.loihi_lif import LIFParams, LIFState

I24 = st.integers(-(1 << 23) + 1, (1 << 23))
K = st.integers(0, 4096)


def ref_decay(x, k):
    p = np.int64(x) * (4096 - np.int64(k))
    return int(np.sign(p) * (abs(p) >> 12))


def ref_wrap(x):
    return x - (1 << 24) if x > (1 << 23) else x + (1 << 24) if x <= -(1 << 23) else x


def ref_lif(du, dv, vth, bias_mant, bias_exp, period, interval, offset, u, v, end, a, t):
    """One neuron, one step, written from the Lava rules with Python integers."""
    if interval > 0 and t % interval == offset % interval:
        u = v = 0
    u = ref_wrap(np.int32(ref_decay(u, du + 1) + (a << 6)).item())
    bias = bias_mant << bias_exp if bias_exp >= 0 else bias_mant >> -bias_exp
    if end < t:
        v = int(np.clip(ref_decay(v, dv) + u + bias, -(1 << 23) + 1, (1 << 23) - 1))
    s = v > (vth << 6)
    if s:
        v, end = 0, t + period
    return s, u, v, end


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(I24, K), min_size=1, max_size=64))
def test_decay12_exact(pairs):
    x = np.array([p[0] for p in pairs], np.int32)
    k = np.array([p[1] for p in pairs], np.int32)
    got = np.asarray(fixed.decay12(jnp.asarray(x), jnp.asarray(k)))
    assert got.tolist() == [ref_decay(a, b) for a, b in zip(x.tolist(), k.tolist())]


def test_decay12_limits():
    x = jnp.array([(1 << 23), -(1 << 23) + 1, 4095, -4095, 4096, 1, -1, 0] * 5, jnp.int32)
    k = jnp.array([0] * 8 + [1] * 8 + [2048] * 8 + [4095] * 8 + [4096] * 8, jnp.int32)
    got = np.asarray(fixed.decay12(x, k))
    assert got.tolist() == [ref_decay(a, b) for a, b in zip(np.asarray(x).tolist(), np.asarray(k).tolist())]


@settings(deadline=None)
@given(st.lists(st.integers(-(1 << 25), 1 << 25), min_size=1, max_size=64))
def test_wrap24(xs):
    got = np.asarray(fixed.wrap24(jnp.asarray(xs, jnp.int32)))
    assert got.tolist() == [ref_wrap(x) for x in xs]


def test_wrap24_edges():
    xs = [(1 << 23), (1 << 23) + 1, -(1 << 23), -(1 << 23) + 1, 0]
    assert np.asarray(fixed.wrap24(jnp.asarray(xs, jnp.int32))).tolist() == [ref_wrap(x) for x in xs]


neuron = st.fixed_dictionaries(dict(
    du=st.integers(0, 4095), dv=st.integers(0, 4095), vth=st.integers(0, (1 << 17) - 1),
    bias_mant=st.integers(-4096, 4095), bias_exp=st.integers(-8, 7),
    period=st.integers(0, 5), interval=st.integers(0, 4), offset=st.integers(0, 5)))


@settings(max_examples=150, deadline=None)
@given(neuron, st.lists(st.tuples(I24, st.integers(-(1 << 23) + 1, (1 << 23) - 1),
                                  st.integers(-(1 << 17), 1 << 17)), min_size=1, max_size=16),
       st.integers(1, 6))
def test_lif_step_matches_reference_at_limits(n, cells, steps):
    """Random parameters, states near the wrap and saturation limits, large inputs, several steps."""
    N = len(cells)
    p = LIFParams(*(jnp.asarray(x, jnp.int32) for x in (n["du"], n["dv"], n["vth"], n["bias_mant"],
                                                          n["bias_exp"], n["interval"], n["offset"],
                                                          n["period"])))
    u = np.array([c[0] for c in cells], np.int64)
    v = np.array([c[1] for c in cells], np.int64)
    a = np.array([c[2] for c in cells], np.int64)
    state = LIFState(jnp.asarray(u, jnp.int32), jnp.asarray(v, jnp.int32), jnp.zeros(N, jnp.int32))
    ref = [(int(u[i]), int(v[i]), 0) for i in range(N)]
    step = jax.jit(loihi_lif.step)
    with jax.numpy_dtype_promotion("strict"):
        for t in range(1, steps + 1):
            s, state = step(p, state, jnp.asarray(a, jnp.int32), jnp.int32(t))
            for i in range(N):
                rs, ru, rv, re = ref_lif(n["du"], n["dv"], n["vth"], n["bias_mant"], n["bias_exp"],
                                         n["period"], n["interval"], n["offset"], *ref[i], int(a[i]), t)
                ref[i] = (ru, rv, re)
                assert bool(s[i]) == rs and int(state.u[i]) == ru and int(state.v[i]) == rv, (t, i)


@pytest.mark.parametrize("numerics", ["fixed", "float"])
def test_static_neuron_shortcuts_equal_the_full_step(numerics):
    """A spec with reset_interval 0 or 1 or refractory_period 0 lets the step skip the reset test, the
    state read or the refractory hold: on random states and inputs the result equals the full step's."""
    import jax.numpy as jnp
    from neurojax.engine.neurons import float_lif, loihi_lif
    from neurojax.engine.neurons.spec import LIF, LIFReset, reset_mode

    model = loihi_lif if numerics == "fixed" else float_lif
    rng = np.random.default_rng(0)
    for spec in (LIF(64, du=800, dv=300, vth=5), LIFReset(64, du=1000, dv=3300, vth=3, reset_interval=1)):
        p = model.params(spec)
        s0 = model.init(spec)
        scale = 1 if numerics == "fixed" else 1 / 64
        s = s0._replace(u=jnp.asarray(rng.integers(-5000, 5000, 64) * scale, s0.u.dtype),
                        v=jnp.asarray(rng.integers(0, 400, 64) * scale, s0.v.dtype))
        a = jnp.asarray(rng.integers(-20, 40, 64), jnp.int32 if numerics == "fixed" else jnp.float32)
        for t in (1, 2, 7):
            full = model.step(p, s, a, jnp.int32(t))
            fast = model.step(p, s, a, jnp.int32(t), resets=reset_mode(spec), refractory=False)
            (s_full, st_full), (s_fast, st_fast) = full, fast
            assert np.array_equal(s_full, s_fast) and s_full.any() and not s_full.all()
            assert np.array_equal(st_full.u, st_fast.u) and np.array_equal(st_full.v, st_fast.v)
            assert np.array_equal(st_fast.end, s.end)   # never read without a refractory period
        assert reset_mode(spec) == ("always" if spec.reset_interval == 1 else "never")
