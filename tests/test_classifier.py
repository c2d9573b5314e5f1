"""Spiking socket classifier: deployed fixed network == numpy integer reference, training, data determinism."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.experiments.classifier import config as cconfig
from neurojax.experiments.classifier import data as cdata
from neurojax.paper.classifier import deploy, scnn
from neurojax.experiments.classifier import train
from neurojax.engine.network import NetworkSpec, build, run

LAYERS = ("in", "c1", "p1", "c2", "p2", "fc1", "out")
PROBES = tuple(f"cls_{k}.s" for k in LAYERS)


# ------------------------------------------------------------------ numpy reference (lava-semantics.md)
def _decay(x, k):
    p = x * (4096 - k)
    return np.sign(p) * (np.abs(p) >> 12)


def _lif(u, v, a, du, dv, vth):
    """One bit-accurate Loihi LIF step (int64): returns spikes, u, v."""
    x = _decay(u, du + 1) + (a << 6)
    u = np.where(x > 2**23, x - 2**24, np.where(x <= -2**23, x + 2**24, x))
    v = np.clip(_decay(v, dv) + u + 0, -(2**23 - 1), 2**23 - 1)
    s = v > (vth << 6)
    return s, u, np.where(s, 0, v)


def _conv(x, k, stride, pad):
    """Integer 2-D cross-correlation: x [C, H, W], k [O, C, kh, kw] -> [O, H', W'] (int64)."""
    O, C, kh, kw = k.shape
    xp = np.pad(x.astype(np.int64), ((0, 0), (pad, pad), (pad, pad)))
    Ho = (xp.shape[1] - kh) // stride + 1
    Wo = (xp.shape[2] - kw) // stride + 1
    out = np.zeros((O, Ho, Wo), np.int64)
    for i in range(kh):
        for j in range(kw):
            patch = xp[:, i:i + stride * Ho:stride, j:j + stride * Wo:stride]   # [C, Ho, Wo]
            out += np.einsum("oc,chw->ohw", k[:, :, i, j].astype(np.int64), patch)
    return out


def reference(weights: deploy.Weights, events: np.ndarray) -> dict:
    """Spikes of every layer for events bool[T, 40, 40] over T + 7 steps, by plain numpy."""
    m = weights.model
    w1, w2, w3, w4 = (np.asarray(w, np.int64) for w in weights.w)
    c1, c2 = m.channels
    n = m.size
    shapes = {"in": (1, n, n), "c1": (c1, n, n), "p1": (c1, n // 2, n // 2), "c2": (c2, n // 2, n // 2),
              "p2": (c2, n // 4, n // 4), "fc1": (m.hidden,), "out": (m.n_classes,)}
    relay = (4095, 4095, 0)
    par = {"in": relay, "c1": (m.du, m.dv, weights.vth[0]), "p1": relay, "c2": (m.du, m.dv, weights.vth[1]),
           "p2": relay, "fc1": (m.du, m.dv, weights.vth[2]), "out": (m.du, m.dv, weights.vth[3])}
    pool = lambda s: s.reshape(s.shape[0], s.shape[1] // 2, 2, s.shape[2] // 2, 2).sum(axis=(2, 4))  # noqa: E731
    u = {k: np.zeros(s, np.int64) for k, s in shapes.items()}
    v = {k: np.zeros(s, np.int64) for k, s in shapes.items()}
    s = {k: np.zeros(sh, bool) for k, sh in shapes.items()}
    ext = np.zeros((1, n, n), np.int64)
    T = events.shape[0]
    rec = {k: [] for k in shapes}
    for t in range(T + deploy.LATENCY):
        a = {"in": ext,                                          # every connection: last step's spikes
             "c1": _conv(s["in"], w1, 1, 2), "p1": pool(s["c1"].astype(np.int64)),
             "c2": _conv(s["p1"], w2, 1, 1), "p2": pool(s["c2"].astype(np.int64)),
             "fc1": w3 @ s["p2"].reshape(-1).astype(np.int64), "out": w4 @ s["fc1"].astype(np.int64)}
        for k in shapes:
            s[k], u[k], v[k] = _lif(u[k], v[k], a[k], *par[k])
            rec[k].append(s[k].copy())
        ext = (events[t] if t < T else np.zeros((n, n), bool)).astype(np.int64)[None]
    return {k: np.stack(r) for k, r in rec.items()}


def _random_weights(seed: int = 0) -> deploy.Weights:
    cfg = scnn.ModelConfig()
    p = scnn.SCNN(cfg).init(jax.random.PRNGKey(seed), jnp.zeros((1, 2, cfg.size, cfg.size)))
    return deploy.export(p, cfg)


def _events(seed: int, T: int = 8, rate: float = 0.2) -> np.ndarray:
    g = np.random.default_rng(seed)
    x = g.uniform(size=(T, 40, 40)) < rate
    x[:, :8] = False          # structure: empty borders, like a gated socket
    x[:, -8:] = False
    return x


def test_deployed_matches_numpy_reference(tmp_path):
    """Bit-exact: every layer's spikes of the engine network == the numpy integer reference."""
    sets = [("random", _random_weights(3))]
    if deploy.DEFAULT_PATH.is_file():
        sets.append(("shipped", deploy.load_weights()))
    for name, w in sets:
        path = tmp_path / f"{name}.npz"
        deploy.save(w, path)
        w = deploy.load_weights(path)
        for seed, rate in ((1, 0.2), (2, 0.4)):
            ev = _events(seed, rate=rate)
            got = deploy.run_fixed(ev[None], path, PROBES)
            ref = reference(w, ev)
            for k in LAYERS:
                np.testing.assert_array_equal(got[f"cls_{k}.s"][0].reshape(ref[k].shape), ref[k],
                                              err_msg=f"{name} {k}")
            assert ref["c1"].any() and ref["fc1"].any()


def test_deployed_fixed_tracks_float_model(tmp_path):
    """The float SCNN with the dequantised weights is the fixed network shifted by LATENCY (to rounding)."""
    w = _random_weights(5)
    path = tmp_path / "w.npz"
    deploy.save(w, path)
    w = deploy.load_weights(path)
    ev = np.stack([_events(7)])
    got = deploy.run_fixed(ev, path, PROBES)
    model = scnn.SCNN(dataclasses.replace(w.model, quant_aware=False))
    layers = model.apply(deploy.float_params(w), jnp.asarray(ev, jnp.float32), all_layers=True)
    for i, k in enumerate(LAYERS[1:]):
        f = np.asarray(layers[i])[0]
        d = got[f"cls_{k}.s"][0].reshape((-1,) + f.shape[1:])[i + 2:i + 2 + f.shape[0]]
        assert np.mean(f != d) < 0.01, k


def test_pipeline_embedding():
    """load_deployed adds to a larger network fed by a (40, 40) population; latency is 7 steps."""
    from neurojax.engine.neurons.spec import LIF

    w = _random_weights(1)
    d = deploy.load_deployed("gated", weights=w)
    pops = {"gated": LIF((40, 40), du=4095, dv=4095, vth=0), **d.populations}
    from neurojax.engine.connections import OneToOne
    from neurojax.engine.network import Connect
    spec = NetworkSpec(pops, (Connect("ev", "gated", OneToOne(weight=1)),) + d.connections,
                       inputs={"ev": (1600,)}, probes=("gated.s", d.output + ".s"))
    net = build(spec)
    ev = np.zeros((12, 1600), bool)
    ev[0] = _events(4, T=1).reshape(-1)
    _, out = run(net, net.params, net.state, {"ev": jnp.asarray(ev)})
    first_gated = int(np.argmax(np.asarray(out["gated.s"]).reshape(12, -1).any(1)))
    first_out = np.nonzero(np.asarray(out[d.output + ".s"]).any(1))[0]
    assert d.output == "cls_out" and d.input == "cls_in" and d.latency == 7
    if first_out.size:
        assert first_out[0] - first_gated >= d.latency


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 160x120 camera (same scene and DVS) keeps the render cheap; 3 bins of 2 scenes."""
    from neurojax.engine.config import config_dir

    text = (config_dir() / "scene.toml").read_text()
    for a, b in (("width = 640", "width = 160"), ("height = 480", "height = 120"),
                 ("focal_px = 640.0", "focal_px = 160.0")):
        assert a in text
        text = text.replace(a, b)
    rig = tmp_path_factory.mktemp("rig") / "scene_small.toml"
    rig.write_text(text)
    cfg = dataclasses.replace(cdata.DataConfig(), bins=3)
    return cfg, str(rig), cdata.make_dataset(cfg, [11, 12], str(rig), unroll=False)


def test_data_deterministic(tiny):
    cfg, rig, (x, y) = tiny
    assert x.shape == (8, 3, 40, 40) and x.dtype == bool
    np.testing.assert_array_equal(y, [0, 1, 2, 3] * 2)
    x2, _ = cdata.make_dataset(cfg, [12, 13], rig, unroll=False)         # scene 12 in another chunk position
    np.testing.assert_array_equal(x[4:], x2[:4])
    assert x.sum() > 0
    assert not set(cdata.train_seeds(0, 1000)) & set(cdata.held_out_seeds(0, 1000))
    assert cdata.train_seeds(99, 10).max() < cdata.HELD_OUT_BASE <= cdata.held_out_seeds(0, 1).min()


def test_training_end_to_end(tiny, tmp_path):
    _, _, (x, y) = tiny
    cfg = cconfig.load_config(None, ["train.epochs=1", "train.batch=4", "model.hidden=16", "model.channels=[2, 4]",
                                     "data.bins=3"])
    params, hist = train.train(cfg, x, y, log=lambda s: None)
    assert len(hist) == 1 and np.isfinite(hist[0]["loss"])
    w = deploy.export(params, cfg.model, {"test": True})
    deploy.save(w, tmp_path / "w.npz")
    cls, counts = deploy.classify(x[0], tmp_path / "w.npz")
    assert 0 <= cls < 4 and counts.shape == (4,) and cls == int(np.argmax(counts))
    full = deploy.run_fixed(x[:1], tmp_path / "w.npz", ("cls_out.s",))["cls_out.s"][0]
    np.testing.assert_array_equal(counts, full.sum(0))


def test_config_rejects_unknown_key():
    with pytest.raises(ValueError, match="valid keys"):
        cconfig.load_config(None, ["model.chanels=[4, 8]"])


def test_training_gate_matches_pipeline_gate():
    """The pipeline-like training box starts at the pipeline's gate radius: the shipped weights need it."""
    from neurojax.paper import load_config
    assert cconfig.load_config().data.dense_min == load_config().relational.gate_radius


def test_dense_gate_box_around_densest_spot():
    tot = np.zeros((40, 40), np.int64)
    tot[10:14, 5:35] = 1          # a long bar ...
    tot[19:24, 27:32] = 9         # ... and a dense 5x5 blob: the gate centres on the blob
    keep = cdata.dense_gate(tot, 5.0)
    ys, xs = np.nonzero(keep)
    assert (ys.min(), ys.max(), xs.min(), xs.max()) == (16, 26, 24, 34)
    assert cdata.dense_gate(np.zeros((40, 40)), 5.0).all()


def test_train_init_weights(tiny):
    _, _, (x, y) = tiny
    w = deploy.load_weights()
    cfg = cconfig.load_config(None, ["train.epochs=1", "train.lr=0.0", f'train.init_weights="{deploy.DEFAULT_PATH}"',
                                     "data.bins=3"])
    params, _ = train.train(cfg, x[:4], y[:4], log=lambda s: None)
    start = deploy.float_params(w)["params"]
    for name in deploy.LAYERS:   # lr 0: training ends where the weights file started it
        np.testing.assert_array_equal(np.asarray(params["params"][name]), np.asarray(start[name]))


def test_artefacts_drive_augment():
    """augment applies exactly the artefacts draw_artefacts reports (benchmarks/classifier_errors.py relies on it)."""
    quad = np.zeros((3, 80, 80), bool)
    quad[:, 35:45, 30:50] = True                   # a 20 x 10 px socket, every step
    base = dict(shift_px=0, centre_jitter_px=0.0, dropout_max=0.0, p_gated_lif=0.0, clip_min=1.0, clip_max=1.0)
    none = cdata.DataConfig(**base, p_disc=0.0, p_box=0.0)
    assert cdata.draw_artefacts(none, 7, 1, (3, 40, 40)).clip == "none"
    np.testing.assert_array_equal(cdata.augment(none, quad, 7, 1), quad[:, 20:60, 20:60])
    disc = cdata.DataConfig(**{**base, "clip_min": 0.5, "clip_max": 0.5}, p_disc=1.0)
    a = cdata.draw_artefacts(disc, 7, 1, (3, 40, 40))
    assert a.clip == "disc" and math.isnan(a.dense_half) and a.keep.all()
    kept = cdata.augment(disc, quad, 7, 1)
    assert 0 < kept.sum() < quad.sum() and not kept[:, 15:25, 10].any()   # the socket's ends are cut
    dense = cdata.DataConfig(**base, p_dense=1.0, dense_min=3.0, dense_max=3.0)
    a = cdata.draw_artefacts(dense, 7, 1, (3, 40, 40))
    assert a.dense_half == 3.0
    ys, xs = np.nonzero(cdata.augment(dense, quad, 7, 1)[0])
    assert np.ptp(ys) <= 6 and np.ptp(xs) <= 6


def test_shipped_classifier_on_the_committed_views():
    """Regression: the shipped fixed-point classifier on 64 committed views (development scene seeds,
    tests/data/make_classifier_set.py) gives the recorded predictions, and they are right."""
    z = np.load(Path(__file__).parent / "data" / "classifier_set.npz")
    x = np.unpackbits(z["bits"], axis=-1, count=int(z["shape"][-1])).astype(bool).reshape(tuple(z["shape"]))
    pred, _ = deploy.classify_batch(x)
    np.testing.assert_array_equal(pred, z["predictions"])
    assert np.mean(pred == z["labels"]) >= 0.95


def test_retimed_classifier_forgets_a_view_at_once(tmp_path):
    """With the current decay retimed to du = 4095 the hidden layer stops within a step of the
    pipeline latency after its input ends; the du = 1023 network goes on for 10 steps or more."""
    z = np.load(Path(__file__).parent / "data" / "classifier_set.npz")
    x = np.unpackbits(z["bits"], axis=-1, count=int(z["shape"][-1])).astype(bool).reshape(tuple(z["shape"]))[:8]
    T = x.shape[1]
    ev = np.concatenate([x, np.zeros((len(x), 24) + x.shape[2:], bool)], 1)
    base = deploy.load_weights()
    slow = base if base.model.du == 1023 else deploy.retime(base, 1023)
    fast = deploy.retime(slow, 4095)
    assert fast.vth == tuple(max(1, round(v / 4)) for v in slow.vth)
    tails = {}
    for name, w in (("slow", slow), ("fast", fast)):
        deploy.save(w, tmp_path / f"{name}.npz")
        fc1 = deploy.run_fixed(ev, tmp_path / f"{name}.npz", probes=("cls_fc1.s",))["cls_fc1.s"]
        last = [np.flatnonzero(f.reshape(len(f), -1).any(1))[-1] + 1 for f in fc1]   # 1-based last spiking step
        tails[name] = min(last) - T                                                  # steps after the input ended
    assert tails["fast"] <= deploy.LATENCY - 1 and tails["slow"] >= deploy.LATENCY - 2 + 10, tails


def test_train_init_weights_of_another_decay_are_retimed(tiny):
    _, _, (x, y) = tiny
    w = deploy.load_weights()
    du = 1023 if w.model.du == 4095 else 4095
    cfg = cconfig.load_config(None, ["train.epochs=1", "train.lr=0.0", f'train.init_weights="{deploy.DEFAULT_PATH}"',
                                     "data.bins=3", f"model.du={du}"])
    params, _ = train.train(cfg, x[:4], y[:4], log=lambda s: None)
    want = deploy.retime(w, du)
    assert want.vth != w.vth
    start = deploy.float_params(want)["params"]
    for name in deploy.LAYERS:   # lr 0: training ends at the retimed weights (w / retimed vth)
        np.testing.assert_array_equal(np.asarray(params["params"][name]), np.asarray(start[name]))
