"""``render_mode="rgb_array"``: the last passage as an image (matplotlib Agg, no pyplot, no global state).

Three panels, framed on the crossing — the layout's impact zone (:data:`sim_core.layout.LAYOUT`, where a
passage's forces are read), within the simulated stretch — or, with ``window="full"``
(``env.unwrapped.render_window = "full"``), over the whole stretch: the contact force (total as a grey band,
wing rail and nose on top, the static load) with the impact load marked; the wheel-centre trajectory (up
positive, relative to the static start); the wing-rail and nose-top height corrections of the design with
their control points and manufacturability. The TCP and the impact zone are marked and named in the legend.
The title names the scenario (wheel, speed, Δy), the fidelity and the design. For a scenario set the passage
with the largest impact ratio is drawn. An evaluation with a passage outside the model's validity envelope
(:mod:`sim_core.validity`) gets a red note above the title (the drawn passage's first reason, else the first
invalid passage's).
"""

from __future__ import annotations

import numpy as np

from sim_core.layout import LAYOUT
from sim_core.plotting import RAIL_COLOURS
from sim_core.plotting.interaction import mark_validity, note_height

from .evaluate import Design, EvaluationResult, PassageSettings

WIDTH, HEIGHT, DPI = 720, 540, 90
WINDOWS = ("zone", "full")


def render_window(settings: PassageSettings, window: str = "zone") -> tuple[float, float]:
    """The x-range [m] drawn: the layout's impact zone within the stretch (``"zone"``) or the whole stretch."""
    if window not in WINDOWS:
        raise ValueError(f"window must be one of {WINDOWS}, got {window!r}")
    x0, x1 = settings.x_start, settings.x_end
    if window == "full":
        return x0, x1
    lo, hi = LAYOUT.x_impact_zone
    return max(x0, lo), min(x1, hi)


def _design_text(design: Design) -> str:
    parts = []
    if design.wing_offsets:
        parts.append("wing " + "/".join(f"{v * 1e3:+.1f}" for v in design.wing_offsets) + " mm")
    if design.nose_offsets:
        parts.append("nose " + "/".join(f"{v * 1e3:+.1f}" for v in design.nose_offsets) + " mm")
    return ", ".join(parts) or "nominal rails"


def render_frame(design: Design, settings: PassageSettings, result: EvaluationResult | None,
                 title: str = "", window: str = "zone") -> np.ndarray:  # fmt: skip
    """An RGB image (HEIGHT, WIDTH, 3) uint8 of the last passage (or just the design before any passage);
    ``window``: ``"zone"`` (the crossing's impact zone, default) or ``"full"`` (the simulated stretch)."""
    fig = render_figure(design, settings, result, title, window)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return img


def render_figure(design: Design, settings: PassageSettings, result: EvaluationResult | None,
                  title: str = "", window: str = "zone"):  # fmt: skip
    """The matplotlib ``Figure`` (Agg canvas, no pyplot) that :func:`render_frame` draws."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x0, x1 = render_window(settings, window)
    fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    ax_f, ax_w, ax_d = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
    trace = None
    if result is not None and result.traces:
        i = result.worst_passage
        trace, summary = result.traces[i], result.passages[i]
    lo, hi = LAYOUT.x_impact_zone
    for ax in (ax_f, ax_w, ax_d):
        first = ax is ax_f
        ax.axvline(LAYOUT.x_tcp, color="0.35", lw=0.8, ls="--", label=f"TCP {LAYOUT.x_tcp:g} m" if first else None)
        if window == "full":
            ax.axvspan(lo, hi, color="tab:olive", alpha=0.08, lw=0,
                       label=f"impact zone {lo:g}–{hi:g} m" if first else None)  # fmt: skip
        ax.grid(alpha=0.3)
    design_text = "design: " + _design_text(design)
    fid = settings.fidelity_name
    if trace is not None:
        k = (trace.x >= x0 - 1e-9) & (trace.x <= x1 + 1e-9)
        xs = trace.x[k]
        ax_f.plot(xs, trace.contact_force[k] / 1e3, color="0.55", lw=3.0, alpha=0.45, label="total")
        ax_f.plot(xs, trace.force_wing[k] / 1e3, color=RAIL_COLOURS[2], lw=1.0, label="wing rail")
        ax_f.plot(xs, trace.force_nose[k] / 1e3, color=RAIL_COLOURS[3], lw=1.0, ls=(0, (4, 1.5)), label="nose")
        ax_f.axhline(summary.static_load / 1e3, color="0.2", ls=":", lw=0.9,
                     label=f"static {summary.static_load / 1e3:.0f} kN")  # fmt: skip
        ax_f.plot([summary.impact_position], [summary.impact_load / 1e3], "o", color="k", mfc="gold", ms=5,
                  label=f"impact {summary.impact_load / 1e3:.0f} kN")  # fmt: skip
        ax_w.plot(xs, trace.wheel_trajectory[k] * 1e3, color="tab:green", lw=1.0)
        head = (f"{summary.operating_point.label()}, fidelity {fid} — impact/static {summary.impact_ratio:.2f}, "
                f"reward {result.reward:.3f}")  # fmt: skip
    else:
        ax_f.text(0.5, 0.5, "no passage yet", ha="center", va="center", transform=ax_f.transAxes)
        head = f"no passage yet (fidelity {fid})"
    if trace is not None:  # headroom above the trace for the legend
        top = float(np.max(trace.contact_force[k])) / 1e3 if xs.size else 1.0
        ax_f.set_ylim(-0.05 * top, 1.45 * top)
    ax_f.legend(loc="upper right", fontsize=6.5, ncol=4)
    ax_f.set_ylabel("contact force [kN]")
    ax_w.set_ylabel("wheel centre [mm]")
    xx = np.linspace(x0, x1, 800)
    lim = 0.0
    for hd, colour, name in ((design.height_design(), "tab:purple", "wing rail"),
                             (design.nose_height_design(), "tab:red", "nose top")):  # fmt: skip
        if hd is None:
            continue
        dz = hd.value(xx) * 1e3
        ax_d.plot(xx, dz, color=colour, lw=1.2, label=name)
        ax_d.plot(hd.control_x, np.asarray(hd.offsets) * 1e3, "o", ms=3, color=colour)
        lim = max(lim, hd.max_offset * 1e3, float(np.max(np.abs(dz))))
    if lim == 0.0:
        ax_d.plot(xx, np.zeros_like(xx), color="tab:purple", lw=1.2, label="nominal (no correction)")
        lim = design.max_offset * 1e3
    m = design.manufacturability()
    if m is not None:
        ax_d.text(0.01, 0.95, f"slope {m.max_slope:.3f}, curvature {m.max_curvature:.2f} 1/m, "
                  f"{'manufacturable' if m.feasible else f'violation {m.violation:.2f}'}", transform=ax_d.transAxes,
                  va="top", fontsize=7)  # fmt: skip
    ax_d.text(0.99, 0.95, f"pads {design.pad_stiffness / 1e6:.0f} kN/mm", transform=ax_d.transAxes, ha="right",
              va="top", fontsize=7)  # fmt: skip
    ax_d.legend(loc="lower right", fontsize=6.5, ncol=2)
    ax_d.set_ylim(-1.1 * lim, 1.1 * lim)
    ax_d.set_ylabel("height corr. [mm]")
    ax_d.set_xlabel("x from front of turnout [m]")
    ax_d.set_xlim(x0, x1)
    note = mark_validity(fig, _validity(result, trace is not None and summary), fontsize=7.5)
    dh = note_height(fig, note)
    fig.suptitle((title + " — " if title else "") + head + "\n" + design_text, fontsize=8, y=0.98 - dh)
    fig.tight_layout(rect=(0, 0, 1, 1 - dh) if note is not None else None)
    return fig


def _validity(result: EvaluationResult | None, drawn):
    """A validity (``ok``, ``reasons``) of the evaluation for the figure's note: not ok when any passage is
    outside the envelope; its reasons the drawn passage's first (``drawn``: its summary), then the evaluation's
    ("passage i (…): …"). None without a result or when not checked."""
    from types import SimpleNamespace

    if result is None or result.valid is not False:
        return None
    own = tuple(drawn.validity_reasons) if drawn and drawn.valid is False else ()
    return SimpleNamespace(ok=False, reasons=own or tuple(result.validity_reasons) or ("flagged",))


def render_maintenance(history, costs, horizon_mgt: float, title: str = "") -> np.ndarray:
    """The maintenance env's frame (HEIGHT, WIDTH, 3) uint8: over MGT, the condition (nose and wing-rail height
    loss, differential settlement [mm], with the cost model's failure limits), the impact ratio, and the
    cumulative cost [k€], with each step's maintenance marked (:mod:`crossing_env.maintenance`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    ax_c, ax_i, ax_k = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
    if not history:  # before the first reset
        history = [{"mgt": 0.0, "nose_loss_m": 0.0, "wing_loss_m": 0.0, "settlement_differential_m": 0.0,
                    "impact_ratio": 0.0, "cumulative_cost": 0.0, "actions": (), "failure": False}]  # fmt: skip
    mgt = np.array([r["mgt"] for r in history])
    for key, colour, name in (("nose_loss_m", RAIL_COLOURS[3], "nose height loss"),
                              ("wing_loss_m", RAIL_COLOURS[2], "wing-rail height loss"),
                              ("settlement_differential_m", "tab:brown", "differential settlement")):  # fmt: skip
        ax_c.plot(mgt, [r[key] * 1e3 for r in history], "-o", ms=2.5, lw=1.1, color=colour, label=name)
    ax_c.axhline(costs.height_loss_limit_m * 1e3, color=RAIL_COLOURS[3], ls=":", lw=0.9,
                 label=f"height-loss limit {costs.height_loss_limit_m * 1e3:g} mm")  # fmt: skip
    ax_c.axhline(costs.settlement_limit_m * 1e3, color="tab:brown", ls=":", lw=0.9,
                 label=f"settlement limit {costs.settlement_limit_m * 1e3:g} mm")  # fmt: skip
    ax_i.plot(mgt, [r["impact_ratio"] for r in history], "-o", ms=2.5, lw=1.1, color="k")
    ax_k.plot(mgt, [r["cumulative_cost"] / 1e3 for r in history], "-", lw=1.4, color="tab:blue")
    marks = {"grind": ("v", "tab:orange"), "weld": ("D", "tab:red"), "tamp": ("s", "tab:green"),
             "pads": ("^", "tab:purple")}  # fmt: skip
    seen = set()
    for r in history:
        for a in r["actions"]:
            m, c = marks[a]
            ax_k.plot([r["mgt"]], [r["cumulative_cost"] / 1e3], m, color=c, ms=6, label=None if a in seen else a)
            seen.add(a)
        if r["failure"]:
            ax_c.plot([r["mgt"]], [max(r["nose_loss_m"], r["wing_loss_m"]) * 1e3], "X", color="red", ms=9,
                      label="failure")  # fmt: skip
    ax_c.legend(loc="upper left", fontsize=6.5, ncol=2)
    if seen:
        ax_k.legend(loc="upper left", fontsize=6.5, ncol=4)
    ax_c.set_ylabel("condition [mm]")
    ax_i.set_ylabel("impact / static")
    ax_k.set_ylabel("cumulative cost [k€]")
    ax_k.set_xlabel("traffic [MGT]")
    ax_k.set_xlim(0.0, horizon_mgt)
    for ax in (ax_c, ax_i, ax_k):
        ax.grid(alpha=0.3)
    total = history[-1]["cumulative_cost"] / 1e3 if history else 0.0
    fig.suptitle(f"crossing maintenance{' — ' + title if title else ''}: {mgt[-1]:.1f} MGT, "
                 f"cost {total:.1f} k€", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return img
