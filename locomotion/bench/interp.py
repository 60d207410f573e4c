"""Interpolation benchmark (`python -m locomotion.bench interp [--json] [--quick]`): per-step
cost of a synchronised blend for 1 and many characters, the N-way kernel alone, and
blend-space weights."""
import numpy as np

from . import latency_us, mocap_take, throughput


def _clips():
    """Walk and run from the shared mocap when present, else the built-in clips."""
    from ..io import bvh
    from ..library import ClipLibrary, make_clip
    names = ("dataset-2_walk_normal_001", "dataset-2_run_normal_001", "dataset-2_walk_active_001")
    paths = [mocap_take(n) for n in names]
    if all(paths):
        return "mocap", [make_clip(n, p, bvh.load(p).to_metres_y_up()) for n, p in zip(names, paths)]
    lib = ClipLibrary.builtin()
    return "built-in", [lib.get(r) for r in ("walk", "run", "walk_back")]


def run(quick):
    from ..kernels.blend import nway_into
    from ..blend.interp import BlendSet
    source, clips = _clips()
    obj, lines = {"source": source}, [f"interpolation on {source} clips ({', '.join(c.name for c in clips)})"]
    for K in (2, 3):
        bs = BlendSet.from_library(clips[:K])
        bs.warm_up()
        w = np.full(K, 1.0 / K)
        s = bs.new_state(1, w)
        med, p99 = latency_us(lambda: bs.step(s, w, 1.0 / 60.0), 200 if quick else 2000)
        obj[f"step_us_K{K}_N1"] = {"median": med, "p99": p99}
        lines.append(f"K={K}, 1 character: step {med:.0f} us median, {p99:.0f} us p99 (sample, "
                     f"N-way blend, root, contacts; no FK)")
        for N in (1000, 10000):
            s = bs.new_state(N, w)
            ww = np.ascontiguousarray(np.broadcast_to(w, (N, K)))
            rate = throughput(lambda: bs.step(s, ww, 1.0 / 60.0), N, quick)
            obj[f"chars_per_s_K{K}_N{N}"] = rate
            lines.append(f"K={K}, N={N}: {rate / 1e3:.0f} k character-steps/s "
                         f"({1e6 / rate:.2f} us per character)")
    J = clips[0].clip.skeleton.num_joints
    rng = np.random.default_rng(0)
    rots = rng.normal(size=(1000, 3, J, 4)) * 0.1 + np.array([1.0, 0, 0, 0])
    rots /= np.linalg.norm(rots, axis=-1, keepdims=True)
    poss, w = rng.normal(size=(1000, 3, J, 3)), rng.uniform(size=(1000, 3))
    out_r, out_p = np.empty((1000, J, 4)), np.empty((1000, J, 3))
    rate = throughput(lambda: nway_into(out_r, out_p, rots, poss, w), 1000 * J, quick)
    obj["nway_joint_means_per_s_K3"] = rate
    lines.append(f"N-way log-map mean, K=3: {rate / 1e6:.2f} M joint blends/s")
    space = BlendSet.from_library(clips).blend_space(("speed",))
    for N in (1, 1000):
        targets = np.linspace(1.3, 3.5, N)[:, None]
        rate = throughput(lambda: space.weights(targets), N, quick)
        obj[f"blend_space_weights_per_s_N{N}"] = rate
        lines.append(f"blend space (speed, K=3): {N} targets -> {1e6 * N / rate:.0f} us per call")
    return obj, lines
