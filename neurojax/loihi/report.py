"""One report of a Network on Loihi: resources, both partitions, energy and latency beside the paper."""
from __future__ import annotations

from neurojax.engine import config as nconfig
from neurojax.loihi.energy import activity, calibrate, step_cost
from neurojax.loihi.hardware import Hardware, load_hardware
from neurojax.loihi.partition import partition
from neurojax.loihi.resources import connection_resources, population_resources

PAPER = nconfig.read_table(nconfig.config_dir() / "paper_results.toml")["loihi"]  # the paper's Loihi 2 figures


def report(net, spikes: dict | None = None, hw: Hardware | None = None, calibration=None) -> dict:
    """Model estimates for `net`: per-population table, totals, energy and latency per step.

    spikes: population or input -> [T, *shape] recorded spikes; None uses the preset's default rate.
    Returns a JSON-ready dict (the keys of summary.json at top level).
    """
    hw = hw or load_hardware()
    cal = calibration or calibrate(hw)
    conns = connection_resources(net, hw)
    pops = population_resources(net, hw, conns)
    parts = {lay: partition(net, hw, lay) for lay in ("standard", "shared")}
    std = parts["standard"]
    act = activity(net, std, hw, spikes)
    cost = step_cost(act, std, hw, cal)
    step = float(cost.step_s.mean())
    dyn, stat = float(cost.dynamic_j.mean()), float(cost.static_j.mean())
    table = [{"population": p.name, "neurons": p.neurons, "synapses": p.synapses_in,
              "words": p.words_in, "input_axons": p.input_axons, "output_axons": p.output_axons,
              "cores": len(std.of(p.name)), "cores_shared": len(parts["shared"].of(p.name))}
             for p in pops.values()]
    return {
        "neurons": int(sum(p.neurons for p in pops.values())),
        "synapses": int(sum(c.synapses for c in conns.values())),
        "cores": len(std.cores), "chips": std.chips, "boards": std.boards,
        "cores_shared": len(parts["shared"].cores), "chips_shared": parts["shared"].chips,
        "over_limit_cores": sum(c.over_limit for c in std.cores),
        "power_w_total": (dyn + stat) / step, "power_w_dynamic": dyn / step, "power_w_static": stat / step,
        "latency_ms_per_step": 1e3 * step, "latency_ms_compute": 1e3 * float(cost.compute_s.mean()),
        "latency_ms_io": 1e3 * cost.io_s,
        "energy_mj_per_step_dynamic": 1e3 * dyn, "energy_mj_per_step_total": 1e3 * (dyn + stat),
        "steps": int(act.synops.shape[0]), "activity": "recorded" if spikes else
        f"default rate {hw.activity.default_rate}",
        "ops_per_step": {k: float(getattr(act, k).sum(axis=1).mean())
                         for k in ("synops", "updates", "active", "messages", "hops")},
        "calibration": cal._asdict(), "hardware": hw.name,
        "populations": table,
        "connections": [c._asdict() for c in conns.values()],
        "paper": PAPER,
    }


def energy_per_trial(net, spikes: dict, hw: Hardware | None = None, calibration=None,
                     partition_=None) -> float:
    """Total (dynamic + static) model energy of one recorded trial, mJ (spikes: pop -> [T, *shape])."""
    hw = hw or load_hardware()
    cal = calibration or calibrate(hw)
    part = partition_ or partition(net, hw)
    cost = step_cost(activity(net, part, hw, spikes), part, hw, cal)
    return 1e3 * float(cost.dynamic_j.sum() + cost.static_j.sum())


def format_report(r: dict, sources: dict[str, str]) -> str:
    """Human-readable table of a `report` dict with the paper's figures and every constant's source."""
    lines = [f"Loihi model estimate ({r['hardware']}; activity: {r['activity']}, {r['steps']} steps)",
             f"{'population':<16}{'neurons':>9}{'synapses':>11}{'words':>10}{'cores':>7}{'shared':>8}"]
    for p in r["populations"]:
        lines.append(f"{p['population']:<16}{p['neurons']:>9}{p['synapses']:>11}{p['words']:>10}"
                     f"{p['cores']:>7}{p['cores_shared']:>8}")
    pp = r["paper"]
    rows = [("neurons", r["neurons"], pp["neurons"]), ("synapses", r["synapses"], "-"),
            ("cores (standard / shared)", f"{r['cores']} / {r['cores_shared']}", pp["cores"]),
            ("chips (standard / shared)", f"{r['chips']} / {r['chips_shared']}", pp["chips"]),
            ("power total W", f"{r['power_w_total']:.3f}", pp["power_w_total"]),
            ("power dynamic W", f"{r['power_w_dynamic']:.4f}", pp["power_w_dynamic"]),
            ("power static W", f"{r['power_w_static']:.3f}", pp["power_w_static"]),
            ("latency ms/step (compute + I/O)",
             f"{r['latency_ms_per_step']:.2f} ({r['latency_ms_compute']:.3f} + {r['latency_ms_io']:.2f})",
             pp["latency_ms_per_step"]),
            ("dynamic energy mJ/step", f"{r['energy_mj_per_step_dynamic']:.4f}", pp["energy_mj_per_step_dynamic"]),
            ("total energy mJ/step", f"{r['energy_mj_per_step_total']:.3f}", pp["energy_mj_per_step_total"])]
    lines += ["", f"{'total':<34}{'model':>22}{'paper':>12}"]
    lines += [f"{k:<34}{str(v):>22}{str(p):>12}" for k, v, p in rows]
    if r["over_limit_cores"]:
        lines.append(f"WARNING: {r['over_limit_cores']} cores hold a single neuron over a core limit")
    cal = r["calibration"]
    lines += ["", "calibrated once against lava-dl PilotNet (Loihi 2, 1 chip):",
              f"  energy_factor  = {cal['energy_factor']:.3f}  (measured dynamic energy per step / per-op model)",
              f"  time_factor    = {cal['time_factor']:.3f}  (measured step / per-op serial work)",
              f"  io_s_per_value = {cal['io_s_per_value'] * 1e6:.3f} us  (SDNN step / input frame values)",
              "", "constants (value  source):"]
    lines += [f"  {k} = {v}" for k, v in sources.items()]
    return "\n".join(lines)
