"""`neurojax verify-lava` as a user runs it: any valid trace file passes, a tampered one fails."""
import json
import shutil

import numpy as np

from neurojax.cli import main


def test_verify_lava_golden_folder(golden_dir, capsys):
    assert main(["verify-lava", str(golden_dir)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1] == "10 passed, 0 failed" and len(out) == 11


def test_verify_lava_detects_a_wrong_trace(golden_dir, tmp_path, capsys):
    f = np.load(golden_dir / "lif_dense_fixed.npz")
    arrays = {k: f[k] for k in f.files}
    arrays["v"] = arrays["v"].copy()
    arrays["v"][7, 3] += 1
    np.savez(tmp_path / "bad.npz", **arrays)
    shutil.copy(golden_dir / "lifreset_fixed.npz", tmp_path / "good.npz")
    assert main(["verify-lava", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "v differs at step 8 neuron 3" in out and out.strip().endswith("1 passed, 1 failed")


def test_verify_lava_reads_parameters_from_metadata(golden_dir, tmp_path, capsys):
    """Changing a parameter in the metadata (not the trace) must make the check fail."""
    f = np.load(golden_dir / "lif_dense_fixed.npz")
    arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    meta["du"] = 408
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "changed.npz", **arrays)
    assert main(["verify-lava", str(tmp_path / "changed.npz")]) == 1


def test_verify_lava_bad_file(tmp_path, capsys):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert main(["verify-lava", str(tmp_path / "junk.npz")]) == 1
    assert f"{tmp_path / 'junk.npz'} is not a Lava trace file" in capsys.readouterr().out
    assert main(["verify-lava", str(tmp_path / "missing.npz")]) == 2


def test_verify_lava_never_suggests_unpickling(tmp_path, capsys):
    """Issue 17, 8: numpy's hint to load with allow_pickle must never reach a user."""
    np.save(tmp_path / "array.npy", np.arange(3))
    np.savez(tmp_path / "objects.npz", meta=np.array([{"cmd": "lif"}], dtype=object), u=np.zeros(3))
    for name in ("array.npy", "objects.npz"):
        assert main(["verify-lava", str(tmp_path / name)]) == 1
        out, err = capsys.readouterr()
        assert f"{tmp_path / name} is not a Lava trace file" in out and "pickle" not in (out + err).lower()
