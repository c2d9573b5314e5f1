"""In-loop classifier data (neurojax/experiments/classifier/harvest.py, `neurojax harvest`, `train-classifier
--harvest`): labels, parts, windows, the seed split, training from harvested views."""
from __future__ import annotations

import numpy as np
import pytest

from neurojax.experiments import closed_loop as trial
from neurojax.experiments import trials as cmd
from neurojax.experiments.classifier import harvest
from neurojax.paper.timeline import peak_sockets, socket_counts
from neurojax.sweeps import store as sweep

SEEDS, TARGETS = [10, 11], ["displayport", "usb"]


@pytest.fixture(scope="module")
def env():
    return cmd.build_env(cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=4.0))[0]   # 200 steps


@pytest.fixture(scope="module")
def folder(env, tmp_path_factory):
    out = tmp_path_factory.mktemp("harvest")
    items = cmd.make_items(2, "usb", SEEDS[0], env.pipe.classes)
    items = [{**it, "target": t} for it, t in zip(items, TARGETS)]
    sweep.run_sweep(harvest.chunk_runner(env, out), items, out, chunk_size=2, resume=False, key_fields=("trial",),
                    progress=False)
    return out


def test_projected_labels_equal_the_home_quadrants_where_both_see_a_peak(env):
    """The label comes from the socket centres projected at each step's camera pose; near home it
    must name the same socket as the home-pose quadrant map of the peak (`timeline.peak_sockets`)."""
    log = trial.run_native(env, SEEDS, TARGETS)
    for i in range(len(SEEDS)):
        n = int(log.active[i].sum())
        sel = trial.unpack(env, log.packed[i, :n])["selective"]
        label = harvest.peak_labels(env, sel, log.tip[i, :n], env.pipe.cfg.run.peak_min)
        home = np.asarray(peak_sockets(socket_counts(sel, env.labels, 4), env.pipe.cfg.run.peak_min))
        both = (label >= 0) & (home >= 0)
        assert both.sum() > 40
        assert (label[both] == home[both]).all()
        assert (label[sel.reshape(n, -1).sum(1) < env.pipe.cfg.run.peak_min] == -1).all(), "no peak, no label"


def test_parts_hold_labelled_views_and_windows_respect_trials(folder):
    v = harvest.load([folder])
    recs = sweep.read_records(folder / "records.csv")
    assert len(v.label) == sum(r["views"] for r in recs) > 100
    assert set(np.unique(v.seed)) == set(SEEDS)
    assert v.gated.reshape(len(v.label), -1).any(axis=1).mean() > 0.5, "the gate is open on most labelled steps"
    assert (v.label >= 0).all()
    x, y, s = harvest.windows(v, 8)
    assert len(x) > 5 and x.shape[1:] == (8, 40, 40)
    for k in range(len(x)):   # each window is 8 consecutive steps of one trial with one label
        idx = np.flatnonzero((v.seed == s[k]) & (v.gated.reshape(len(v.label), -1) == x[k, 0].reshape(-1)).all(1))
        a = idx[0]
        assert (np.diff(v.step[a:a + 8]) == 1).all() and (v.label[a:a + 8] == y[k]).all()
    val = harvest.split_by_seed(s, 0.5)
    assert set(s[val]).isdisjoint(s[~val]) and val.any() and (~val).any()
    with pytest.raises(ValueError, match="not a harvest folder"):
        harvest.load([folder / "parts"])


def test_harvest_refuses_evaluation_seeds(capsys):
    from neurojax import cli
    assert cli.main(["harvest", "--n", "2", "--seed", "1000000", "--out", "unused"]) == 2
    assert "evaluation seed" in capsys.readouterr().err


def test_train_classifier_on_harvested_views_keeps_the_best_epoch(folder, tmp_path, capsys):
    from neurojax import cli
    from neurojax.paper.classifier import deploy
    out = tmp_path / "w.npz"
    assert cli.main(["train-classifier", "--harvest", str(folder), "--val-fraction", "0.5", "--epochs", "2",
                     "--set", "data.bins=8", "train.batch=4", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "validation accuracy" in text and "kept epoch" in text
    meta = deploy.load_weights(out).meta
    assert meta["harvest"] == [str(folder)] and 1 <= meta["best"]["epoch"] <= 2
    assert 0.0 <= meta["best"]["val_acc"] <= 1.0 and len(meta["history"]) == meta["best"]["epoch"]


def test_eval_classifier_scores_harvested_windows(folder, tmp_path):
    import json
    from neurojax import cli
    from neurojax.paper.classifier import deploy
    assert cli.main(["eval-classifier", "--harvest", str(folder), "--set", "data.bins=8", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    x, y, _ = harvest.windows(harvest.load([folder]), 8)
    pred, _ = deploy.classify_batch(x)
    assert s["n_test"] == len(x) and s["held_out"] == {"harvest": [str(folder)]}
    assert s["accuracy_fixed"] == pytest.approx(float(np.mean(pred == y)))


def test_home_harvest_parts_load_and_each_folder_keeps_its_own_validation_split(folder, tmp_path):
    from neurojax import cli
    home = tmp_path / "home"
    assert cli.main(["harvest", "--home", "--n", "2", "--seed", "600000", "--steps", "60", "--target", "usb",
                     "--chunk", "2", "--out", str(home)]) == 0
    v = harvest.load([home])
    assert len(v.label) > 40 and set(np.unique(v.seed)) == {600000, 600001}
    assert (v.target == 0).all() and (v.label >= 0).all() and (np.diff(v.step)[np.diff(v.trial) == 0] > 0).all()
    x, y, s, val = harvest.folder_windows([folder, home], 8, 0.5)
    assert {10, 11} & set(s[val]) and {600000, 600001} & set(s[val]), "the split holds out trials of both folders"
    assert set(s[val]).isdisjoint(s[~val])
    assert cli.main(["harvest", "--home", "--n", "1", "--seed", "1000000", "--out", str(tmp_path / "x")]) == 2
