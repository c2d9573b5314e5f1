"""The spiking insertion actor: encoding, float == Loihi fixed point, weights file, training, and insertion in the physics."""
from __future__ import annotations

import csv

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.engine.config import ConfigError
from neurojax.engine.network import build
from neurojax.experiments import insertion_training as T
from neurojax.experiments.closed_loop import spiking_actor
from neurojax.paper import insertion_actor as ia
from robot import arm as A
from robot import insertion_phase as I
from robot.socketboard import SOCKETS

ETH = SOCKETS.index("ethernet")
SEED = 424242  # development seed of the reset noise


def test_encoder_spikes_floor_of_steps_times_activation_and_the_target_every_step():
    cfg = ia.ActorConfig()
    a = ia.stimulus(cfg, np.array([3.0, -7.0]), 4.0, 2)
    assert a.shape == (cfg.n_in,) and a.max() <= 1.0 and a[-4:].tolist() == [0, 0, 1, 0]
    s = ia.encode(cfg, a)
    assert s.shape == (cfg.steps, cfg.n_in) and set(np.unique(s)) <= {0.0, 1.0}
    np.testing.assert_array_equal(s.sum(0), np.floor(cfg.steps * a + 1e-6))
    assert s[:, -2].all() and not s[:, -1].any()


def test_float_actor_is_the_fixed_point_network(tmp_path):
    """Trained float model and deployed Loihi network spike the same (not only close), so they move alike."""
    cfg = ia.ActorConfig()
    p = ia.init_params(cfg, jax.random.PRNGKey(3))
    p["dec_w"] = jax.random.normal(jax.random.PRNGKey(4), (3, cfg.n_decode))
    ia.save(ia.export(p, cfg, {"note": "test"}), tmp_path / "a.npz")
    w = ia.load_weights(tmp_path / "a.npz")
    assert w.meta == {"note": "test"} and all(x.dtype == np.int32 and (x % 2 == 0).all() for x in w.w)
    fp, actor = ia.float_params(w), ia.Actor(w, build(ia.network_spec(w)))
    rng = np.random.default_rng(0)
    for _ in range(40):
        d, f, t = rng.uniform(-25, 25, 2), rng.uniform(0, 14), int(rng.integers(4))
        spikes = jnp.asarray(ia.encode(cfg, ia.stimulus(cfg, d, f, t)))
        np.testing.assert_array_equal(np.asarray(ia.rates(cfg, fp, spikes)),
                                      np.asarray(ia.fixed_rates(actor.net, spikes, cfg.steps)))
        vf = np.asarray(ia.act(cfg, fp, jnp.asarray(d, jnp.float32), jnp.float32(f), jnp.int32(t)))
        np.testing.assert_allclose(ia.policy(actor, d, f, t) * 1e3, vf, rtol=1e-5, atol=1e-5)
        assert np.hypot(*vf[:2]) <= np.sqrt(2) * cfg.speed_xy and abs(vf[2]) <= cfg.speed_z


def test_missing_weights_and_bad_config_fail_with_the_file_and_field(tmp_path):
    with pytest.raises(FileNotFoundError, match="train-insertion-actor"):
        ia.load_weights(tmp_path / "none.npz")
    with pytest.raises(ConfigError, match="push_high_n"):
        T.load_config(overrides=["train.push_low_n=5", "train.push_high_n=1"])
    with pytest.raises(ConfigError, match="steps"):
        T.load_config(overrides=["model.steps=0"])


def _records(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, ["seed", "target", "success", "contact_x_mm", "contact_y_mm"])
        w.writeheader()
        w.writerows(rows)
    return path


def test_landing_offsets_are_hole_minus_contact_and_refuse_evaluation_seeds(tmp_path):
    centres = np.array([[25.0, -18.75], [-25.0, -18.75], [-25.0, 18.75], [25.0, 18.75]])
    rows = [dict(seed=5, target="hdmi", success="true", contact_x_mm=-23.0, contact_y_mm=20.0),
            dict(seed=6, target="usb", success="false", contact_x_mm=0.0, contact_y_mm=0.0)]
    tg, off = T.landing_offsets([_records(tmp_path / "r.csv", rows)], centres)
    assert tg.tolist() == [SOCKETS.index("hdmi")] and off.tolist() == [[-2.0, -1.25]]
    rows[1]["seed"] = 1_000_000
    with pytest.raises(ValueError, match="evaluation seed"):
        T.landing_offsets([_records(tmp_path / "e.csv", rows)], centres)


def test_policy_search_lowers_the_miss_rate_on_the_model():
    """A few dozen updates on a short horizon make more of the model's searches insert."""
    cfg = T.load_config(overrides=["train.iterations=40", "train.warm_iterations=0", "train.batch=64",
                                   "train.horizon_s=6.0", "train.dt_s=0.2", "model.hidden=[16,16]",
                                   "train.search_lr=1e-2", "train.search_lr_final=1e-3"])
    ins = A.load_config(overrides=["insertion.enabled=true"]).insertion
    rng = np.random.default_rng(0)
    offsets = (rng.normal(0, 3.0, (64, 2)) + [4.0, 0.0]).astype(np.float32)  # holes mostly 4 mm in +x
    targets = rng.integers(0, 4, 64).astype(np.int32)
    _, hist = T.train(cfg, ins, targets, offsets, log=lambda s: None)
    assert {h["phase"] for h in hist} == {"policy search"} and len(hist) == 40
    first = np.mean([h["miss"] for h in hist[:5]])
    last = np.mean([h["miss"] for h in hist[-5:]])
    assert last < first - 0.1, (first, last)


@pytest.fixture(scope="module")
def plug_arm():
    return A.make_arm(A.load_config(overrides=["insertion.enabled=true", 'insertion.opening="plug"',
                                               'insertion.policy="spiking"']))


def _still(k):
    return np.zeros((10, 3))


@pytest.mark.parametrize("off", [[0.003, 0.0], [-0.002, 0.003], [0.0, -0.006]])
def test_shipped_actor_inserts_from_where_the_servo_lands(plug_arm, off):
    hole = np.array(plug_arm.spec.holes[ETH])
    c = plug_arm.spec.insertion
    rng = np.random.default_rng(SEED)
    s, o = I.descend_to_contact(plug_arm, A.reset(plug_arm, rng), hole[:2] + off, 0.005, 3000, _still)
    assert bool(o.contact) and o.tip_pos[2] > 0.0
    r = I.run_insertion(plug_arm, s, o, ETH, 30.0, rng, _still, spiking_actor(c))
    assert r.inserted and not r.bad and r.tip[-1, 2] < -c.insert_depth, (off, r.time_s)


def test_shipped_actor_does_not_insert_a_misplaced_plug(plug_arm):
    """Landed between the sockets, 30 mm from every hole centre: the search stays on the flat top."""
    rng = np.random.default_rng(SEED)
    s, o = I.descend_to_contact(plug_arm, A.reset(plug_arm, rng), np.array([0.0, 0.0]), 0.005, 3000, _still)
    r = I.run_insertion(plug_arm, s, o, ETH, 30.0, rng, _still, spiking_actor(plug_arm.spec.insertion))
    assert not r.inserted and not r.bad and r.tip[:, 2].min() > -5e-4
    assert r.peak_force_n <= plug_arm.spec.insertion.max_force


@pytest.mark.parametrize("lead, caught", [(0.0, True), (None, False)])
def test_lead_bound_keeps_a_caught_plug_under_the_force_limit(lead, caught):
    """A landing 10 mm off its hole (development seed 300039) whose plug catches on the hole's edge: with
    an unbounded target lead the arm winds up and the plug snaps free above `max_force`; with the
    shipped `max_lead` the push stays under it."""
    sets = ["insertion.enabled=true", 'insertion.opening="plug"', 'insertion.policy="spiking"']
    arm = A.make_arm(A.load_config(overrides=sets + ([f"insertion.max_lead={lead}"] if lead is not None else [])))
    c = arm.spec.insertion
    rng = np.random.default_rng(300039)
    s, o = I.descend_to_contact(arm, A.reset(arm, rng), np.array([-0.029406, -0.027709]), 0.005, 3000, _still)
    r = I.run_insertion(arm, s, o, ETH, 30.0, rng, _still, spiking_actor(c))
    assert not r.bad and len(r.push) == len(r.tip) and r.peak_force_n == pytest.approx(r.push[1:].max())
    assert (r.peak_force_n > c.max_force) == caught, r.peak_force_n


def test_cli_trains_an_actor_and_costs_it_on_loihi(tmp_path):
    """`train-insertion-actor` writes weights the actor loads; `loihi --insertion-actor` costs that network."""
    import json

    from neurojax import cli
    rec = _records(tmp_path / "r.csv", [dict(seed=7, target="usb", success="true", contact_x_mm=27.0,
                                             contact_y_mm=-18.0)])
    out = tmp_path / "a.npz"
    assert cli.main(["train-insertion-actor", str(rec), "--out", str(out), "--set", "train.warm_iterations=5",
                     "model.hidden=[8,8]"]) == 0
    w = ia.load_weights(out)
    assert w.model.hidden == (8, 8) and w.meta["landings"] == 1 and "train-insertion-actor" in w.meta["command"]
    assert cli.main(["train-insertion-actor", str(rec), "--out", str(out)]) == 2   # exists: --overwrite needed
    assert cli.main(["loihi", "--insertion-actor", str(out), "--out", str(tmp_path / "loihi")]) == 0
    s = json.loads((tmp_path / "loihi" / "summary.json").read_text())
    assert s["neurons"] == 8 + 8 + w.model.n_out and s["cores"] == 3
    assert s["synapses"] == 8 * w.model.n_in + 8 * 8 + w.model.n_out * 8


def test_es_gradient_points_to_the_better_member_of_each_pair():
    from neurojax.experiments import insertion_es as ES
    es = T.ESConfig(pairs=3, sigma=0.1)
    eps = {"w": jnp.eye(3, dtype=jnp.float32)}                  # pair i perturbs weight i alone
    fitness = jnp.asarray([5.0, 1.0, 2.0, 0.0, 3.0, 4.0])      # + then -: pair 0's + wins, pairs 1 and 2's - win
    g = np.asarray(ES.es_gradient(es, fitness, eps, {"w": jnp.float32(2.0)})["w"])
    assert g[0] < 0 < g[1] and g[2] > 0                         # the descent -g goes toward each pair's winner
    np.testing.assert_allclose(-g, np.array([1.0, -0.4, -0.4]) / (2 * 3 * 0.1) * 2.0, rtol=1e-6)
    swapped = ES.es_gradient(es, jnp.concatenate([fitness[3:], fitness[:3]]), eps, {"w": jnp.float32(2.0)})["w"]
    np.testing.assert_allclose(swapped, -g, rtol=1e-6)
    r = ES.reward(T.ESConfig(horizon_s=10.0, time_weight=0.3, force_weight=1.0), 10.0,
                  ES.Scores(jnp.asarray([True, True, False]), jnp.asarray([5.0, 2.0, 10.0]), jnp.asarray([3.0, 12.0, 1.0]),
                            jnp.asarray([False, False, False])))
    np.testing.assert_allclose(r, [1 - 0.15, 1 - 0.06 - 1.0, -0.3], rtol=1e-6)


def test_es_checkpoint_round_trips_and_cases_refuse_evaluation_seeds(tmp_path):
    from neurojax.experiments import insertion_es as ES
    es = T.ESConfig()
    p = ia.init_params(ia.ActorConfig(hidden=(4, 4)), jax.random.PRNGKey(0))
    st = ES.initial_state(p, es)
    st = {**st, "generation": 3, "best_reward": 0.5, "history": [{"generation": 1, "mean_time_s": None, "inserted": 2}]}
    ES.save_checkpoint(tmp_path / "c.msgpack", st)
    back = ES.load_checkpoint(tmp_path / "c.msgpack", ES.initial_state(p, es))
    assert back["generation"] == 3 and back["best_reward"] == 0.5 and back["history"] == st["history"]
    assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(st["opt"]), jax.tree.leaves(back["opt"])))
    rows = [dict(seed=5, target="hdmi", success="true", contact_x_mm=-23.0, contact_y_mm=20.0),
            dict(seed=6, target="usb", success="false", contact_x_mm=0.0, contact_y_mm=0.0)]
    cases = ES.landing_cases([_records(tmp_path / "r.csv", rows)])
    assert [(c[0], c[2]) for c in cases] == [("hdmi", 5)] and np.allclose(cases[0][1], [-0.023, 0.02])
    rows[0]["seed"] = 1_000_001
    with pytest.raises(ValueError, match="evaluation seed"):
        ES.landing_cases([_records(tmp_path / "e.csv", rows)])
    with pytest.raises(ConfigError, match="es.arrays"):
        T.load_config(overrides=['es.arrays=["w4"]'])


def test_es_members_perturb_only_the_named_arrays():
    from neurojax.experiments import insertion_es as ES
    es = T.ESConfig(pairs=2, arrays=("dec_b",))
    p = ia.init_params(ia.ActorConfig(hidden=(4, 4)), jax.random.PRNGKey(0))
    pop, eps = ES.members(es, p, ES._scales(p), jax.random.PRNGKey(1))
    assert set(eps) == {"dec_b"} and pop["w1"].shape == (5,) + p["w1"].shape
    assert all(np.array_equal(pop["w1"][i], p["w1"]) for i in range(5))
    np.testing.assert_allclose(pop["dec_b"][1] + pop["dec_b"][3], 2 * p["dec_b"], atol=1e-6)  # antithetic
    assert np.array_equal(pop["dec_b"][0], p["dec_b"]) and not np.array_equal(pop["dec_b"][1], p["dec_b"])


def test_cli_es_options_need_es_and_a_checkpoint(tmp_path):
    from neurojax import cli
    rec = _records(tmp_path / "r.csv", [dict(seed=7, target="usb", success="true", contact_x_mm=27.0, contact_y_mm=-18.0)])
    out = tmp_path / "a.npz"
    assert cli.main(["train-insertion-actor", str(rec), "--out", str(out), "--resume"]) == 2       # without --es
    assert cli.main(["train-insertion-actor", str(rec), "--out", str(out), "--es", "--resume"]) == 2  # no checkpoint
    assert not out.exists()


def test_cli_es_fine_tune_on_native_episodes_writes_weights_and_resumes(tmp_path):
    """Two generations of the fine-tune on native episodes from the shipped actor: weights, checkpoint, resume."""
    from neurojax import cli
    rec = _records(tmp_path / "r.csv", [dict(seed=7, target="ethernet", success="true", contact_x_mm=27.0,
                                             contact_y_mm=19.5)])
    out = tmp_path / "a.npz"
    args = ["train-insertion-actor", str(rec), "--es", "--backend", "native", "--out", str(out), "--set",
            'insertion.opening="plug"', "es.pairs=1", "es.horizon_s=0.2"]
    assert cli.main([*args, "es.generations=1"]) == 0
    w = ia.load_weights(out)
    assert w.meta["generations_done"] == 1 and w.meta["landings"] == 1 and w.meta["backend"] == "native"
    assert cli.main([*args, "es.generations=2"]) == 2                      # the checkpoint is there: --resume
    assert cli.main([*args, "es.generations=2", "--resume"]) == 0
    w = ia.load_weights(out)
    assert w.meta["generations_done"] == 2 and [h["generation"] for h in w.meta["history"]] == [1, 2]


@pytest.mark.gpu
def test_es_scores_the_same_search_on_mjx_as_the_native_loop():
    """One generation's candidates on MJX episodes and on the native loop from the same landing: same shapes,
    and the centre (the shipped actor) inserts on both from 2 mm off the Ethernet hole."""
    from neurojax.experiments import insertion_es as ES
    cfg = T.load_config(overrides=["es.pairs=1", "es.horizon_s=4.0"])
    sets = ["insertion.enabled=true", 'insertion.opening="plug"']
    arm_n = A.make_arm(A.load_config(overrides=sets))
    arm_m = A.make_arm(A.load_config(overrides=[*sets, 'backend="mjx"']))
    hole = np.asarray(arm_n.spec.holes[SOCKETS.index("ethernet")])
    native, land = ES.landings(arm_n, [("ethernet", hole[:2] + [0.002, 0.0], 424242)])
    p = ia.float_params(ia.load_weights())
    key = jax.random.PRNGKey(0)
    pop, _ = ES.members(cfg.es, p, ES._scales(p), key)
    m = ES.mjx_scores(arm_m, cfg.model, cfg.es)(pop, land)
    n = ES.native_scores(arm_n, cfg.model, cfg.es, native)(pop, land)
    assert m.inserted.shape == n.inserted.shape == (3, 1)
    assert bool(m.inserted[0, 0]) and bool(n.inserted[0, 0]) and not bool(m.bad.any())
