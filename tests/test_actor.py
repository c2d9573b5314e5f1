"""Visual-servoing actor: the -z disc descends, the latch holds the descent and silences y meanwhile; x and y can centre the
socket's select-field events instead of the peak."""
import dataclasses

import jax.numpy as jnp
import numpy as np

from neurojax.engine import network as N
from neurojax.paper import load_config
from neurojax.paper.actor import DIRECTIONS, actor, direction_fields

SHAPE = (80, 80)
CENTRE = (50.0, 40.0)


def _cfg(**kw):
    """configs/paper.toml's actor; by default the paper's layout (every direction from the peak, the -z disc)."""
    return dataclasses.replace(load_config().actor, **{"z_centre": CENTRE, "x_source": "selective", "y_source": "selective",
                                                       "z_radius": 4.0, **kw})


def _peak(row: float, col: float, half: int = 1) -> np.ndarray:
    """A square selective peak, (2 half + 1) px wide, centred on field pixel (row, col)."""
    f = np.zeros(SHAPE, bool)
    f[int(row) - half:int(row) + half + 1, int(col) - half:int(col) + half + 1] = True
    return f.reshape(-1)


def _simulate(cfg, inputs: dict) -> np.ndarray:
    """Actor spikes bool[T, 5] for the given per-step inputs (selective, eb2_intention, eb2_cos, and select if used)."""
    part = actor(cfg, SHAPE)
    spec = N.NetworkSpec(part.populations, part.connections,
                         inputs={k: tuple(np.shape(v)[1:]) for k, v in inputs.items()}, probes=("actor.s",))
    net = N.build(spec)
    _, out = N.run(net, net.params, net.state, {k: jnp.asarray(v) for k, v in inputs.items()})
    return np.asarray(out["actor.s"])


def _run(cfg, rows) -> np.ndarray:
    """Actor spikes bool[T, 5] for a peak at (row, centre column) per step, with the EB2 intention on."""
    T = len(rows)
    return _simulate(cfg, {"selective": np.stack([_peak(r, CENTRE[1]) for r in rows]),
                           "eb2_intention": np.ones((T, 1), bool), "eb2_cos": np.zeros((T, 1), bool)})


def test_direction_fields_split_at_the_servo_point():
    w = direction_fields(_cfg(), SHAPE).reshape(len(DIRECTIONS), *SHAPE)
    r, c = int(CENTRE[0]), int(CENTRE[1])
    assert w[0, r, c] > 0 and not w[1:, r, c].any()            # the disc drives -z alone
    assert w[1, r + 10, c] > 0 and w[2, r - 10, c] > 0          # below: -y, above: +y
    assert w[3, r, c + 10] > 0 and w[4, r, c - 10] > 0          # right: +x, left: -x
    assert (w > 0).sum(axis=0).max() <= 2                       # a pixel drives one y and one x neuron at most


def test_latch_holds_descent_and_silences_y_while_the_socket_drifts_down():
    # aligned for 10 steps, then the socket drifts down the image as in a vertical descent
    rows = [CENTRE[0]] * 10 + [CENTRE[0] + 0.5 * k for k in range(1, 41)]
    z, minus_y = DIRECTIONS.index("-z"), DIRECTIONS.index("-y")
    latched = _run(_cfg(), rows)
    assert latched[:10, z].any()
    assert latched[-20:, z].all(), "the latch must hold -z after the peak left the disc"
    assert not latched[:, minus_y].any(), "no y command while latched"
    free = _run(_cfg(latch_to_y=0), rows)
    assert free[-20:, minus_y].any(), "without latch_to_y the drift commands -y (the check above can fail)"
    paper = _run(_cfg(latch_weight=0), rows)
    assert not paper[-20:, z].any(), "without the latch the descent stops once the peak leaves the disc"


def _run_centre(cfg, select_cols, eb2: bool) -> np.ndarray:
    """Actor spikes bool[T, 5] with the peak on the servo point and select spikes in the given columns."""
    T = 30
    sel = np.zeros(SHAPE, bool)
    sel[int(CENTRE[0]) - 3:int(CENTRE[0]) + 4, select_cols] = True
    return _simulate(cfg, {"selective": np.repeat(_peak(*CENTRE)[None], T, 0),
                           "select": np.repeat(sel.reshape(1, -1), T, 0),
                           "eb2_intention": np.full((T, 1), eb2), "eb2_cos": np.zeros((T, 1), bool)})


def test_select_centring_moves_x_towards_the_sockets_events_only_during_eb2():
    cfg = _cfg(x_source="select", z_radius=2.0)
    w = direction_fields(cfg, SHAPE).reshape(len(DIRECTIONS), *SHAPE)
    assert not w[3:].any(), "with x from the select field the peak drives no x neuron"
    assert w[0, int(CENTRE[0]), 5] > 0, "the -z region is a band of rows"
    px, mx = DIRECTIONS.index("+x"), DIRECTIONS.index("-x")
    right = _run_centre(cfg, slice(42, 50), eb2=True)      # the socket's events right of the servo point
    assert right[:, px].sum() > 10 and not right[:, mx].any()
    both = _run_centre(cfg, slice(32, 48), eb2=True)       # centred: both halves fire alike
    assert abs(int(both[:, px].sum()) - int(both[:, mx].sum())) <= 2 and both[:, px].any()
    assert not _run_centre(cfg, slice(42, 80), eb2=False).any(), "the actor stays silent before EB2"


def _ring(row: float, col: float = CENTRE[1]) -> np.ndarray:
    """The outline of a 12 x 12 px socket split evenly by row `row` and column `col`."""
    f = np.zeros(SHAPE, bool)
    r, c = int(row), int(col)
    f[r - 6:r + 6, [c - 6, c + 5]] = True
    f[[r - 6, r + 5], c - 6:c + 6] = True
    return f.reshape(-1)


def _run_centre_y(cfg, ring_row: float, eb2: bool = True, T: int = 60, onset: int = 20, drift: float = 0.0,
                  col: float = CENTRE[1], half: int = 1) -> np.ndarray:
    """Actor spikes bool[T - onset, 5] from the EB2 onset on, the socket's outline at `ring_row` in the select field
    from the start (as at the home pose), moving `drift` rows per step from the onset on, and the peak on its top edge."""
    rows = ring_row + drift * np.maximum(np.arange(T) - onset, 0)
    intention = (np.arange(T) >= onset)[:, None] & eb2
    return _simulate(cfg, {"selective": np.stack([_peak(r - 6, CENTRE[1], half) for r in rows]),
                           "select": np.stack([_ring(r, col) for r in rows]),
                           "eb2_intention": intention, "eb2_cos": np.zeros((T, 1), bool)})[onset:]


def test_select_centring_moves_y_towards_the_sockets_events_and_descends_once_they_balance():
    cfg = _cfg(x_source="select", y_source="select", z_radius=load_config().actor.z_radius)   # configs/paper.toml's actor
    w = direction_fields(cfg, SHAPE).reshape(len(DIRECTIONS), *SHAPE)
    r = int(CENTRE[0])
    assert not w[1:3, r - 8].any() and w[0, r - 8].any() and w[2, r - 12].any(), "the peak gives y outside the band only"
    z, my, py = (DIRECTIONS.index(d) for d in ("-z", "-y", "+y"))
    above = _run_centre_y(cfg, CENTRE[0] - 3)      # the socket 3 rows above the servo point, the peak inside the band
    assert above[:, py].sum() > 30 and not above[:, my].any() and not above[:, z].any()
    below = _run_centre_y(cfg, CENTRE[0] + 3)
    assert below[:, my].sum() > 30 and not below[:, py].any() and not below[:, z].any()
    centred = _run_centre_y(cfg, CENTRE[0])
    first = int(np.argmax(centred[:, z]))
    assert centred[:, z].any() and centred[first:, z].all(), "balanced events let the peak descend, and the latch holds it"
    assert centred[:first, py].sum() == centred[:first, my].sum(), "both y neurons fire alike while centred"
    # the descent's parallax carries the socket down, its peak grown as large as at close range
    drifting = _run_centre_y(cfg, CENTRE[0], drift=0.25, T=100, half=3)
    assert drifting[first:, z].all() and not drifting[first:, my].any(), "once latched, no y command and no stop, whatever the drift and the peak"
    assert not _run_centre_y(cfg, CENTRE[0] - 3, eb2=False, onset=0).any(), "the actor stays silent before EB2"
