"""Activity, dynamic energy, static energy and step latency of a partitioned Network on Loihi.

Activity per step t and core j, from spikes (pop or input -> [T, *shape], bool or expected rates):
  synops[t, j]   = sum over incoming connections of spikes_src[t] @ fanout(conn, core j)
  updates[t, j]  = neurons on core j (every neuron is updated every step); active = those that spiked
  messages[t, k] = spikes of core k's neurons x destination cores each reaches; hops = mesh hops of those
Counts are attributed to the step of the presynaptic spike (Lava delivers them one step later).
Host-injected inputs cost synops on their destination cores and host I/O time, no on-chip messages.

Dynamic energy = energy_factor x sum(ops x per-op energy); static energy = chips x static power x
step time. Step time = time_factor x the slowest core's serial work + barrier over the used tiles +
host I/O (input values per step x io_s_per_value). The three factors come from `calibrate`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from neurojax.loihi.hardware import Hardware
from neurojax.loihi.partition import Partition, hops
from neurojax.loihi.resources import fanout


class Activity(NamedTuple):
    synops: np.ndarray     # float[T, n_cores]
    updates: np.ndarray    # float[T, n_cores]
    active: np.ndarray     # float[T, n_cores], neurons that spiked
    messages: np.ndarray   # float[T, n_cores], spike messages sent
    hops: np.ndarray       # float[T, n_cores], mesh hops travelled by those messages
    input_values: int      # values the host injects per step


class Calibration(NamedTuple):
    energy_factor: float     # Loihi 2 measured / Loihi 1 per-op model, PilotNet LIF
    time_factor: float       # measured step / modelled serial work, PilotNet LIF
    io_s_per_value: float    # host input time per injected value, PilotNet SDNN


class StepCost(NamedTuple):
    dynamic_j: np.ndarray    # float[T]
    static_j: np.ndarray     # float[T]
    compute_s: np.ndarray    # float[T], slowest core x time_factor + barrier
    io_s: float              # host I/O per step
    step_s: np.ndarray       # float[T]


def _flat(x, T: int, n: int) -> np.ndarray:
    a = np.asarray(x, np.float64)
    return np.broadcast_to(a.reshape(a.shape[0], n) if a.ndim > 1 else a.reshape(1, n), (T, n))


def source_spikes(net, spikes: dict | None, hw: Hardware) -> tuple[dict[str, np.ndarray], int]:
    """Flat [T, n] spikes of every population and input; missing ones at the default rate."""
    spikes = dict(spikes or {})
    names = list(net.spec.populations) + list(net.spec.inputs)
    for k in spikes:
        if k not in names:
            raise ValueError(f"spikes for unknown population or input {k!r}; known: {', '.join(names)}")
    T = max([np.shape(v)[0] for v in spikes.values()], default=1)
    rate = hw.activity.default_rate
    out = {}
    for k in names:
        n = math.prod(net.shape(k))
        out[k] = _flat(spikes[k], T, n) if k in spikes else np.full((T, n), rate)
    return out, T


def activity(net, part: Partition, hw: Hardware, spikes: dict | None = None) -> Activity:
    """Per-step, per-core operation counts of a (recorded or default) run."""
    src, T = source_spikes(net, spikes, hw)
    n = len(part.cores)
    synops, updates, active = (np.zeros((T, n)) for _ in range(3))
    reach = {}
    for j, core in enumerate(part.cores):
        updates[:, j] = core.neurons
        active[:, j] = src[core.pop][:, core.lo:core.hi].sum(axis=1)
        for c in net.connections.values():
            if c.dst != core.pop:
                continue
            f = fanout(c.conn, core.lo, core.hi, hw)
            synops[:, j] += src[c.src] @ f
            if c.src in net.spec.populations:
                r = reach.setdefault(c.src, np.zeros((net.spec.populations[c.src].size, n), bool))
                r[:, j] |= f > 0
    dist = np.array([[hops(a, b, hw) for b in range(n)] for a in range(n)], np.float64)
    messages, hop = np.zeros((T, n)), np.zeros((T, n))
    for k, core in enumerate(part.cores):
        if core.pop not in reach:
            continue
        r = reach[core.pop][core.lo:core.hi].astype(np.float64)
        s = src[core.pop][:, core.lo:core.hi]
        messages[:, k] = s @ r.sum(axis=1)
        hop[:, k] = s @ (r @ dist[k])
    inputs = sum(math.prod(v) for v in net.spec.inputs.values())
    return Activity(synops, updates, active, messages, hop, inputs)


def op_energy_j(act: Activity, hw: Hardware) -> np.ndarray:
    """float[T] dynamic energy from the per-op constants alone (before the energy factor), J."""
    e = hw.energy
    pj = (act.synops * e.synop_pj + act.active * e.update_active_pj
          + (act.updates - act.active) * e.update_inactive_pj
          + act.messages * e.spike_pj + act.hops * e.hop_pj)
    return pj.sum(axis=1) * 1e-12


def core_work_s(act: Activity, hw: Hardware) -> np.ndarray:
    """float[T, n_cores] serial work of each core (before the time factor), s."""
    t = hw.time
    ns = (act.synops * t.synop_ns + act.active * t.update_active_ns
          + (act.updates - act.active) * t.update_inactive_ns + act.messages * t.spike_ns)
    return ns * 1e-9


def barrier_s(n_cores: int, hw: Hardware) -> float:
    """Barrier synchronisation over the used tiles, linear in tiles (Davies et al. 2018), s."""
    tiles = max(1, -(-n_cores // hw.chip.cores_per_tile))
    return (hw.time.barrier_base_ns + hw.time.barrier_per_tile_ns * (tiles - 1)) * 1e-9


def step_cost(act: Activity, part: Partition, hw: Hardware, cal: Calibration) -> StepCost:
    """Dynamic and static energy and the latency of every step."""
    dyn = cal.energy_factor * op_energy_j(act, hw)
    compute = cal.time_factor * core_work_s(act, hw).max(axis=1) + barrier_s(len(part.cores), hw)
    io = act.input_values * cal.io_s_per_value
    step = compute + io
    return StepCost(dyn, part.chips * hw.chip.static_power_w * step, compute, io, step)


def calibrate(hw: Hardware, pilotnet=None) -> Calibration:
    """The three free factors, fitted once to the lava-dl PilotNet measurements of the preset.

    energy_factor: measured dynamic energy per step (dynamic W x step) / op energy of the PilotNet
    replica at the default rate (messages counted as one per spike, no hops: no partition needed).
    time_factor: measured step / (the replica's total serial work spread evenly over the measured
    cores). io_s_per_value: SDNN step (host-input bound) / values in one input frame.
    """
    from neurojax.loihi.demo import pilotnet_network

    net = pilotnet or pilotnet_network()
    src, _ = source_spikes(net, None, hw)
    synops = sum(float(src[c.src][0] @ fanout(c.conn, 0, math.prod(c.conn.dst_shape), hw))
                 for c in net.connections.values())
    neurons = sum(p.size for p in net.spec.populations.values())
    spikes = neurons * hw.activity.default_rate
    e, t, m = hw.energy, hw.time, hw.calibration
    op_j = 1e-12 * (synops * e.synop_pj + spikes * (e.update_active_pj + e.spike_pj)
                    + (neurons - spikes) * e.update_inactive_pj)
    work_s = 1e-9 * (synops * t.synop_ns + spikes * (t.update_active_ns + t.spike_ns)
                     + (neurons - spikes) * t.update_inactive_ns) / m.pilotnet_cores
    step = m.pilotnet_step_us * 1e-6
    return Calibration(m.pilotnet_dynamic_w * step / op_j,
                       (step - barrier_s(m.pilotnet_cores, hw)) / work_s,
                       m.pilotnet_sdnn_step_ms * 1e-3 / m.pilotnet_input_values)
