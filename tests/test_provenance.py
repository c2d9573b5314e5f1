"""Provenance (neurojax/experiments/provenance.py): the keys, git state, hashes, and resume refusals."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
from pathlib import Path

import pytest

from neurojax.experiments import provenance as prov
from neurojax.sweeps import store as sweep

ROOT = Path(__file__).resolve().parents[1]
KEYS = {"git_commit", "dirty", "source_sha256", "neurojax_version", "config_sha256", "classifier_weights_sha256", "overrides",
        "versions", "device", "command"}


def _collect(**kw) -> dict:
    return prov.collect({"paper.toml": None, "scene.toml": None}, "", ["actor.latch_to_y=-128"], argv=["neurojax", "x"], **kw)


def test_keys_hashes_and_versions():
    p = _collect()
    assert set(p) == KEYS
    cfg = ROOT / "configs" / "paper.toml"
    assert p["config_sha256"] == {"configs/paper.toml": hashlib.sha256(cfg.read_bytes()).hexdigest(),
                                  "configs/scene.toml": prov.sha256_file(ROOT / "configs" / "scene.toml")}
    weights = ROOT / "neurojax" / "data" / "classifier.npz"
    assert p["classifier_weights_sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert p["overrides"] == ["actor.latch_to_y=-128"] and p["command"] == ["neurojax", "x"]
    assert set(p["versions"]) == {"python", "jax", "jaxlib", "mujoco", "mujoco_mjx", "numpy", "flax"}
    assert p["versions"]["jax"] and p["device"]["platform"] and p["device"]["device_kind"]
    assert p["device"]["xla_flags"] == os.environ.get("XLA_FLAGS", "")
    json.dumps(p)


def test_git_state_of_this_checkout_and_outside_one(tmp_path):
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode:
        pytest.skip("not a git checkout")
    commit, dirty = prov.git_state(ROOT)
    assert commit == head.stdout.strip() and isinstance(dirty, bool)
    assert prov.git_state(tmp_path) == ("unknown", "unknown")
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "site").mkdir()
    assert prov.git_state(tmp_path / "site") == ("unknown", "unknown"), "a folder inside another repository"


def test_source_hash_names_the_code_without_git(tmp_path):
    """Two copies of the same sources hash alike, outside any checkout; one changed byte or a renamed
    file changes the hash; files outside the two packages do not count."""
    for name in ("a", "b"):
        for pkg, text in (("neurojax", "x = 1\n"), ("robot", "y = 2\n")):
            (tmp_path / name / pkg / "sub").mkdir(parents=True)
            (tmp_path / name / pkg / "sub" / "m.py").write_text(text)
    a, b = tmp_path / "a", tmp_path / "b"
    assert prov.source_sha256(a) == prov.source_sha256(b) and len(prov.source_sha256(a)) == 64
    (b / "README.md").write_text("not code")
    assert prov.source_sha256(a) == prov.source_sha256(b)
    (b / "robot" / "sub" / "m.py").write_text("y = 3\n")
    assert prov.source_sha256(a) != prov.source_sha256(b)
    (b / "robot" / "sub" / "m.py").write_text("y = 2\n")
    (b / "robot" / "sub" / "m.py").rename(b / "robot" / "sub" / "n.py")
    assert prov.source_sha256(a) != prov.source_sha256(b)
    assert _collect()["source_sha256"] == prov.source_sha256(ROOT)


def test_missing_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        prov.collect({"paper.toml": None}, tmp_path / "nope.npz", [])


def test_check_resume_names_the_field_and_both_values():
    old = _collect()
    prov.check_resume(old, dict(old), "runs/x")
    new = {**old, "git_commit": "f" * 40}
    with pytest.raises(prov.ProvenanceError) as err:
        prov.check_resume(old, new, "runs/x")
    msg = str(err.value)
    assert "git_commit" in msg and repr(old["git_commit"]) in msg and "f" * 40 in msg
    assert "--allow-provenance-change" in msg
    prov.check_resume(old, new, "runs/x", allow=True)
    changed = {**old, "config_sha256": {"configs/paper.toml": "0" * 64}}
    with pytest.raises(prov.ProvenanceError, match="config_sha256"):
        prov.check_resume(old, changed, "runs/x")
    with pytest.raises(prov.ProvenanceError, match="classifier_weights_sha256"):
        prov.check_resume(old, {**old, "classifier_weights_sha256": "1" * 64}, "runs/x")
    with pytest.raises(prov.ProvenanceError, match="not recorded"):
        prov.check_resume(None, old, "runs/x")
    prov.check_resume(old, {**old, "command": ["other"], "device": {}}, "runs/x")  # not part of the check


def _run(chunk):
    return [{"value": it["trial"] * 2} for it in chunk]


def test_sweep_meta_holds_provenance_and_resume_refuses_a_change(tmp_path):
    items = [{"trial": k} for k in range(4)]
    p = _collect()
    calls = []

    def dies(chunk):
        calls.append(chunk)
        if len(calls) == 2:
            raise RuntimeError("crash")
        return _run(chunk)

    with pytest.raises(RuntimeError):
        sweep.run_sweep(dies, items, tmp_path, 2, False, ("trial",), progress=False, provenance=p)
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["provenance"] == p
    other = {**p, "git_commit": "0" * 40}
    with pytest.raises(prov.ProvenanceError, match="git_commit"):
        sweep.run_sweep(_run, items, tmp_path, 2, True, ("trial",), progress=False, provenance=other)
    assert sweep.read_records_count(tmp_path / "records.csv") == 2, "a refused resume writes nothing"
    recs = sweep.run_sweep(_run, items, tmp_path, 2, True, ("trial",), progress=False, provenance=other,
                           allow_provenance_change=True)
    assert [r["value"] for r in recs] == [0, 2, 4, 6]
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["provenance"] == p and meta["resumed"] == [other]


def test_trials_cli_refuses_a_changed_provenance_before_building(tmp_path, capsys):
    from neurojax import cli
    out = tmp_path / "tr"
    out.mkdir()
    (out / "meta.json").write_text(json.dumps({"provenance": {**_collect(), "git_commit": "a" * 40}}))
    assert cli.main(["trials", "--n", "1", "--rig", "cpu", "--backend", "native", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "git_commit" in err and "a" * 40 in err and "--allow-provenance-change" in err


def test_write_adds_the_key(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({"n": 1}))
    prov.write(path, {"git_commit": "x"})
    assert json.loads(path.read_text()) == {"n": 1, "provenance": {"git_commit": "x"}}
    assert "commit x" in prov.describe({"git_commit": "x", "dirty": False})
    assert prov.describe(None).startswith("provenance: not recorded")


def test_a_config_that_extends_another_hashes_both(tmp_path):
    child = tmp_path / "child.toml"
    child.write_text('extends = "paper.toml"\n[run]\nsteps = 7\n')
    p = prov.collect({"paper.toml": child}, "", [])
    assert list(p["config_sha256"]) == [str(child), "configs/paper.toml"]


def test_command_is_recorded_as_typed():
    assert prov.command(["/venv/bin/neurojax", "run", "--seed", "3"]) == ["neurojax", "run", "--seed", "3"]
    assert prov.command(["/src/neurojax/__main__.py", "trials"]) == ["neurojax", "trials"]
    assert prov.command(["bench.py", "--n", "2"]) == ["bench.py", "--n", "2"]


def test_reproduce_records_the_provenance_of_its_start(tmp_path, monkeypatch):
    """The provenance names the code as the runs start: a checkout changed during a long run does not
    relabel it."""
    from neurojax.cli import main
    from neurojax.experiments import reproduce as rp

    calls = []
    monkeypatch.setattr(prov, "home_run", lambda *a, **k: calls.append("provenance") or {"git_commit": "x"})

    def run(*a, **k):
        calls.append("run")
        raise RuntimeError("stop here")

    monkeypatch.setattr(rp, "run", run)
    with pytest.raises(RuntimeError, match="stop here"):
        main(["reproduce", "--seeds", "1", "--steps", "2", "--out", str(tmp_path / "r")])
    assert calls == ["provenance", "run"]
