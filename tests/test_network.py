"""Network building, delays, batching, retracing and error messages."""
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import neurojax as nj
from neurojax.engine import kernels
from neurojax.engine.connections import (AllToAll, BlockSum, Conv2d, Convolution, Dense, OneToOne, Sparse)
from neurojax.engine.network import Connect, NetworkSpec, build, run
from neurojax.engine.neurons import LIF, LIFRefractory, LIFReset


def chain(k: int, numerics="fixed"):
    """input -> p0 -> p1 -> ... -> p{k-1}, each neuron fires on one input spike."""
    pops = {f"p{i}": LIF(1, du=4095, dv=4095, vth=0) for i in range(k)}
    conns = [Connect("x", "p0", OneToOne(weight=1))]
    conns += [Connect(f"p{i}", f"p{i + 1}", Dense(weights=np.ones((1, 1)))) for i in range(k - 1)]
    return build(NetworkSpec(pops, tuple(conns), inputs={"x": (1,)},
                             probes=tuple(f"p{i}.s" for i in range(k)), numerics=numerics))


@pytest.mark.parametrize("numerics", ["fixed", "float"])
def test_each_connection_delays_one_step(numerics):
    net = chain(4, numerics)
    x = np.zeros((10, 1)); x[0] = 1  # emitted at step 1
    _, out = run(net, net.params, net.state, {"x": jnp.asarray(x)})
    first = [int(np.argmax(np.asarray(out[f"p{i}.s"])[:, 0])) + 1 for i in range(4)]
    assert first == [2, 3, 4, 5]


def field_net(numerics="fixed"):
    k, pad = kernels.selective_kernel(6, [12, 12], 0)
    return build(NetworkSpec(
        {"field": LIF((20, 20), du=809, dv=2047, vth=30)},
        (Connect("x", "field", OneToOne(weight=8)), Connect("field", "field", Convolution(kernel=k))),
        inputs={"x": (20, 20)}, probes=("field.s", "field.v"), numerics=numerics))


def test_jit_equals_eager_and_vmap_equals_loop():
    net = field_net()
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    xs = jax.vmap(lambda k: jax.random.bernoulli(k, 0.1, (15, 20, 20)))(keys)
    eager = [run(net, net.params, net.state, {"x": x})[1] for x in xs]
    batched = jax.jit(jax.vmap(lambda x: run(net, net.params, net.state, {"x": x})[1]))(xs)
    for i in range(3):
        for key in eager[i]:
            np.testing.assert_array_equal(batched[key][i], eager[i][key])
    assert not np.array_equal(batched["field.s"][0], batched["field.s"][1])


def test_vmap_over_params_equals_each_alone():
    net = field_net()
    x = jax.random.bernoulli(jax.random.PRNGKey(1), 0.15, (12, 20, 20))
    vths = jnp.array([5, 30, 60], jnp.int32)

    def with_vth(vth):
        p = net.params._replace(neurons={"field": net.params.neurons["field"]._replace(vth=vth)})
        return run(net, p, net.state, {"x": x})[1]["field.s"]

    batched = jax.jit(jax.vmap(with_vth))(vths)
    for i, v in enumerate(vths):
        np.testing.assert_array_equal(batched[i], with_vth(v))
    assert batched[0].sum() > batched[2].sum()


def test_new_param_values_do_not_retrace():
    net = field_net()
    traces = []

    @jax.jit
    def go(params, state, x):
        traces.append(1)
        return net.step(params, state, {"x": x})

    x = jnp.ones((20, 20))
    go(net.params, net.state, x)
    for mant in (1, 50, -3):
        pops = {"field": net.params.neurons["field"]._replace(bias_mant=jnp.int32(mant))}
        go(net.params._replace(neurons=pops), net.state, x)
    assert len(traces) == 1


def test_bias_changes_at_run_time():
    net = build(NetworkSpec({"n": LIF(1, du=0, dv=4095, vth=1, bias_mant=0, bias_exp=7)},
                            probes=("n.s",)))
    step = jax.jit(net.step)
    state, out = step(net.params, net.state, {})
    assert not out["n.s"].any()
    on = net.params._replace(neurons={"n": net.params.neurons["n"]._replace(bias_mant=jnp.int32(1))})
    state, out = step(on, state, {})
    assert out["n.s"].all()  # bias 1 << 7 = 128 > vth << 6 = 64


def test_sparse_equals_dense_and_dense_matrix():
    rng = np.random.default_rng(0)
    w = rng.integers(-30, 30, (12, 9)) * (rng.random((12, 9)) < 0.4)
    x = rng.random((30, 9)) < 0.3
    outs = []
    for kind in (Dense, Sparse):
        net = build(NetworkSpec({"n": LIF(12, du=100, dv=200, vth=20)},
                                (Connect("x", "n", kind(weights=w, sign_mode="mixed")),),
                                inputs={"x": (9,)}, probes=("n.v", "n.s")))
        outs.append(run(net, net.params, net.state, {"x": jnp.asarray(x)})[1])
    np.testing.assert_array_equal(outs[0]["n.v"], outs[1]["n.v"])
    assert np.asarray(outs[0]["n.s"]).any()


@pytest.mark.parametrize("pad", [0.0, -3.0])
@pytest.mark.parametrize("S", [7, 30])
def test_convolution_equals_its_dense_matrix(S, pad):
    k, _ = kernels.selective_kernel(6, [12, 12], pad)
    conv = Convolution(kernel=k, padding_value=pad).bind("c", (S, S), (S, S), "fixed")
    m = conv.dense_matrix()
    x = np.random.default_rng(S).random(S * S) < 0.3
    got = np.asarray(conv.apply(conv.table(), jnp.asarray(x)))
    np.testing.assert_array_equal(got, m @ x.astype(np.int64))
    if pad and S > 13:
        assert conv.mode() == "mixed" and (m < 0).any()


@pytest.mark.parametrize("numerics", ["fixed", "float"])
@pytest.mark.parametrize("n,S", [(21, 80), (5, 7), (15, 6)])
def test_box_convolution_equals_its_dense_matrix(n, S, numerics):
    """A uniform box kernel (the gate's dilation) takes the window-sum path; a box larger than the
    field (not every entry used) keeps the per-tap path. Both equal the dense matrix."""
    conv = Convolution(kernel=np.full((n, n), 3)).bind("c", (S, S), (S, S), numerics)
    assert conv.uniform == (n <= 2 * S - 1)
    x = np.random.default_rng(n).random(S * S) < 0.2
    got = np.asarray(conv.apply(conv.table(), jnp.asarray(x)))
    np.testing.assert_array_equal(got, conv.dense_matrix() @ x.astype(np.int64))
    ragged = np.full((n, n), 3)
    ragged[0, 0] = 2
    assert not Convolution(kernel=ragged).bind("c", (S, S), (S, S), numerics).uniform


def test_blocksum_alltoall_conv2d():
    w = np.array([[1, 2], [3, 4]])
    bs = BlockSum(weights=w).bind("b", (4, 6), (2, 3), "fixed")
    x = np.random.default_rng(0).random(24) < 0.5
    np.testing.assert_array_equal(np.asarray(bs.apply(bs.table(), jnp.asarray(x))),
                                  bs.dense_matrix() @ x.astype(int))
    a2a = AllToAll(weight=-5).bind("a", (10,), (3,), "fixed")
    np.testing.assert_array_equal(np.asarray(a2a.apply(a2a.table(), jnp.asarray(x[:10]))),
                                  np.full(3, -5 * x[:10].sum()))
    kern = np.random.default_rng(1).integers(-4, 5, (3, 2, 3, 3))
    c2 = Conv2d(kernel=kern, stride=(2, 2), padding=(1, 1)).bind("k", (2, 6, 6), (3, 3, 3), "fixed")
    img = np.random.default_rng(2).random((2, 6, 6)) < 0.5
    ref = np.zeros((3, 3, 3), int)
    eff = c2.effective(kern)
    padded = np.pad(img, ((0, 0), (1, 1), (1, 1))).astype(int)
    for o in range(3):
        for i in range(3):
            for j in range(3):
                ref[o, i, j] = (eff[o] * padded[:, 2 * i:2 * i + 3, 2 * j:2 * j + 3]).sum()
    np.testing.assert_array_equal(np.asarray(c2.apply(c2.table(), jnp.asarray(img.reshape(-1)))), ref.reshape(-1))
    assert c2.input_channels() is None  # every output channel reads both inputs: im2col


def _conv2d_reference(eff, img, stride, padding):
    o, _, kh, kw = eff.shape
    padded = np.pad(img, ((0, 0), (padding[0],) * 2, (padding[1],) * 2)).astype(np.int64)
    ho, wo = (padded.shape[1] - kh) // stride[0] + 1, (padded.shape[2] - kw) // stride[1] + 1
    return np.array([[[(eff[k] * padded[:, stride[0] * i:stride[0] * i + kh, stride[1] * j:stride[1] * j + kw]).sum()
                       for j in range(wo)] for i in range(ho)] for k in range(o)])


@pytest.mark.parametrize("numerics", ["fixed", "float"])
@pytest.mark.parametrize("case", ["pool", "one input", "one input each"])
def test_conv2d_one_input_channel_per_output(case, numerics):
    """Kernels whose output channels each read one input channel (pooling, a single input channel)
    take the strided-slice path; it equals the convolution."""
    rng = np.random.default_rng(3)
    if case == "pool":
        kern, src, stride, padding = np.zeros((3, 3, 2, 2)), (3, 6, 8), (2, 2), (0, 0)
        kern[np.arange(3), np.arange(3)] = rng.integers(1, 4, (3, 2, 2))
    elif case == "one input":
        kern, src, stride, padding = rng.integers(-9, 10, (4, 1, 3, 3)), (1, 7, 6), (1, 1), (1, 1)
    else:
        kern, src, stride, padding = np.zeros((3, 2, 3, 3)), (2, 7, 7), (2, 1), (1, 0)
        kern[np.arange(3), [1, 0, 1]] = rng.integers(-9, 10, (3, 3, 3))
    c2 = Conv2d(kernel=kern, stride=stride, padding=padding)
    c2 = c2.bind("k", src, c2.out_shape(src), numerics)
    assert c2.input_channels() is not None
    img = rng.random(src) < 0.5
    ref = _conv2d_reference(c2.effective(kern), img, stride, padding)
    got = np.asarray(c2.apply(c2.table(), jnp.asarray(img.reshape(-1))))
    np.testing.assert_array_equal(got, ref.reshape(-1))


def test_state_arrays_keep_the_population_shape():
    net = build(NetworkSpec({"f": LIF((4, 5), bias_mant=np.arange(20))}, (Connect("x", "f", OneToOne()),),
                            inputs={"x": (4, 5)}))
    st = net.state
    assert st.neurons["f"].u.shape == st.neurons["f"].v.shape == st.spikes["f"].shape == st.inputs["x"].shape == (4, 5)
    assert net.params.neurons["f"].bias_mant.shape == (4, 5)
    s2, _ = net.step(net.params, st, {"x": jnp.ones(20, bool)})
    assert jax.tree.map(jnp.shape, s2) == jax.tree.map(jnp.shape, st)


def test_refractory_and_reset_models():
    net = build(NetworkSpec({"r": LIFRefractory(1, du=4095, dv=0, vth=0, bias_mant=1, bias_exp=0,
                                                refractory_period=3),
                             "z": LIFReset(1, du=0, dv=0, vth=100, reset_interval=4, reset_offset=1)},
                            (Connect("x", "z", OneToOne(weight=60)),), inputs={"x": (1,)},
                            probes=("r.s", "z.v")))
    _, out = run(net, net.params, net.state, {"x": jnp.ones((12, 1))})
    assert np.flatnonzero(np.asarray(out["r.s"])[:, 0]).tolist() == [0, 4, 8]  # steps 1, 5, 9
    v = np.asarray(out["z.v"])[:, 0]
    assert v[4] == 3840  # step 5 is a reset step (5 % 4 == 1): v = u = 60 << 6


@pytest.mark.parametrize("bad, msg", [
    (dict(du=5000), "population 'p': du = 5000 is outside 0..4095"),
    (dict(vth=-1), "population 'p': vth = -1 is outside"),
    (dict(bias_exp=9), "population 'p': bias_exp = 9 is outside -23..7"),
    (dict(bias_mant=np.zeros(3)), "population 'p': bias_mant has shape (3,)"),
])
def test_bad_neuron_parameters_are_named(bad, msg):
    with pytest.raises(ValueError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        build(NetworkSpec({"p": LIF(4, **{"du": 0, "dv": 0, "vth": 1, **bad})}))


def test_bad_connections_are_named():
    pops = {"a": LIF(4), "b": LIF(3)}
    with pytest.raises(ValueError, match="connection 'a->b': weights shape"):
        build(NetworkSpec(pops, (Connect("a", "b", Dense(weights=np.ones((4, 4)))),)))
    with pytest.raises(ValueError, match="unknown source 'zz'"):
        build(NetworkSpec(pops, (Connect("zz", "b", Dense(weights=np.ones((3, 4)))),)))
    with pytest.raises(ValueError, match="unknown destination population 'q'"):
        build(NetworkSpec(pops, (Connect("a", "q", Dense(weights=np.ones((3, 4)))),)))
    with pytest.raises(ValueError, match="num_weight_bits = 9"):
        build(NetworkSpec(pops, (Connect("a", "b", Dense(weights=np.ones((3, 4)), num_weight_bits=9)),)))
    with pytest.raises(ValueError, match="probe 'a.w'"):
        build(NetworkSpec(pops, probes=("a.w",)))
    with pytest.raises(ValueError, match="numerics 'double'"):
        build(NetworkSpec(pops, numerics="double"))


def test_missing_input_is_an_error():
    net = field_net()
    with pytest.raises(ValueError, match="missing inputs"):
        net.step(net.params, net.state, {})


def test_readme_example_runs():
    """The README's "Use it" block, executed: a field driven by events fires, and the vmapped run batches trials."""
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    trace = scope["trace"]
    assert trace["field.s"].shape == (100, 80, 80) and int(trace["field.s"].sum()) > 0
    batch = scope["trials"](jax.numpy.stack([scope["events"]] * 2))
    assert batch["field.s"].shape == (2, 100, 80, 80)
    assert (batch["field.s"][0] == trace["field.s"]).all()


def test_network_is_a_pytree_with_its_spec_static():
    """params and state are the leaves; a jitted function takes the network as an argument, compiles
    once for it and again only for another build; `probe` swaps probes without rebuilding."""
    import jax
    net = build(NetworkSpec({"a": LIF(3, vth=1)}, (Connect("x", "a", OneToOne(weight=2)),), inputs={"x": (3,)},
                            probes=("a.s",)))
    assert len(jax.tree.leaves(net)) == len(jax.tree.leaves((net.params, net.state)))
    f = jax.jit(lambda n, x: n.step(n.params, n.state, {"x": x})[0].t)
    x = np.ones(3, bool)
    f(net, x)
    f(jax.tree.map(lambda a: a, net), x)
    assert f._cache_size() == 1
    doubled = jax.tree.map(lambda a: a, net)
    assert jax.tree.structure(doubled) == jax.tree.structure(net)
    other = net.probe(("a.v",))
    assert other.params is net.params and other.spec.probes == ("a.v",)
    s = net.state
    for _ in range(2):
        s, out = other.step(other.params, s, {"x": x})
    assert set(out) == {"a.v"}
    with pytest.raises(ValueError, match="probe 'a.w'"):
        net.probe(("a.w",))
