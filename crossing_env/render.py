"""``render_mode="rgb_array"``: the last passage as an image (matplotlib Agg, no pyplot, no global state).

Three panels over the simulated stretch: the contact force (total, wing rail, nose) with the impact load
marked; the wheel-centre trajectory (up positive, relative to the static start); the wing-rail height
correction of the design with its control points and manufacturability. For a scenario set the passage with
the largest impact ratio is drawn.
"""

from __future__ import annotations

import numpy as np

from .evaluate import X_TCP, Design, EvaluationResult, PassageSettings

WIDTH, HEIGHT, DPI = 720, 540, 90


def render_frame(design: Design, settings: PassageSettings, result: EvaluationResult | None,
                 title: str = "") -> np.ndarray:  # fmt: skip
    """An RGB image (HEIGHT, WIDTH, 3) uint8 of the last passage (or just the design before any passage)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    ax_f, ax_w, ax_d = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
    x0, x1 = settings.x_start, settings.x_end
    trace = None
    if result is not None and result.traces:
        i = result.worst_passage
        trace, summary = result.traces[i], result.passages[i]
    if trace is not None:
        ax_f.plot(trace.x, trace.contact_force / 1e3, color="k", lw=1.0, label="total")
        ax_f.plot(trace.x, trace.force_wing / 1e3, color="tab:blue", lw=0.8, label="wing rail")
        ax_f.plot(trace.x, trace.force_nose / 1e3, color="tab:red", lw=0.8, label="nose")
        ax_f.plot([summary.impact_position], [summary.impact_load / 1e3], "v", color="tab:orange",
                  label=f"impact {summary.impact_load / 1e3:.0f} kN")  # fmt: skip
        ax_f.legend(loc="upper right", fontsize=7, ncol=2)
        ax_w.plot(trace.x, trace.wheel_trajectory * 1e3, color="tab:green", lw=1.0)
        head = (f"{summary.operating_point.label()} — impact/static {summary.impact_ratio:.2f}, "
                f"reward {result.reward:.3f}")  # fmt: skip
    else:
        ax_f.text(0.5, 0.5, "no passage yet", ha="center", va="center", transform=ax_f.transAxes)
        head = "no passage yet"
    ax_f.set_ylabel("force [kN]")
    ax_w.set_ylabel("wheel [mm]")
    xx = np.linspace(x0, x1, 800)
    hd = design.height_design()
    dz = hd.value(xx) * 1e3 if hd is not None else np.zeros_like(xx)
    ax_d.plot(xx, dz, color="tab:purple", lw=1.2)
    if hd is not None:
        ax_d.plot(hd.control_x, np.asarray(hd.offsets) * 1e3, "o", ms=3, color="tab:purple")
        m = hd.manufacturability()
        ax_d.text(0.01, 0.95, f"slope {m.max_slope:.3f}, curvature {m.max_curvature:.2f} 1/m, "
                  f"{'feasible' if m.feasible else f'violation {m.violation:.2f}'}", transform=ax_d.transAxes,
                  va="top", fontsize=7)  # fmt: skip
    ax_d.text(0.99, 0.95, f"pads {design.pad_stiffness / 1e6:.0f} kN/mm", transform=ax_d.transAxes, ha="right",
              va="top", fontsize=7)  # fmt: skip
    lim = max(design.max_offset * 1e3, float(np.max(np.abs(dz))) if dz.size else 0.0)
    ax_d.set_ylim(-1.1 * lim, 1.1 * lim)
    ax_d.set_ylabel("wing dz [mm]")
    ax_d.set_xlabel("x [m]")
    for ax in (ax_f, ax_w, ax_d):
        ax.axvline(X_TCP, color="0.6", lw=0.6, ls="--")
        ax.grid(alpha=0.3)
    ax_d.set_xlim(x0, x1)
    fig.suptitle((title + " — " if title else "") + head, fontsize=8)
    fig.tight_layout()
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return img
