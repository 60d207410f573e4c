"""What a person checks at a glance (`annotate --plot OUT.png`): each foot's height and speed
over time with its contact ranges shaded, the key times and blend windows marked, and the
detected cycle. Needs matplotlib (the optional `plot` extra)."""
import numpy as np

from ..errors import LocomotionError
from ..fileio import atomic_path
from . import contacts as C
from .annotation import metric_positions

FOOT_COLOURS = {"left": "tab:blue", "right": "tab:red"}
KEY_LABELS = ("R lift", "R down", "L lift", "L down", "R lift")


def _signals(clip, ann):
    _, pos, _ = metric_positions(clip)
    return C.detect(pos, ann.feet, clip.frame_time, ann.body_height)[1:]


def _mark_cycle(ax, ann):
    b, e, _ = ann.cycle
    ax.axvspan(b, e, color="0.9", zorder=0)
    for k in ("blend_end", "blend_begin"):
        ax.axvline(ann.blend[k], color="tab:green", lw=1.2, ls="--")
    for row in ann.key_times:
        for t, lab in zip(row, KEY_LABELS):
            ax.axvline(t, color="tab:red" if lab[0] == "R" else "tab:blue", lw=0.5, alpha=0.6)


def plot(clip, ann, out_path, title=None):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise LocomotionError("--plot", "needs matplotlib (pip install 'locomotion[plot]')") from None
    height, speed = _signals(clip, ann)
    t = np.arange(clip.num_frames) * clip.frame_time
    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    for i, side in enumerate(("left", "right")):
        col = FOOT_COLOURS[side]
        axes[0].plot(t, height[:, i] * 100, color=col, label=f"{side} foot")
        axes[1].plot(t, speed[:, i], color=col, label=f"{side} foot")
        for s, e in C.runs(ann.contacts[:, i]):
            for ax in axes[:2]:
                ax.axvspan(s * clip.frame_time, e * clip.frame_time, color=col, alpha=0.12)
            axes[2].broken_barh([(s * clip.frame_time, (e - s) * clip.frame_time)],
                                (1 - i - 0.4, 0.8), color=col, alpha=0.7)
    for ax in axes:
        _mark_cycle(ax, ann)
    axes[0].set_ylabel("height above\nplanted (cm)")
    axes[1].set_ylabel("horizontal\nspeed (m/s)")
    axes[2].set_yticks([1, 0], ["left", "right"])
    axes[2].set_ylabel("contacts")
    axes[2].set_xlabel("time (s)   grey: cycle, green dashes: blend_end / blend_begin, "
                       "thin lines: key times (red R, blue L)")
    axes[0].legend(loc="upper right")
    b, e, err = ann.cycle
    fig.suptitle(title or f"{clip.name}: speed {ann.speed:.2f} m/s, turn {ann.turn_rate:+.2f} "
                 f"rad/s, cadence {ann.cadence:.2f} steps/s, cycle {b:.2f}-{e:.2f} s "
                 f"(seam {err * 100:.1f} cm)")
    fig.tight_layout()
    with atomic_path(out_path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
