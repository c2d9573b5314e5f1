"""Each pipeline component alone, on synthetic inputs, with the parameters of configs/paper.toml."""
import dataclasses
import re

import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.paper.actor import DIRECTIONS, actor
from neurojax.paper.circuits import circuits
from neurojax.paper.component import Component, NeuronConfig, merge
from neurojax.engine.connections import AllToOne, OneToOne
from neurojax.paper.dnf import memory, selective
from neurojax.engine.network import Connect, NetworkSpec, build, run
from neurojax.paper.nsm import nsm
from neurojax.paper import load_config
from neurojax.paper.relational import gating

CFG = load_config()
CORE = load_config(overrides=['memory.source="selective"', "memory.from_selective=8", "memory.from_cod=0"])  # the paper's DNF core
RELAY = NeuronConfig(model="lif", du=4095, dv=4095, vth=0)  # spikes exactly where its input is on
SILENT_EB2 = Component({"eb2_intention": RELAY.spec(1)}, ())  # the servo gate's EB2 source, off


def relay(name, src, shape):
    return Component({name: RELAY.spec(shape)}, (Connect(src, name, OneToOne(weight=1)),))


def simulate(comp, inputs, probes, steps):
    shapes = {k: np.asarray(v).shape[1:] for k, v in inputs.items()}
    net = build(NetworkSpec(comp.populations, comp.connections, inputs=shapes,
                            probes=tuple(f"{p}.s" for p in probes)))
    _, out = run(net, net.params, net.state, {k: jnp.asarray(v) for k, v in inputs.items()}, steps)
    return {p: np.asarray(out[f"{p}.s"]) for p in probes}


def blobs(T, rates, seed=0):
    """Events bool[T, 80, 80]: a 6x10 blob per quadrant centre, each pixel on with its quadrant's rate."""
    rng = np.random.default_rng(seed)
    ev = np.zeros((T, 80, 80), bool)
    for (r, c), p in zip([(60, 60), (60, 20), (20, 20), (20, 60)], rates):
        ev[:, r - 3:r + 3, c - 5:c + 5] = rng.random((T, 6, 10)) < p
    return ev


def dnf_core(cfg=CORE):
    return merge(relay("input", "events", (80, 80)),
                 selective(cfg.selective, cfg.inhibitor, "input", (80, 80)), memory(cfg.memory, (80, 80)))


def test_selective_peak_forms_on_the_densest_blob_only():
    out = simulate(dnf_core(), {"events": blobs(60, [0.5, 0.15, 0.3, 0.25])}, ["selective", "inhibitor"], 60)
    late = out["selective"][30:].sum(axis=0)
    assert late[55:66, 53:68].sum() > 0.95 * late.sum() > 0  # the USB (bottom-right) blob
    assert out["inhibitor"][20:].any()


def test_inhibitor_needs_more_than_ten_field_spikes():
    """LIF Reset with vth 10: v = 64 a must exceed 640, so it fires on 11 or more spikes of one step."""
    comp = merge(relay("sel", "x", (20,)),
                 Component({"inh": CFG.inhibitor.neuron.spec(1)},
                           (Connect("sel", "inh", AllToOne(weight=CFG.inhibitor.from_selective)),)))
    x = np.zeros((6, 20), bool)
    x[0, :10] = True
    x[2, :11] = True
    out = simulate(comp, {"x": x}, ["inh"], 6)["inh"][:, 0]
    assert out.tolist() == [False, False, False, False, True, False]


def test_memory_keeps_a_bump_after_the_peak_is_gone():
    comp = merge(relay("selective", "x", (80, 80)), memory(CORE.memory, (80, 80)))
    x = np.zeros((80, 80, 80), bool)
    x[:20, 38:43, 38:43] = True
    out = simulate(comp, {"x": x}, ["memory"], 80)["memory"]
    assert out[70:, 36:45, 36:45].any() and not out[70:, :30].any()


def test_memory_commits_the_gated_place_only_when_the_cod_fires():
    """The gate's box alone leaves the memory silent (weight 7: v settles below vth); the CoD's one
    spike commits what the gate holds at that moment, and the bump outlives the gate."""
    shape = (80, 80)
    comp = merge(relay("gate", "x", shape), relay("eb1_cod", "cod", (1,)), memory(CFG.memory, shape),
                 Component({"selective": RELAY.spec(shape)}, ()))
    x = np.zeros((90, 80, 80), bool)
    x[:40, 50:71, 50:71] = True   # the gate's 21x21 box around (60, 60) for 40 steps
    x[:40, 10:31, 10:31] = True   # and one around (20, 20)
    for cod_step in (None, 30):
        cod = np.zeros((90, 1), bool)
        if cod_step is not None:
            cod[cod_step] = True
            x[cod_step - 5:, 10:31, 10:31] = False   # that gate closed before the CoD
        out = simulate(comp, {"x": x, "cod": cod}, ["memory"], 90)["memory"]
        if cod_step is None:
            assert not out.any()
        else:
            assert not out[:cod_step].any() and out[80:, 55:66, 55:66].any()
            assert not out[:, :40, :40].any() and not out[80:, :45].any()


def test_gate_passes_only_the_selected_socket():
    shape = (80, 80)
    ev = blobs(30, [0.5, 0.5, 0.5, 0.5])
    peak = np.zeros((30, 80, 80), bool)
    peak[:, 59:62, 58:62] = True  # a small peak on the bottom-right socket
    comp = merge(relay("input", "events", shape), relay("selective", "peak", shape), SILENT_EB2,
                 gating(CFG.relational, "input", shape))
    out = simulate(comp, {"events": ev, "peak": peak}, ["select", "gated"], 30)
    sel = out["select"][5:].sum(axis=0)
    assert sel[40:, 40:].sum() > 0 and sel[:40].sum() == 0 and sel[40:, :40].sum() == 0
    assert sel[57:63, 55:65].sum() >= 0.9 * ev[5:29, 57:63, 55:65].sum() * 0.9  # the whole socket passes
    g = out["gated"][5:].sum(axis=0)
    assert g[17:23, 15:25].sum() > 0 and g.sum() == g[17:23, 15:25].sum()


def test_gate_opens_the_box_around_each_peak_spike():
    """The row OR then the column OR open exactly the (2r+1)^2 box around a peak spike (clipped at
    the field's edge), two connections later."""
    r = CFG.relational.gate_radius
    peak = np.zeros((6, 80, 80), bool)
    peak[0, 40, 50] = peak[0, 2, 77] = True
    comp = merge(relay("selective", "peak", (80, 80)), SILENT_EB2, gating(CFG.relational, "input", (80, 80)))
    gate = simulate(comp, {"peak": peak, "input": np.zeros_like(peak)}, ["gate"], 6)["gate"]
    want = np.zeros((80, 80), bool)
    want[40 - r:41 + r, 50 - r:51 + r] = want[:3 + r, 77 - r:] = True
    assert [bool(g.any()) for g in gate] == [False, False, False, True, False, False]
    np.testing.assert_array_equal(gate[3], want)


def test_servo_gate_grows_the_box_only_while_eb2_is_on():
    """With `servo_gate_radius` R the box is (2R+1)^2 while the EB2 intention spikes and (2r+1)^2
    otherwise; peak spikes between r and R on both sides of a neuron open it only with EB2."""
    r, R = CFG.relational.gate_radius, 24
    cfg = dataclasses.replace(CFG.relational, servo_gate_radius=R)
    peak = np.zeros((6, 80, 80), bool)
    peak[0, 60, 40] = True
    peak[0, 5, 40 - R:40 - r] = peak[0, 5, 41 + r:41 + R] = True   # all outer taps of (5, 40), none inner
    comp = merge(relay("selective", "peak", (80, 80)), relay("eb2_intention", "eb2", (1,)),
                 gating(cfg, "input", (80, 80)))
    for eb2, radius in ((False, r), (True, R)):
        ins = {"peak": peak, "input": np.zeros_like(peak), "eb2": np.full((6, 1), eb2)}
        gate = simulate(comp, ins, ["gate"], 6)["gate"][3]
        box = np.zeros((80, 80), bool)
        box[60 - radius:61 + radius, 40 - radius:41 + radius] = True
        np.testing.assert_array_equal(gate[36:], box[36:])
        assert gate[5, 40] == eb2


@pytest.mark.parametrize("cls, user", [(0, 0), (1, 0), (2, 3), (3, 3)])
def test_circuits_truth_table(cls, user):
    comp = merge(relay("cls", "c", 4), circuits(CFG.circuits, "cls", "user", 4))
    c = np.zeros((4, 4), bool)
    c[1, cls] = True
    u = np.tile(np.eye(4, dtype=bool)[user], (4, 1))
    out = simulate(comp, {"c": c, "user": u}, ["match", "nonmatch"], 4)
    assert out["match"].sum() == (cls == user) and out["nonmatch"].sum() == (cls != user)
    assert not (out["match"] | out["nonmatch"])[:, [k for k in range(4) if k != cls]].any()


def nsm_net(match_steps=(), nonmatch_steps=(), T=120):
    comp = merge(relay("match", "m", 4), relay("nonmatch", "n", 4),
                 Component({"selective": RELAY.spec((80, 80)), "memory": RELAY.spec((80, 80))}, ()),
                 nsm(CFG.nsm, "contact"))
    m, n = np.zeros((T, 4), bool), np.zeros((T, 4), bool)
    m[list(match_steps), 0] = True
    n[list(nonmatch_steps), 1] = True
    return simulate(comp, {"m": m, "n": n, "contact": np.zeros((T, 1), bool)},
                    ["eb1_intention", "eb1_cos", "eb1_cod", "precondition", "eb2_intention"], T)


def test_nsm_starts_in_search_and_moves_to_servoing_on_a_match():
    idle = nsm_net()
    assert idle["eb1_intention"][1:].all() and idle["precondition"][5:].all()
    assert not idle["eb2_intention"][20:].any() and not idle["eb1_cos"].any()
    out = nsm_net(match_steps=range(40, 60, 3))
    cos = np.flatnonzero(out["eb1_cos"][:, 0])
    assert cos.size and cos[0] == 42  # match relay at index 41, CoS one hop later
    assert not out["precondition"][cos[0] + 2:cos[0] + 10].any()
    assert out["eb2_intention"][cos[0] + 2:cos[0] + 25].any()
    assert out["eb2_intention"][cos[0] + 25:].all()  # the intention holds itself on (eb2_self)


def test_servoing_silences_the_search_cod():
    out = nsm_net(match_steps=range(20, 30, 3), nonmatch_steps=range(60, 110))
    assert out["eb2_intention"][40:].all() and not out["eb1_cod"][40:].any()


def test_cod_is_refractory_for_fifty_steps():
    out = nsm_net(nonmatch_steps=range(10, 110))
    assert np.flatnonzero(out["eb1_cod"][:, 0]).tolist() == [12, 63]  # then frozen 50 steps, again at +51


def test_actor_points_to_the_peak_only_with_the_eb2_intention():
    """The paper's actor: every direction from the selective peak (`x_source = y_source = "selective"`)."""
    shape = (80, 80)
    T = 12
    peak = np.zeros((T, 80, 80), bool)
    peak[:, 58:62, 58:62] = True  # bottom-right of the image
    eb2 = np.zeros((T, 1), bool)
    eb2[6:] = True
    comp = merge(relay("selective", "p", shape), relay("eb2_intention", "e", 1), relay("eb2_cos", "c", 1),
                 actor(dataclasses.replace(CFG.actor, x_source="selective", y_source="selective", z_radius=4.0), shape))
    out = simulate(comp, {"p": peak, "e": eb2, "c": np.zeros((T, 1), bool)}, ["actor"], T)["actor"]
    assert not out[:7].any()
    assert out[8:].any(axis=0).astype(int).tolist() == [0, 1, 0, 1, 0]
    assert DIRECTIONS == ("-z", "-y", "+y", "+x", "-x")


@pytest.mark.parametrize("override, message", [
    ("selective.bogus=1", "selective.bogus: unknown key; valid keys here: neuron, kernel, input_weight"),
    ("selective.neuron.du=5000", "selective.neuron.du = 5000 is outside the allowed range 0..4095"),
    ("run.target='hdmi2'", "run.target = 'hdmi2'; allowed: usb, ethernet, hdmi, displayport"),
])
def test_config_errors_name_the_key(override, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        load_config(overrides=[override])


@pytest.mark.parametrize("overrides, message", [
    (["relational.servo_gate_radius=13"], "relational.servo_gate_radius = 13: must be 0 (off) or above gate_radius = 13"),
    (["relational.gate_radius=0"], "relational.servo_gate_radius = 24: must be 0 (off) or above gate_radius = 0"),
    (["relational.gate_neuron.vth=1"], "relational.gate_neuron.vth = 1: must be 0 while servo_gate_radius is on"),
])
def test_values_that_must_agree_are_checked_by_the_loader(tmp_path, overrides, message):
    """Cross-field checks name the file and key, before anything is built; turned off, the values load."""
    from neurojax.engine.config import config_dir
    cfg = tmp_path / "mine.toml"
    cfg.write_text(f'extends = "{(config_dir() / "paper.toml").as_posix()}"\n')
    with pytest.raises(ValueError, match="mine.toml: " + re.escape(message)):
        load_config(cfg, overrides)
    assert load_config(cfg, [*overrides, "relational.servo_gate_radius=0"]).relational.servo_gate_radius == 0


def test_config_missing_section_is_named(tmp_path):
    from neurojax.engine.config import config_dir
    text = (config_dir() / "paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text[:text.index("[nsm]")] + text[text.index("[actor]"):])
    with pytest.raises(ValueError, match="bad.toml: nsm: missing value"):
        load_config(bad)


def test_neuron_config_ranges_are_the_engines():
    """One owner of the register widths: a config value the engine would refuse is refused by the loader."""
    import dataclasses as dc

    from neurojax.engine.neurons.spec import RANGES
    from neurojax.paper.component import NeuronConfig
    for f in dc.fields(NeuronConfig):
        if f.name in RANGES:
            assert f.metadata["range"] == RANGES[f.name], f.name
