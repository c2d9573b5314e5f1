"""Lava out: the netx HDF5 of the classifier read back against the network's integer registers, and the
pipeline's Lava process script parsed (processes, parameters, weights). Lava itself is never needed."""
import ast

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")

from neurojax.bridges import lava_export, networks  # noqa: E402
from neurojax.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("lava")
    assert main(["export-lava", "pipeline", "--out", str(out)]) == 0
    return out


def test_netx_layers_hold_the_classifier_registers(exported):
    net = networks.classifier().net
    pops, conns = net.spec.populations, net.connections
    with h5py.File(exported / lava_export.NETX, "r") as f:
        layers = [f["layer"][str(i)] for i in range(len(f["layer"]))]
        types = [layer["type"][()].decode() for layer in layers]
        assert types == ["input", "conv", "conv", "conv", "conv", "flatten", "dense", "dense"]
        names = ["cls_in", "cls_c1", "cls_p1", "cls_c2", "cls_p2", None, "cls_fc1", "cls_out"]
        for layer, name in zip(layers, names):
            if name is None:
                assert layer["shape"][()].tolist() == [1600]
                continue
            pop, neuron = pops[name], layer["neuron"]
            assert layer["shape"][()].tolist() == list(pop.shape)
            assert neuron["type"][()].decode() == "CUBA"
            assert neuron["iDecay"][()] == pop.du + 1 and neuron["vDecay"][()] == pop.dv
            assert neuron["vThMant"][()] == pop.vth
            assert {"refDelay", "gradedSpike"} <= set(neuron)
        c1 = layers[1]
        np.testing.assert_array_equal(c1["weight"][()], conns["cls_in->cls_c1"].conn.effective(
            conns["cls_in->cls_c1"].conn.kernel))
        assert c1["kernelSize"][()].tolist() == [5, 5] and c1["padding"][()].tolist() == [2, 2]
        assert (c1["inFeatures"][()], c1["outFeatures"][()], c1["groups"][()]) == (1, 8, 1)
        assert layers[2]["stride"][()].tolist() == [2, 2]
        np.testing.assert_array_equal(layers[6]["weight"][()], conns["cls_p2->cls_fc1"].conn.dense_matrix())
        assert layers[7]["weight"][()].shape == (4, 512)


def _calls(tree):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]


def _kwargs(call):
    return {k.arg: ast.literal_eval(k.value) for k in call.keywords if isinstance(k.value, (ast.Constant, ast.Tuple,
                                                                                            ast.UnaryOp))}


def test_the_lava_script_names_every_process_with_its_registers(exported):
    tree = ast.parse((exported / lava_export.SCRIPT).read_text())
    imported = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert {("lava.proc.lif.process", "LIF"), ("lava.proc.lif.process", "LIFReset"),
            ("lava.proc.lif.process", "LIFRefractory"), ("lava.proc.dense.process", "Dense"),
            ("lava.proc.sparse.process", "Sparse")} <= imported
    net = networks.pipeline().net
    neurons = {_kwargs(c)["name"]: (c.func.id, _kwargs(c)) for c in _calls(tree)
               if c.func.id in ("LIF", "LIFReset", "LIFRefractory")}
    ours = {k: p for k, p in net.spec.populations.items() if not k.startswith("cls_")}
    assert set(neurons) == set(ours)
    for name, pop in ours.items():
        kind, kw = neurons[name]
        assert kind == lava_export.LAVA_CLASS[pop.model]
        assert kw["shape"] == (pop.size,)
        assert (kw["du"], kw["dv"], kw["vth"], kw["bias_mant"], kw["bias_exp"], kw["u"]) == (
            pop.du, pop.dv, pop.vth, pop.bias_mant, pop.bias_exp, pop.u0)
    assert neurons["eb1_cod"][1]["refractory_period"] == 50
    assert neurons["inhibitor"][1]["reset_interval"] == 1
    conns = {_kwargs(c)["name"] for c in _calls(tree) if c.func.id in ("Dense", "Sparse")}
    inside = {k for k, c in net.connections.items() if not (c.src.startswith("cls_") or c.dst.startswith("cls_"))}
    assert conns == inside


def test_the_script_weights_are_the_engine_matrices(exported):
    net = networks.pipeline().net
    w = np.load(exported / lava_export.SCRIPT_WEIGHTS)
    kernel = net.connections["selective.kernel"].conn
    m = np.zeros(tuple(w["selective.kernel/shape"]), np.int64)
    m[w["selective.kernel/rows"], w["selective.kernel/cols"]] = w["selective.kernel/vals"]
    np.testing.assert_array_equal(m[::97], kernel.dense_matrix()[::97])
    np.testing.assert_array_equal(w["actor->descend/dense"], net.connections["actor->descend"].conn.dense_matrix())


def test_export_lava_keeps_earlier_files_unless_overwrite(exported, capsys):
    assert main(["export-lava", "classifier", "--out", str(exported)]) == 2
    assert "--overwrite" in capsys.readouterr().err
