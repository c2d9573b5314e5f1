"""Every Lava golden trace reproduced: fixed point bit for bit, float to 1e-9."""
import json
from pathlib import Path

import numpy as np
import pytest

from neurojax.engine import kernels, lava_traces
from neurojax.engine.connections import Convolution, Dense, Sparse

GOLDEN = sorted((Path(__file__).parent / "golden").glob("*.npz"))
EXTRA = sorted((Path(__file__).parent / "golden_extra").glob("*.npz"))
LIF = [p for p in GOLDEN if p.name.startswith("lif")]
DNF = [p for p in GOLDEN if p.name.startswith("dnf")]


def test_golden_set_covers_every_neuron_model_and_both_numerics():
    metas = [json.loads(str(np.load(p)["meta"])) for p in GOLDEN + EXTRA]
    tags = {m["tag"] for m in metas}
    assert tags == {"fixed_pt", "floating_pt"}
    assert {"lif", "lifreset", "lifrefr", "dnf"} <= {p.name.split("_")[0].rstrip("0123456789") for p in GOLDEN + EXTRA}


def test_extra_traces_reach_the_limits():
    f = np.load(Path(__file__).parent / "golden_extra" / "lif_wrap_saturate_fixed.npz")
    assert (f["u"] < 0).any()  # u wrapped past 2^23
    g = np.load(Path(__file__).parent / "golden_extra" / "lif_vsat_fixed.npz")
    assert (g["v"] == -(1 << 23) + 1).any()  # v saturated


@pytest.mark.parametrize("path", GOLDEN + EXTRA, ids=lambda p: p.stem)
def test_trace_reproduced(path):
    check = lava_traces.verify(path)
    assert check.ok, check.message


@pytest.mark.parametrize("path", [p for p in LIF if "fixed" in p.name], ids=lambda p: p.stem)
def test_effective_weights_match_lava(path):
    meta, arrays = lava_traces.load(path)
    kind = Dense if meta["conn"] == "dense" else Sparse
    conn = kind(weights=arrays["weights"], num_weight_bits=meta["num_weight_bits"])
    n, n_in = arrays["weights"].shape
    conn = conn.bind("c", (n_in,), (n,), "fixed")
    assert conn.mode() == meta["sign_mode"].lower()
    np.testing.assert_array_equal(conn.dense_matrix(), arrays["weights_effective"])


@pytest.mark.parametrize("path", DNF, ids=lambda p: p.stem)
def test_kernel_matches_lava_dnf(path):
    meta, arrays = lava_traces.load(path)
    spec, _ = lava_traces.network_for(meta, arrays)
    conv = [c.conn for c in spec.connections if isinstance(c.conn, Convolution)][0]
    np.testing.assert_allclose(conv.kernel, arrays["kernel"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.trunc(conv.kernel), arrays["kernel_int"])
    bound = conv.bind("c", (meta["size"],) * 2, (meta["size"],) * 2, "fixed")
    assert bound.mode() == meta["sign_mode"].lower()


def test_multipeak_loses_inhibition_in_fixed_point():
    """lava-semantics: the memory kernel becomes 13 taps of weight 2 (mixed mode floors to even)."""
    k, pad = kernels.multipeak_kernel(13, [10, 10], -10, [12, 12])
    conv = Convolution(kernel=k, padding_value=pad).bind("c", (80, 80), (80, 80), "fixed")
    eff, _ = conv.effective_kernel()
    assert conv.mode() == "mixed"
    assert sorted(np.unique(eff)) == [0, 2] and (eff == 2).sum() == 13


def test_selective_kernel_taps():
    k, _ = kernels.selective_kernel(6, [12, 12], 0)
    conv = Convolution(kernel=k).bind("c", (80, 80), (80, 80), "fixed")
    eff, _ = conv.effective_kernel()
    assert k.shape == (25, 25) and len(conv.taps()) == 121 and eff.sum() == 274


def test_meta_is_json(golden_dir):
    for p in golden_dir.glob("*.npz"):
        meta = json.loads(str(np.load(p)["meta"]))
        assert meta["tag"] in ("fixed_pt", "floating_pt")
