"""Sharded batches equal unsharded ones, on 4 simulated CPU devices (a fresh process: XLA_FLAGS
must be set before jax starts)."""
import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import jax, jax.numpy as jnp, numpy as np
    assert len(jax.devices()) == 4, jax.devices()
    import neurojax as nj
    from neurojax.engine import sharding
    from neurojax.sweeps import scan
    from neurojax.experiments import home_pose as home
    from neurojax.experiments import closed_loop as rtrial

    # a DNF field vmapped over 5 parameter points (padded to 8 over 4 devices)
    k, pad = nj.selective_kernel(6, [3, 3], 0)
    net = nj.build(nj.NetworkSpec({"f": nj.LIF((16, 16), du=809, dv=2047, vth=30)},
        (nj.Connect("x", "f", nj.OneToOne(weight=8)), nj.Connect("f", "f", nj.Convolution(kernel=k))),
        inputs={"x": (16, 16)}, probes=("f.s", "f.v")))
    x = jax.random.bernoulli(jax.random.PRNGKey(0), 0.2, (30, 16, 16))
    vth = jnp.array([5, 10, 20, 30, 40], jnp.int32)
    def go(v):
        p = net.params._replace(neurons={"f": net.params.neurons["f"]._replace(vth=v)})
        return nj.run(net, p, net.state, {"x": x})[1]
    f = jax.jit(jax.vmap(go))
    plain = f(vth)
    sharded_in, n = sharding.shard_batch(vth)
    assert len(sharded_in.sharding.device_set) == 4 and sharded_in.shape[0] == 8
    sharded = f(sharded_in)
    for key in plain:
        np.testing.assert_array_equal(np.asarray(sharded[key])[:n], np.asarray(plain[key]))

    # a batched home scan: its points are spread over the devices inside run_points
    rig = home.load_rig("rig_cpu.toml")
    trials = scan.make_home_trials(rig, [3], ["usb"], 24)
    keys, pts = scan.make_points(["inhibitor.to_selective=-10,-30,-20"])
    hs = scan.HomeScan(keys, pts, trials, chunk=3, energy_steps=0)
    _, together = hs.run_points([0, 1, 2])
    _, alone = hs.run_points([2])
    assert together
    for key in together:
        np.testing.assert_array_equal(together[key][2], alone[key][0])
    print("sharded == unsharded")
""")


def test_sharded_equals_unsharded_on_four_devices():
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=4", "JAX_PLATFORMS": "cpu"}
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "sharded == unsharded" in res.stdout
