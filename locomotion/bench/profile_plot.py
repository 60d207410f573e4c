"""`profile --plot OUT.png`: the per-stage breakdown and the cost-vs-N curve, log axes. Needs
matplotlib (the optional `plot` extra); the PNG is written whole or not at all."""
from ..errors import LocomotionError
from ..fileio import atomic_path

BUDGET_MS = 1e3 / 60.0


def check_matplotlib():
    """Fail before any profiling when matplotlib is missing."""
    try:
        import matplotlib
    except ImportError:
        raise LocomotionError("--plot", "needs matplotlib (pip install 'locomotion[plot]')") from None
    return matplotlib


def plot(result, out_path):
    matplotlib = check_matplotlib()
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from . import STAGES
    rs = result["results"]
    ns = [r["characters"] for r in rs]
    fig, (ax_s, ax_n) = plt.subplots(1, 2, figsize=(13, 5.5))
    for s in STAGES + ("total",):
        us = [max(r["stages"][s]["per_character_frame_us"]["p50"], 1e-4) for r in rs]
        ax_s.plot(ns, us, marker="o", lw=2.5 if s == "total" else 1.3,
                  color="black" if s == "total" else None, label=s)
    ax_s.set(xscale="log", yscale="log", xlabel="characters N",
             ylabel="us per character-frame (p50)", title="per-stage breakdown")
    ax_s.legend(fontsize=8, ncol=2)
    for key, style in (("p50", "-o"), ("p99", "--s"), ("max", ":^")):
        ax_n.plot(ns, [r["frame_ms"][key] for r in rs], style, label=f"frame time {key}")
    ax_n.axhline(BUDGET_MS, color="tab:red", lw=1, label="16.7 ms (60 Hz)")
    exp = result["scaling_exponent"]
    ax_n.set(xscale="log", yscale="log", xlabel="characters N", ylabel="ms per frame",
             title="cost vs N" + ("" if exp is None else f" (exponent {exp:.2f})"))
    ax_n.legend(fontsize=8)
    for ax in (ax_s, ax_n):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Crowd profile: {result['joints']} joints, threads {rs[0]['threads']}, "
                 f"numpy_ratio {result['numpy_ratio']:.1f} at N={result['numpy_ratio_characters']}")
    fig.tight_layout()
    try:
        with atomic_path(out_path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=90, format="png")
    finally:
        plt.close(fig)
