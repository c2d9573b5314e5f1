"""Loihi resource, partition and energy model: hand-checkable networks and recorded-run counts."""
import json

import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.engine import connections as C
from neurojax.engine import network as N
from neurojax.loihi import activity, energy_per_trial, fanout, load_hardware, partition, report, slice_cost
from neurojax.loihi.energy import Calibration, step_cost
from neurojax.loihi.hardware import sources
from neurojax.engine.neurons import LIF

HW = load_hardware("loihi2")
UNIT = Calibration(1.0, 1.0, 0.0)


def _net(pops, conns, inputs=None):
    return N.build(N.NetworkSpec(pops, tuple(conns), inputs=inputs or {}))


def test_pilotnet_dense_layer_reproduces_the_lava_dl_log():
    net = _net({"a": LIF(2560), "b": LIF(100)}, [N.Connect("a", "b", C.Dense(weights=np.ones((100, 2560))))])
    assert slice_cost(net.connections["a->b"].conn, 0, 100, HW)[1] == 61440  # 2560 x (15 + 9) words
    assert len(partition(net, HW).of("b")) == 12                              # 6 parts, then 12


def test_dense_keeps_zeros_sparse_culls_them():
    w = np.zeros((4, 6)); w[0, 1] = 5; w[2, 3] = -7
    net = _net({"a": LIF(6), "b": LIF(4), "c": LIF(4)},
               [N.Connect("a", "b", C.Dense(weights=w)), N.Connect("a", "c", C.Sparse(weights=w))])
    assert slice_cost(net.connections["a->b"].conn, 0, 4, HW)[0] == 24
    assert slice_cost(net.connections["a->c"].conn, 0, 4, HW)[0] == 2


@pytest.mark.parametrize("pad", [0.0, -3.0])
def test_convolution_counts_match_the_expanded_matrix(pad):
    k = np.array([[0, 2, 0], [2, 9, 2], [0, 2, 0]], float)
    net = _net({"a": LIF((7, 5))}, [N.Connect("a", "a", C.Convolution(kernel=k, padding_value=pad))])
    conn = net.connections["a->a"].conn
    m = conn.dense_matrix()
    for lo, hi in [(0, 35), (3, 17)]:
        np.testing.assert_array_equal(fanout(conn, lo, hi, HW), (m[lo:hi] != 0).sum(axis=0))


def test_conv2d_counts_match_probed_matrix():
    k = np.random.default_rng(1).integers(-3, 4, (3, 2, 3, 3)).astype(float)
    net = _net({"a": LIF((2, 6, 5)), "b": LIF((3, 3, 3))},
               [N.Connect("a", "b", C.Conv2d(kernel=k, stride=(2, 2), padding=(1, 1)))])
    conn = net.connections["a->b"].conn
    n = 60
    m = np.stack([np.asarray(conn.apply(conn.table(), jnp.eye(n)[i])) for i in range(n)], axis=1)
    for lo, hi in [(0, 27), (5, 19)]:
        np.testing.assert_array_equal(fanout(conn, lo, hi, HW), (m[lo:hi] != 0).sum(axis=0))


def test_neuron_limit_gives_hand_counted_cores_and_chips():
    hw = load_hardware("loihi2", ("core.max_neurons=100", "chip.usable_cores_per_chip=3"))
    net = _net({"a": LIF(1000)}, [])
    part = partition(net, hw)
    assert len(part.cores) == 10 and part.chips == 4 and part.boards == 1
    assert all(c.neurons == 100 for c in part.cores)


def test_every_core_respects_the_limits():
    hw = load_hardware("loihi2", ("core.syn_mem_words=3000", "core.max_fanin_axons=500",
                                  "core.max_fanout_axons=2000"))
    rng = np.random.default_rng(0)
    w = rng.integers(-5, 6, (300, 400)) * (rng.random((300, 400)) < 0.3)
    k = np.ones((5, 5))
    net = _net({"a": LIF(400), "b": LIF(300), "f": LIF((20, 20))},
               [N.Connect("a", "b", C.Sparse(weights=w)), N.Connect("f", "f", C.Convolution(kernel=k)),
                N.Connect("a", "f", C.OneToOne(weight=3)), N.Connect("b", "a", C.Dense(weights=np.ones((400, 300))))])
    for layout in ("standard", "shared"):
        part = partition(net, hw, layout)
        assert part == partition(net, hw, layout)  # deterministic
        for c in part.cores:
            assert not c.over_limit
            assert c.neurons <= hw.core.max_neurons and c.words <= hw.core.syn_mem_words
            assert c.fanin <= hw.core.max_fanin_axons and c.fanout <= hw.core.max_fanout_axons


def test_hand_computed_energy_and_latency():
    # 1 input axon -> 4 neurons all-to-all on one core: each input spike is 4 synops.
    net = _net({"b": LIF(4)}, [N.Connect("x", "b", C.AllToAll(weight=5))], inputs={"x": (1,)})
    part = partition(net, HW)
    spikes = {"x": np.array([[1], [0], [1]], bool), "b": np.array([[0, 1, 0, 0], [0] * 4, [1, 1, 0, 0]], bool)}
    act = activity(net, part, HW, spikes)
    np.testing.assert_array_equal(act.synops[:, 0], [4, 0, 4])
    np.testing.assert_array_equal(act.active[:, 0], [1, 0, 2])
    cost = step_cost(act, part, HW, UNIT)
    e = HW.energy
    want = 1e-12 * (4 * e.synop_pj + 1 * e.update_active_pj + 3 * e.update_inactive_pj)
    assert cost.dynamic_j[0] == pytest.approx(want)
    t = HW.time
    want_t = 1e-9 * (4 * t.synop_ns + t.update_active_ns + 3 * t.update_inactive_ns + t.barrier_base_ns)
    assert cost.step_s[0] == pytest.approx(want_t)
    assert cost.static_j[0] == pytest.approx(HW.chip.static_power_w * want_t)


def test_activity_counts_equal_spike_counts_of_a_recorded_run():
    w = np.array([[0, 9, 9], [9, 0, 0]], float)
    spec = N.NetworkSpec({"a": LIF(3, du=4095, dv=4095, vth=1, bias_mant=100), "b": LIF(2, vth=1)},
                         (N.Connect("a", "b", C.Sparse(weights=w)),), probes=("a.s", "b.s"))
    net = N.build(spec)
    _, out = N.run(net, net.params, net.state, {}, steps=12)
    spikes = {"a": np.asarray(out["a.s"]), "b": np.asarray(out["b.s"])}
    part = partition(net, HW)
    act = activity(net, part, HW, spikes)
    assert act.active.sum() == spikes["a"].sum() + spikes["b"].sum()
    assert act.synops.sum() == (spikes["a"] @ (w != 0).sum(axis=0)).sum()
    assert act.messages.sum() == spikes["a"].sum()  # one destination core


def test_report_and_energy_per_trial():
    net = _net({"b": LIF(4)}, [N.Connect("x", "b", C.OneToOne(weight=5))], inputs={"x": (4,)})
    r = report(net, None, HW, UNIT)
    assert r["neurons"] == 4 and r["synapses"] == 4 and r["cores"] == 1 and r["chips"] == 1
    json.dumps(r, default=float)
    spikes = {"x": np.ones((5, 4), bool), "b": np.zeros((5, 4), bool)}
    assert energy_per_trial(net, spikes, HW, UNIT) > 0
    assert "Davies" in sources("loihi2")["energy.synop_pj"]


def test_cli_writes_summary(tmp_path, monkeypatch):
    from neurojax import cli
    run = tmp_path / "run"
    run.mkdir()
    np.savez(run / "traces.npz", **{"spikes/selective_dnf": np.zeros((3, 80, 80), bool)})
    assert cli.main(["loihi", "--demo", "--kernel", "3", "--from-run", str(run), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert set(s) == {"neurons", "synapses", "cores", "chips", "power_w_total", "power_w_dynamic",
                      "latency_ms_per_step", "energy_mj_per_step_dynamic"}
