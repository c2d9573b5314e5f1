"""Where a native-backend trial-step goes: `think_batch` (camera, DVS and pipeline in JAX, all trials at once)
against C MuJoCo physics (`arm.step_native`, one trial at a time) and the rest of the host loop.
8 trials of `--target usb`, seeds 100..107, after a compiling run on seeds 0..7.

    python benchmarks/profile_native.py RIG TIME_LIMIT_S      # RIG: cpu or full
"""
import sys, time
import numpy as np
from neurojax.experiments import closed_loop as cl, trials as tr
from robot import arm as rarm

rig = sys.argv[1]
env, _ = tr.build_env(tr.TrialsConfig(backend="native", rig=rig, time_limit_s=float(sys.argv[2])))
t_think, t_phys = [0.0], [0.0]
orig_think, orig_step = cl.think_batch, rarm.step_native

def think(*a, **k):
    t0 = time.perf_counter(); out = orig_think(*a, **k)
    import jax; jax.block_until_ready(out); t_think[0] += time.perf_counter() - t0; return out

def step(*a, **k):
    t0 = time.perf_counter(); out = orig_step(*a, **k); t_phys[0] += time.perf_counter() - t0; return out

cl.think_batch, rarm.step_native = think, step
cl.run_native(env, list(range(8)), ["usb"] * 8)   # compile
t_think[0] = t_phys[0] = 0.0
t0 = time.perf_counter(); log = cl.run_native(env, list(range(100, 108)), ["usb"] * 8); wall = time.perf_counter() - t0
steps = int(log.active.sum())
print(f"rig {rig}: {steps} trial-steps in {wall:.1f} s ({steps / wall:.0f}/s); think {t_think[0]:.1f} s, physics {t_phys[0]:.1f} s, other {wall - t_think[0] - t_phys[0]:.1f} s")
