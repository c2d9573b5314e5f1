"""NIR graphs in and out: graphs made by the `nir` package against a numpy reference of NIR's discretised
dynamics, the shipped classifier through NIR and back bit for bit, and the pipeline's graph."""
import collections
import sys

import numpy as np
import pytest

nir = pytest.importorskip("nir")

from neurojax.bridges import compare, from_nir, networks, nir_graph, to_nir  # noqa: E402
from neurojax.cli import main  # noqa: E402
from neurojax.engine.network import build, run  # noqa: E402

DT = 1e-3


# ------------------------------------------------------------------ numpy reference of NIR's dynamics
def lif_ref(node, x):
    """NIR LIF, forward Euler at DT: v += dt/tau (v_leak - v + r x); spike v > thr; v = v_reset."""
    v = np.zeros_like(node.v_threshold, dtype=np.float64)
    out_s, out_v = [], []
    for xt in x:
        v = v + DT / node.tau * (node.v_leak - v + node.r * xt)
        s = v > node.v_threshold
        v = np.where(s, node.v_reset, v)
        out_s.append(s)
        out_v.append(v)
    return np.array(out_s), np.array(out_v)


def cuba_ref(node, x):
    """NIR CubaLIF, forward Euler at DT: I += dt/tau_syn (w_in x - I); v += dt/tau_mem (v_leak - v + r I)."""
    i = np.zeros_like(node.v_threshold, dtype=np.float64)
    v = np.zeros_like(i)
    out_s, out_v = [], []
    for xt in x:
        i = i + DT / node.tau_syn * (node.w_in * xt - i)
        v = v + DT / node.tau_mem * (node.v_leak - v + node.r * i)
        s = v > node.v_threshold
        v = np.where(s, node.v_reset, v)
        out_s.append(s)
        out_v.append(v)
    return np.array(out_s), np.array(out_v)


def delayed(x):
    """The one-step delay neurojax (like Lava) puts on every edge: x[t - 1], zero at the first step."""
    return np.concatenate([np.zeros_like(x[:1]), x[:-1]])


def conv_ref(x, w, pad):
    """Cross-correlation of x [T, C, H, W] with w [O, C, kh, kw], zero padding `pad`, stride 1."""
    xp = np.pad(x, ((0, 0), (0, 0), (pad, pad), (pad, pad)))
    O, C, kh, kw = w.shape
    H, W = x.shape[2:]
    out = np.zeros((x.shape[0], O, H, W))
    for i in range(kh):
        for j in range(kw):
            out += np.einsum("oc,tchw->tohw", w[:, :, i, j], xp[:, :, i:i + H, j:j + W])
    return out


def run_spec(spec, inputs, probes):
    net = build(spec).probe(probes)
    _, out = run(net, net.params, net.state, inputs)
    return {k: np.asarray(v) for k, v in out.items()}


# --------------------------------------------------------------------------------- nir graphs in
def chain_graph():
    rng = np.random.default_rng(3)
    n_in, n1, n2 = 6, 5, 4
    w1 = rng.normal(0.0, 1.2, (n1, n_in))
    w2 = rng.normal(0.3, 0.8, (n2, n1))
    lif = nir.LIF(tau=np.full(n1, 4e-3), r=np.full(n1, 2.0), v_leak=np.full(n1, 0.5), v_threshold=np.ones(n1))
    cuba = nir.CubaLIF(tau_syn=np.full(n2, 2e-3), tau_mem=np.full(n2, 8e-3), r=np.full(n2, 1.5),
                       v_leak=np.zeros(n2), v_threshold=np.full(n2, 0.8), w_in=np.full(n2, 1.2))
    nodes = {"in": nir.Input(input_type={"input": np.array([n_in])}),
             "aff": nir.Affine(weight=w1, bias=rng.normal(0.0, 0.3, n1)), "lif": lif,
             "lin": nir.Linear(weight=w2), "cuba": cuba, "out": nir.Output(output_type={"output": np.array([n2])})}
    edges = [("in", "aff"), ("aff", "lif"), ("lif", "lin"), ("lin", "cuba"), ("cuba", "out")]
    return nir.NIRGraph(nodes=nodes, edges=edges), rng.random((60, n_in)) < 0.4


def test_affine_lif_cubalif_chain_runs_as_nir_says():
    graph, x = chain_graph()
    n = graph.nodes
    spec = from_nir(graph, "float", dt=DT)
    assert spec.probes == ("cuba.s",)
    got = run_spec(spec, {"in": x}, ("lif.s", "lif.v", "cuba.s", "cuba.v"))
    s1, v1 = lif_ref(n["lif"], delayed(x.astype(float)) @ n["aff"].weight.T + n["aff"].bias)
    s2, v2 = cuba_ref(n["cuba"], delayed(s1.astype(float)) @ n["lin"].weight.T)
    assert s1.any() and s2.any() and not s2.all()
    np.testing.assert_array_equal(got["lif.s"], s1)
    np.testing.assert_array_equal(got["cuba.s"], s2)
    np.testing.assert_allclose(got["lif.v"], v1, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got["cuba.v"], v2 / 0.8, rtol=1e-4, atol=1e-5)  # population scaled to vth 1


def conv_graph():
    rng = np.random.default_rng(5)
    w = rng.normal(0.4, 0.6, (2, 1, 3, 3))
    wd = rng.normal(0.2, 0.7, (3, 2 * 4 * 4))

    def cuba(shape, thr):
        return nir.CubaLIF(tau_syn=np.full(shape, 4e-3), tau_mem=np.full(shape, 2e-3), r=np.full(shape, 2.0),
                           v_leak=np.zeros(shape), v_threshold=np.full(shape, thr), w_in=np.full(shape, 1.5))

    nodes = {"in": nir.Input(input_type={"input": np.array([1, 8, 8])}),
             "conv": nir.Conv2d(input_shape=(8, 8), weight=w, stride=1, padding=1, dilation=1, groups=1,
                                bias=np.zeros(2)),
             "c1": cuba((2, 8, 8), 1.0),
             "pool": nir.SumPool2d(kernel_size=np.array([2, 2]), stride=np.array([2, 2]), padding=np.array([0, 0])),
             "p1": nir.LIF(tau=np.full((2, 4, 4), 1e-3), r=np.ones((2, 4, 4)), v_leak=np.zeros((2, 4, 4)),
                           v_threshold=np.full((2, 4, 4), 0.5)),
             "flat": nir.Flatten(input_type={"input": np.array([2, 4, 4])}, start_dim=0),
             "fc": nir.Linear(weight=wd), "o": cuba((3,), 1.0),
             "out": nir.Output(output_type={"output": np.array([3])})}
    edges = [("in", "conv"), ("conv", "c1"), ("c1", "pool"), ("pool", "p1"), ("p1", "flat"), ("flat", "fc"),
             ("fc", "o"), ("o", "out")]
    return nir.NIRGraph(nodes=nodes, edges=edges), rng.random((40, 1, 8, 8)) < 0.3


def test_conv2d_network_runs_as_nir_says():
    graph, x = conv_graph()
    n = graph.nodes
    got = run_spec(from_nir(graph, "float", dt=DT), {"in": x}, ("c1.s", "p1.s", "o.s", "o.v"))
    s1, _ = cuba_ref(n["c1"], conv_ref(delayed(x.astype(float)), n["conv"].weight, 1))
    pooled = delayed(s1.astype(float)).reshape(-1, 2, 4, 2, 4, 2).sum(axis=(3, 5))
    s2, _ = lif_ref(n["p1"], pooled)
    s3, v3 = cuba_ref(n["o"], delayed(s2.astype(float)).reshape(len(x), -1) @ n["fc"].weight.T)
    assert s1.any() and s2.any() and s3.any()
    np.testing.assert_array_equal(got["c1.s"], s1)
    np.testing.assert_array_equal(got["p1.s"], s2)
    np.testing.assert_array_equal(got["o.s"], s3)
    np.testing.assert_allclose(got["o.v"], v3, rtol=1e-4, atol=1e-5)


def test_fixed_import_scales_each_population_to_eight_bits():
    graph, _ = chain_graph()
    spec = from_nir(graph, "fixed", dt=DT)
    net = build(spec)
    w = np.asarray(net.params.connections["aff"].w)
    assert np.abs(w).max() <= 255 and np.abs(w).max() >= 200
    assert int(np.asarray(spec.populations["lif"].dv).reshape(-1)[0]) == 1024  # dt / tau = 1/4
    assert int(np.asarray(spec.populations["cuba"].du).reshape(-1)[0]) == 2047  # dt / tau_syn = 1/2


def test_what_loihi_cannot_do_is_refused():
    graph, _ = chain_graph()
    graph.nodes["lin"] = nir.Affine(weight=graph.nodes["lin"].weight, bias=np.ones(4))
    with pytest.raises(ValueError, match="synaptic current decays"):
        from_nir(graph, "float", dt=DT)
    graph, _ = chain_graph()
    graph.nodes["lif"].v_reset = np.full(5, 0.1)
    with pytest.raises(ValueError, match="v_reset must be 0"):
        from_nir(graph, "float", dt=DT)
    with pytest.raises(ValueError, match="numerics 'double'"):
        from_nir(graph, "double")


# ------------------------------------------------------------------------------ neurojax out and in
@pytest.fixture(scope="module")
def classifier_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("nir") / "classifier.nir"
    assert main(["export-nir", "classifier", "--out", str(path)]) == 0
    return path


def test_classifier_export_is_a_typed_nir_graph(classifier_file):
    g = nir.read(classifier_file)  # NIR's own type check along every edge
    kinds = collections.Counter(type(n).__name__ for n in g.nodes.values())
    assert kinds == {"CubaLIF": 7, "Conv2d": 2, "SumPool2d": 2, "Linear": 2, "Scale": 1, "Flatten": 1,
                     "Input": 1, "Output": 1}
    wt = networks.classifier().net.spec.populations
    c1 = g.nodes["cls_c1"]
    assert c1.metadata["loihi"]["vth"] == wt["cls_c1"].vth
    du, dv = wt["cls_c1"].du, wt["cls_c1"].dv
    assert (c1.metadata["loihi"]["du"], c1.metadata["loihi"]["dv"]) == (du, dv) == (4095, 512)
    np.testing.assert_allclose(c1.tau_syn, DT / ((du + 1) / 4096))   # du 4095: the current lasts one step
    np.testing.assert_allclose(c1.tau_mem, DT / (dv / 4096))
    np.testing.assert_allclose(DT / c1.tau_syn * c1.w_in, 1.0)  # one weight unit adds one unit of u
    assert g.nodes["cls_in->cls_c1"].metadata["neurojax"]["sign_mode"] == "mixed"
    assert g.metadata["neurojax"]["dt"] == DT and g.metadata["neurojax"]["not_expressible"] == {}


def test_classifier_comes_back_bit_identical(classifier_file, capsys):
    reference = networks.classifier().net
    inputs = compare.random_input(reference, 30, seed=0)
    probed = reference.probe(("cls_fc1.s",))
    assert np.asarray(run(probed, probed.params, probed.state, inputs)[1]["cls_fc1.s"]).any()
    assert compare.first_difference(build(from_nir(classifier_file)), reference, inputs) is None
    assert main(["import-nir", str(classifier_file), "--check-against", "classifier", "--steps", "20"]) == 0
    assert capsys.readouterr().out.startswith("bit-identical")


def test_a_changed_register_is_reported(classifier_file, tmp_path, capsys):
    g = nir.read(classifier_file)
    g.nodes["cls_c2"].metadata["loihi"]["vth"] = int(g.nodes["cls_c2"].metadata["loihi"]["vth"]) - 40
    path = tmp_path / "changed.nir"
    nir.write(path, g)
    assert main(["import-nir", str(path), "--steps", "20"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("first difference at step") and "cls_c2" in out


def test_pipeline_export_round_trips(tmp_path):
    path = tmp_path / "pipeline.nir"
    assert main(["export-nir", "pipeline", "--out", str(path)]) == 0
    g = nir.read(path, type_check=False)
    net = networks.pipeline().net
    kinds = collections.Counter(type(n).__name__ for n in g.nodes.values())
    assert kinds["CubaLIF"] == len(net.spec.populations)
    assert kinds["Input"] == 3 and kinds["Output"] == 2
    n_weight = sum(kinds[k] for k in ("Scale", "Linear", "Conv2d", "SumPool2d"))
    assert n_weight == len(net.connections) and len(g.nodes) == sum(kinds.values())
    missing = g.metadata["neurojax"]["not_expressible"]
    assert "LIFRefractory" in missing["eb1_cod"] and "LIFReset" in missing["inhibitor"]
    assert g.nodes["eb1_cod"].metadata["loihi"]["refractory_period"] == 50
    assert not g.metadata["neurojax"]["shapes_checked"]


def test_missing_nir_is_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "nir", None)
    with pytest.raises(ValueError, match=r'pip install "neurojax\[nir\]"'):
        nir_graph.load_nir()
    assert main(["export-nir", "classifier", "--out", str(tmp_path / "c.nir")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "neurojax[nir]"' in err


def test_the_package_root_gives_from_nir_on_first_use():
    """`neurojax.from_nir` is the bridge's function, loaded when first used: `import neurojax` alone does not
    import the bridges layer."""
    import subprocess
    import sys

    import neurojax
    from neurojax.bridges import nir_graph

    assert neurojax.from_nir is nir_graph.from_nir and neurojax.to_nir is nir_graph.to_nir
    out = subprocess.run([sys.executable, "-c", "import sys, neurojax; print('neurojax.bridges' in sys.modules)"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    with pytest.raises(AttributeError, match="no attribute 'bogus'"):
        neurojax.bogus
