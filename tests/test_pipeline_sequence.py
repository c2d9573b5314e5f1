"""The whole pipeline at the home pose, end to end: `neurojax run` on one seed (usb), and the ethernet
search over eight fixed development seeds, batched, on the CPU rig (docs/reproduction.md has 50 seeds
per target on the full rig: ethernet 80 %)."""
import json

import pytest

from neurojax.cli import main


@pytest.fixture(scope="module")
def usb(tmp_path_factory):
    out = tmp_path_factory.mktemp("usb")
    assert main(["run", "--target", "usb", "--steps", "120", "--seed", "0", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_usb_is_found_first_and_the_actor_points_bottom_right(usb):
    out, s = usb
    assert s["peak_location"] == "usb" and s["visited"][0] == "usb"
    assert s["first_dnf_spike_step"] < s["peak_formed_step"] < s["cos_step"] < s["eb2_onset_step"]
    assert s["final_selection"] == "usb" and s["cod_steps"] == []
    assert s["actor_output"] == [0, 1, 0, 1, 0]
    assert (out / "traces.npz").is_file()
    assert s["events_per_socket"]["usb"] > s["events_per_socket"]["ethernet"]


def test_ethernet_is_found_after_mismatches_and_the_memory_moves_the_peak():
    """Seeds 0..7, 400 steps (as `neurojax reproduce`): the peak visits other sockets first, each CoD
    commits its socket to memory and moves the peak on, and most runs end on ethernet, having visited
    each socket once, with the CoS after the first CoD and the actor pointing bottom-left once EB2 has run."""
    from neurojax.experiments import reproduce as rp
    from neurojax.paper import load_config
    rows = rp.run(load_config(None, ['run.scene="rig_cpu.toml"']), list(range(8)), ["ethernet"], 400, batch=8)
    found = [r for r in rows if r["final_selection"] == "ethernet"]
    assert len(found) >= 5 and sum(r["cos_step"] is not None for r in found) >= 4
    for r in rows:
        assert r["first_cod_step"] is not None
    for r in found:
        assert len(r["visited"]) == len(set(r["visited"])) and r["visited"][-1] == "ethernet" and len(r["visited"]) >= 2
        if r["cos_step"] is None:    # the answer "ethernet" can come after the 400 steps
            continue
        assert r["first_cod_step"] < r["cos_step"]
        if r["cos_step"] < 380:   # EB2 starts 8 steps after the CoS; the actor then needs the peak's spikes
            assert r["actor_output"] == [0, 1, 0, 0, 1]


def test_the_chunked_run_equals_one_compiled_call():
    """`neurojax run` senses and simulates a chunk of steps per call (progress, Ctrl-C between calls):
    its events and every probe equal one `make_home_events` + `run_home` call, bit for bit."""
    import jax
    import numpy as np

    from neurojax.experiments import home_pose as home
    from neurojax.paper import build_pipeline, load_config

    cfg = load_config(None)
    rig = home.load_rig("rig_cpu.toml")
    pipe = build_pipeline(cfg, probes=("selective.s", "memory.v", "eb1_cod.s", "actor.s"))
    key, steps = jax.random.PRNGKey(3), 23   # 3 chunks of 10, the last cut
    done = []
    events, out = home.sense_and_run(pipe, rig, key, steps, "ethernet", done.append)
    ref_events = np.asarray(jax.jit(home.make_home_events(rig), static_argnums=1)(key, steps))
    ref = home.run_home(pipe, ref_events, "ethernet")
    assert done == [10, 20, 23] and np.array_equal(events, ref_events)
    assert out.keys() == ref.keys() and all(np.array_equal(out[k], ref[k]) for k in ref)


def test_home_env_is_a_pure_reset_step_over_a_pytree():
    """`HomeEnv` enters jit and vmap as an argument: a batch of keys gives each key's own events,
    events come from the board (a blank board senses nothing after the start-up noise settles)."""
    import dataclasses

    import jax
    import jax.numpy as jnp
    import numpy as np

    from neurojax.experiments import home_pose as home

    rig = home.load_rig("rig_cpu.toml")
    env = home.make_home_env(rig)
    keys = jax.random.split(jax.random.PRNGKey(5), 2)
    go = jax.jit(lambda e, k: home.rollout(e, home.reset(e, k), 12)[1])
    batch = np.asarray(jax.vmap(go, in_axes=(None, 0))(env, keys))
    alone = [np.asarray(go(env, k)) for k in keys]
    assert batch.shape == (2, 12, 80, 80) and all(np.array_equal(batch[i], alone[i]) for i in range(2))
    assert not np.array_equal(batch[0], batch[1]) and batch.sum() > 0
    typed = np.asarray(go(env, jax.random.key(5)))   # a typed key means what the raw key of the same seed means
    assert np.array_equal(typed, np.asarray(go(env, jax.random.PRNGKey(5))))
    blank = dataclasses.replace(env, board=jax.tree.map(jnp.zeros_like, env.board))
    assert np.asarray(go(blank, keys[0]))[6:].sum() < batch[0][6:].sum() / 10
