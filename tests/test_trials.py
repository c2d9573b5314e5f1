"""Closed-loop trials (neurojax/experiments/closed_loop.py, neurojax trials): plumbing, contact, resume, NaN
trials, batch invariance, the success rules. The search -> servo -> contact behaviour is tests/test_closed_loop.py."""
from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np
import pytest

from neurojax.sweeps import store as sweep
from neurojax.experiments import trials as cmd
from neurojax.experiments import closed_loop as trial

def _args(time_limit: float, sets: list[str]) -> cmd.TrialsConfig:
    return cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=time_limit,
                            overrides=cmd.Overrides.route(sets))


@pytest.fixture(scope="module")
def env():
    return cmd.build_env(_args(0.2, []))[0]   # 10 control steps


def test_actor_spikes_drive_the_arm_to_contact():
    """Plumbing: with every actor neuron forced on (EB2 intention always on, vth 1) the +-x, +-y
    commands cancel and -z remains, so inside the env the arm descends until the FT contact ends it."""
    sets = ["nsm.precondition_to_eb2=0", "nsm.eb2_intention.u0=0", "actor.from_eb2=100", "actor.neuron.vth=1",
            "actor.latch_weight=0", "controller.speed_z=0.05",  # no latch: it would silence +-y (tests/test_actor.py)
            'actor.y_source="selective"']  # no balance neurons: they would veto -z on an unbalanced socket
    lp, _ = cmd.build_env(_args(3.0, sets))
    log = trial.run_native(lp, [0, 1], ["usb", "hdmi"])
    for i, target in enumerate(["usb", "hdmi"]):
        n = int(log.active[i].sum())
        actor = trial.unpack(lp, log.packed[i, :n])["actor"]
        assert actor[5:].all(), "every actor neuron should spike every step once EB2 is on"
        rec = trial.record(lp, log, i, target)
        assert rec["contact"] and not rec["bad"]
        assert n < lp.steps, "the trial must end at contact, not at the time limit"
        tip = log.tip[i, :n]
        assert tip[-1, 2] < tip[0, 2] - 0.05, "the plug tip must have descended ~6 cm"
        assert np.abs(tip[-1, :2] - tip[0, :2]).max() < 5e-3, "x/y commands cancel: little lateral drift"
        assert rec["time_to_contact_s"] == pytest.approx(n * lp.arm.spec.control_dt)
        assert rec["success"] == (rec["contact_socket"] == target)
        assert np.isfinite(rec["offset_mm"])


def test_nan_trial_is_recorded_as_failure(env, tmp_path):
    """A trial whose arm state turns NaN is frozen and recorded (bad, not success); the sweep goes on."""
    def poison(i, t, state):
        if i == 1 and t == 3:
            return dataclasses.replace(state, qpos=state.qpos * np.nan)
        return state

    items = cmd.make_items(2, "usb", 0, env.pipe.classes)
    recs = sweep.run_sweep(cmd.chunk_runner(env, perturb=poison), items, tmp_path, chunk_size=2, resume=False,
                           key_fields=("trial",), progress=False)
    assert [r["bad"] for r in recs] == [False, True]
    assert recs[1]["success"] is False and recs[1]["steps"] == 4
    assert recs[0]["steps"] == env.steps
    summary = cmd.summarize(recs)
    assert summary["n_trials"] == 2 and summary["servo_success_rate"]["value"] == 0.0


def test_resume_after_interruption(env, tmp_path):
    """Kill after the first chunk, resume: every trial recorded once, same records as one run."""
    items = cmd.make_items(4, "random", 3, env.pipe.classes)
    full = sweep.run_sweep(cmd.chunk_runner(env), items, tmp_path / "full", chunk_size=2, resume=False,
                           key_fields=("trial",), progress=False)
    run_chunk, calls = cmd.chunk_runner(env), []

    def dies_on_second(chunk):
        calls.append(len(chunk))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return run_chunk(chunk)

    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(dies_on_second, items, out, chunk_size=2, resume=False, key_fields=("trial",), progress=False)
    assert sweep.read_records_count(out / "records.csv") == 2
    resumed = sweep.run_sweep(run_chunk, items, out, chunk_size=2, resume=True, key_fields=("trial",),
                              progress=False)
    assert [r["trial"] for r in resumed] == [0, 1, 2, 3]
    cells = lambda recs: [{k: sweep.encode_cell(v) for k, v in r.items()} for r in recs]  # noqa: E731 (NaN != NaN)
    assert cells(resumed) == cells(full)


def test_items_and_overrides():
    items = cmd.make_items(5, "random", 0, ("usb", "ethernet", "hdmi", "displayport"))
    assert [it["seed"] for it in items] == [0, 1, 2, 3, 4]
    with pytest.raises(ValueError):
        cmd.make_items(2, "vga", 0, ("usb",))
    assert cmd.Overrides.route(["camera.width=160", "controller.speed_z=0.1", "actor.z_radius=3"]) == (
        cmd.Overrides(("actor.z_radius=3",), ("controller.speed_z=0.1",), ("camera.width=160",)))


def _contact_log(env, xy_m, socket: int, step: int = 3) -> trial.StepLog:
    """A one-trial StepLog with no spikes that touches the board at `xy_m` (world, m) at `step`."""
    T, nbytes = env.steps, (sum(env.sizes) + 7) // 8
    tip = np.full((1, T, 3), np.nan)
    tip[0, step] = (xy_m[0], xy_m[1], 0.0)
    contact, sock, active = np.zeros((1, T), bool), np.full((1, T), -1, np.int32), np.zeros((1, T), bool)
    contact[0, step], sock[0, step], active[0, :step + 1] = True, socket, True
    return trial.StepLog(np.zeros((1, T, nbytes), np.uint8), tip, contact, sock, np.zeros((1, T), bool), active)


def test_three_success_rules_at_known_contact_points(env):
    """Contacts at known offsets from the usb socket pass the perimeter, outline and 4 mm rules or not."""
    from robot import controller, socketboard
    rects = np.asarray(env.arm.socket_rects, np.float64)
    usb = socketboard.SOCKETS.index("usb")
    centre = rects[usb, :2]
    outline_half = np.ptp(socketboard.socket_outlines(env.rig.scene)[usb], axis=0) / 2
    radius = env.arm.spec.ctrl.success_radius
    assert radius == pytest.approx(0.004), "configs/robot.toml: controller.success_radius"
    assert outline_half[0] > radius + 1e-3, "the test needs a usb outline wider than the radius"
    cases = [((0.002, 0.002), (True, True, True)),                        # near the centre: every rule
             ((outline_half[0] - 5e-4, 0.0), (True, True, False)),        # in the outline, beyond 4 mm
             ((outline_half[0] + 1e-3, 0.0), (True, False, False)),       # footprint on the rim only
             ((0.0, -0.03), (False, False, False))]                       # off the board's sockets
    for (dx, dy), want in cases:
        xy = centre + (dx, dy)
        sock = int(controller.socket_under(rects, xy, np.array(env.arm.spec.plug_half_xy), env.arm.spec.rim))
        rec = trial.record(env, _contact_log(env, xy, sock), 0, "usb")
        got = (rec["success"], rec["success_outline"], rec["success_4mm"])
        assert got == want, f"contact at {dx * 1e3:+.1f}, {dy * 1e3:+.1f} mm from the usb centre"
        assert rec["offset_mm"] == pytest.approx(np.hypot(dx, dy) * 1e3)


def test_summary_has_every_rule_overall_and_per_target(tmp_path, env):
    """Synthetic records: the three rules' rates and intervals, offset of the paper-rule successes, by target."""
    rows = [(True, True, True, 2.0), (True, True, False, 6.0), (True, False, False, 10.0), (False, False, False, 30.0)]
    recs = [{"trial": k, "seed": k, "target": ("usb", "hdmi")[k % 2], "success": s, "success_outline": o,
             "success_4mm": m, "contact": True, "contact_socket": "", "contact_x_mm": 0.0, "contact_y_mm": 0.0,
             "offset_mm": off, "time_to_contact_s": 10.0, "n_classifications": 2, "n_correct": 2 - k % 2, "bad": False,
             "energy_mj": float("nan")} for k, (s, o, m, off) in enumerate(rows)]
    s = cmd.summarize(recs)
    assert s["classification_accuracy"]["value"] == 0.75 and s["classification_accuracy"]["n"] == 8
    assert s["by_target"]["usb"]["classification_accuracy"]["value"] == 1.0   # usb answers 2 of 2, hdmi 1 of 2
    assert s["by_target"]["hdmi"]["classification_accuracy"] == {"value": 0.5, "ci95": [pytest.approx(0.15, abs=0.01),
                                                                                   pytest.approx(0.85, abs=0.01)], "n": 4}
    assert [s[k]["value"] for k in cmd.SUCCESS_RULES] == [0.75, 0.5, 0.25]
    assert all(s[k]["n"] == 4 and len(s[k]["ci95"]) == 2 for k in cmd.SUCCESS_RULES)
    assert s["offset_success_mm"]["value"] == pytest.approx(6.0) and s["offset_success_mm"]["n"] == 3
    assert s["mean_offset_mm"]["value"] == pytest.approx(12.0)
    assert s["by_target"]["usb"]["servo_success_rate"]["value"] == 1.0
    assert s["by_target"]["hdmi"]["servo_success_rate_4mm"]["value"] == 0.0
    assert s["by_target"]["hdmi"]["servo_success_rate_outline"]["value"] == 0.5
    text = cmd.format_table(s)
    assert "servo_success_rate_outline" in text and "offset_success_mm" in text
    paths = cmd.plots(recs, env, tmp_path)
    assert all(p.is_file() and p.read_bytes()[:4] == b"\x89PNG" for p in paths)
    circles = cmd.success_circles(env.arm)
    assert np.allclose(circles[:, :2], np.asarray(env.arm.socket_rects)[:, :2] * 1e3) and np.all(circles[:, 2] == 4.0)


def test_a_trial_does_not_depend_on_the_batch_it_runs_in(env):
    """Seed 0 alone and second in a batch of three: the same DVS state bit for bit from the first bin on,
    and the same step log. (Arrays baked into the compiled step as constants were simplified differently
    per batch size: 1-ulp differences in the rendered frame flipped DVS events ~150 steps later.)"""
    import jax
    import jax.numpy as jnp
    from robot import arm as rarm
    ks = [trial.trial_keys(s) for s in (1, 0, 2)]
    obs = []
    for k in ks:
        forces = np.asarray(trial.vibrations(env, k[3][None], jnp.int32(0)), float)[0]
        obs.append(rarm.step_native(env.arm, rarm.reset(env.arm, k[0]), np.zeros(5, np.int32), forces)[1])
    args = [jnp.stack(x) for x in ([k[1] for k in ks], [k[4] for k in ks], [o.cam_pos for o in obs],
                                   [o.cam_mat for o in obs])]
    init = partial(trial.init_sensors, env)
    three, one = init(*args), init(*[a[1:2] for a in args])
    for a, b in zip(jax.tree.leaves(three), jax.tree.leaves(one)):
        assert np.array_equal(np.asarray(a)[1], np.asarray(b)[0])
    log3 = trial.run_native(env, [1, 0, 2], ["hdmi", "usb", "ethernet"])
    log1 = trial.run_native(env, [0], ["usb"])
    for a, b in zip(log3, log1):
        assert np.array_equal(a[1], b[0], equal_nan=a.dtype.kind == "f")


def test_cli_writes_provenance_and_the_three_rules(tmp_path, capsys):
    """`neurojax trials`: meta.json and summary.json hold the provenance; a resume appends its own."""
    import json
    from neurojax import cli
    out = tmp_path / "tr"
    argv = ["trials", "--n", "2", "--chunk", "2", "--time-limit", "0.04", "--rig", "cpu", "--backend", "native",
            "--no-energy", "--out", str(out)]
    assert cli.main(argv) == 0
    summary, meta = (json.loads((out / name).read_text()) for name in ("summary.json", "meta.json"))
    assert summary["provenance"] == meta["provenance"]
    assert set(meta["provenance"]["config_sha256"]) == {"configs/paper.toml", "configs/robot.toml", "configs/scene.toml"}
    assert {"servo_success_rate_outline", "servo_success_rate_4mm", "offset_success_mm", "by_target"} <= set(summary)
    assert summary["seed_set"] == "development" and summary["success_radius_mm"] == pytest.approx(4.0)
    assert {"success_outline", "success_4mm"} <= set(sweep.read_records(out)[0])
    assert cli.main(argv + ["--resume"]) == 0
    assert len(json.loads((out / "meta.json").read_text())["resumed"]) == 1
    assert "servo_success_rate_4mm" in capsys.readouterr().out


def test_insertion_phase_adds_its_fields_and_keeps_the_servo_record():
    """--insertion: the forced descent lands on flat board between the sockets, so the search runs its
    whole time without inserting, under the force limit; the servo fields are those of the holed model's run."""
    sets = ["nsm.precondition_to_eb2=0", "nsm.eb2_intention.u0=0", "actor.from_eb2=100", "actor.neuron.vth=1",
            "controller.speed_z=0.05"]
    lp, _ = cmd.build_env(dataclasses.replace(_args(3.0, sets), insertion_s=2.0))
    assert lp.arm.spec.insertion.enabled and "top_0" in lp.arm.xml
    log, ins = trial.run_native_insertion(lp, [0, 1], ["ethernet", "usb"], 2.0)
    plain = trial.run_native(lp, [0, 1], ["ethernet", "usb"])
    np.testing.assert_array_equal(log.tip, plain.tip)
    records = []
    for i, target in enumerate(["ethernet", "usb"]):
        rec = {**trial.record(lp, log, i, target), **trial.insertion_record(ins, i), "target": target}
        assert rec["contact"] and rec["inserted"] is False and np.isnan(rec["insertion_time_s"])
        assert 0 < rec["peak_force_n"] <= lp.arm.spec.insertion.max_force < rec["impact_force_n"]  # 10x fast descent
        records.append(rec)
    s = cmd.summarize(records)
    assert s["insertion_success_rate"]["value"] == 0.0 and s["insertion_success_rate"]["n"] == 2
    assert "insertion_success_rate_servo" in s and "insertion_success_rate" in cmd.format_table(s)
    on_mjx = cmd.build_env(dataclasses.replace(_args(0.2, []), backend="mjx", insertion_s=1.0))[0]
    assert on_mjx.search_steps == 50 and on_mjx.arm.spec.insertion.enabled   # the search inside the MJX step


def test_without_insertion_records_have_no_insertion_fields(env):
    log = trial.run_native(env, [0], ["usb"])
    assert not {"inserted", "insertion_time_s", "peak_force_n", "impact_force_n"} & set(trial.record(env, log, 0, "usb"))
    assert "insertion_success_rate" not in cmd.summarize([trial.record(env, log, 0, "usb") | {"target": "usb"}])


def test_jobs_run_chunks_in_processes_with_the_serial_records(tmp_path):
    """`--jobs 2`: two spawned processes run the two chunks; records.csv equals the `--jobs 1` run's byte for byte."""
    from neurojax import cli
    argv = ["trials", "--n", "2", "--chunk", "1", "--time-limit", "0.1", "--rig", "cpu", "--backend", "native",
            "--no-energy", "--seed", "5"]
    assert cli.main(argv + ["--out", str(tmp_path / "one")]) == 0
    assert cli.main(argv + ["--jobs", "2", "--out", str(tmp_path / "two")]) == 0
    assert (tmp_path / "two" / "records.csv").read_bytes() == (tmp_path / "one" / "records.csv").read_bytes()


@pytest.mark.parametrize("extra, message", [(["--jobs", "0"], "--jobs must be at least 1"),
                                            (["--jobs", "2", "--backend", "mjx"], "native-backend chunks")])
def test_bad_jobs_are_refused_before_anything_is_built(tmp_path, capsys, extra, message):
    from neurojax import cli
    assert cli.main(["trials", "--n", "2", "--out", str(tmp_path / "x"), *extra]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "x").exists()
