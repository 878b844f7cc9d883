"""Plots of an automatic run (issue 7 part 6): surface before / after / target, the force
with the excessive-force limit and the supervisor's states as coloured spans, and a state
timeline. matplotlib; the command line picks the backend."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from models.supervisor_logic import CODE, STATES

_COLORS = plt.get_cmap("tab20").colors


def state_color(name: str):
    return _COLORS[CODE[name] % len(_COLORS)]


def _spans(series):
    from diagrams.auto import state_spans

    return state_spans(series)


def plot_auto_forces(series, limits: dict, path: Path, title: str = ""):
    """Estimated resultant force, the limit the supervisor applied while cutting (dashed:
    at the depth of cut the tool met) and the states as coloured spans behind (legend of
    the states below the axes, not over the data)."""
    fig, ax = plt.subplots(figsize=(11, 4.8))
    seen = set()
    for t0, t1, name in _spans(series):
        if t1 <= t0:
            continue
        ax.axvspan(t0, t1, color=state_color(name), alpha=0.25, lw=0,
                   label=name if name not in seen else None)
        seen.add(name)
    if "display.forces" in series:
        t, d = series["display.forces"]
        ax.plot(t, np.hypot(d[:, 0], d[:, 1]), lw=0.6, color="k", label="resultant (estimated)")
        ax.plot(t, d[:, 0], lw=0.5, color="tab:blue", alpha=0.7, label="Fn (estimated)")
    if "supervisor.force_limit" in series:
        # the limit the supervisor applied (at the depth of cut the tool met), where it cut
        t, lim = series["supervisor.force_limit"]
        cutting = np.zeros(t.size, bool)
        for t0, t1, name in _spans(series):
            if name in ("SEARCH", "GRIND", "CLEANING"):
                cutting |= (t >= t0) & (t <= t1)
        shown = np.where(cutting & (lim[:, 0] > 0), lim[:, 0], np.nan)
        ax.plot(t, shown, color="tab:red", lw=1.0, ls="--",
                label="limit at the depth of cut met")
    else:  # recordings from before the limit was logged: the nominal layers' limits
        styles = ["--", "-.", ":", (0, (5, 1))]
        for i, (depth_um, lim) in enumerate(sorted(limits.items(), key=lambda kv: float(kv[0]))):
            ax.axhline(lim, color="tab:red", lw=0.9, ls=styles[i % len(styles)],
                       label=f"limit {float(depth_um):.0f} um: {lim:.2f} N")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(title or "force and supervisor states")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=6, fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_state_timeline(series, path: Path, title: str = ""):
    """One row per state, a bar where the supervisor was in it."""
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for t0, t1, name in _spans(series):
        ax.broken_barh([(t0, max(t1 - t0, 1e-3))], (CODE[name] - 0.4, 0.8),
                       color=state_color(name))
    ax.set_yticks([c for c, _, _ in STATES])
    ax.set_yticklabels([n for _, n, _ in STATES], fontsize=7)
    ax.set_ylim(-0.8, len(STATES) - 0.2)
    ax.invert_yaxis()
    ax.set_xlabel("time (s)")
    ax.set_title(title or "supervisor state timeline")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_auto_surface(y, before, after, target_h, path: Path, title: str = ""):
    """Both scan lines before (dashed) and after (solid) with the target line, and below
    each line's height after above the target line (µm)."""
    y_mm = np.asarray(y) * 1e3
    fig, (top, dev) = plt.subplots(2, 1, figsize=(9, 6), sharex=True,
                                   gridspec_kw={"height_ratios": [2, 1]})
    for j, (name, c) in enumerate((("up", "tab:blue"), ("btm", "tab:red"))):
        top.plot(y_mm, before[j] * 1e3, color=c, lw=0.8, ls="--", label=f"{name}, before")
        top.plot(y_mm, after[j] * 1e3, color=c, lw=1.2 - 0.3 * j, label=f"{name}, after")
        if np.isfinite(target_h):
            dev.plot(y_mm, (after[j] - target_h) * 1e6, color=c, lw=0.9 - 0.2 * j,
                     ls="-" if j == 0 else (0, (4, 2)), label=f"{name} - target")
    if np.isfinite(target_h):
        top.axhline(target_h * 1e3, color="tab:green", lw=1.0, ls=":", label="target line")
    top.set_ylabel("height (mm)")
    top.set_title(title or "surface before / after / target")
    top.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    top.grid(alpha=0.3)
    dev.set_ylabel("above target (µm)")
    dev.set_xlabel("y (mm)")
    if dev.get_legend_handles_labels()[0]:  # nothing to label when no line was ground
        dev.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    dev.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_auto_plots(auto, series, ctx, out: Path):
    """surface_auto.png, forces_auto.png, states.png of an automatic run in ``out``."""
    out = Path(out)
    name = auto.diagram.get_name()
    mem = auto.memory(ctx)
    limits = {f"{d * 1e6:.0f}": auto.plan.limit(d)
              for d in sorted(set(list(mem.layers) + [auto.plan.ramp_step]))}
    plot_auto_forces(series, limits, out / "forces_auto.png", title=f"{name}: force, limit, states")
    plot_state_timeline(series, out / "states.png", title=f"{name}: supervisor states")
    s0, s1 = auto.initial_surface, auto.surface(ctx)
    th = auto.target_height(ctx) if np.isfinite(mem.z_target) else float("nan")
    plot_auto_surface(s0.y, s0.heights, s1.heights, th, out / "surface_auto.png",
                      title=f"{name}: surface before / after / target")
