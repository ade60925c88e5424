"""Evaluation harness: a design (or a policy's design) against the nominal crossing over a scenario set.

Produces a table — impact load per scenario for both designs, their mean and worst case, and the change in
per cent — and plots: the optimisation history, the best wing-rail height profile against the nominal one, and
the force traces of both for the reference scenario.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from crossing_env import Design, DesignSpace, PassageSettings, evaluate
from sim_core.layout import LAYOUT
from crossing_env.evaluate import resolve_scenarios


@dataclass(frozen=True)
class ComparisonRow:
    """One scenario: the nose impact of the nominal crossing and of the design, and whether each passage stayed
    inside the model's validity envelope (:mod:`sim_core.validity`; ``valid``: the design's passage,
    ``nominal_valid``: the nominal one; None: not checked) with what left it (``validity_reasons``: the design's,
    ``nominal_validity_reasons``). An invalid passage's load is still listed — marked, never silently used."""

    scenario: str
    impact_nominal_N: float
    impact_design_N: float
    valid: bool | None = None
    nominal_valid: bool | None = None
    validity_reasons: tuple[str, ...] = ()
    nominal_validity_reasons: tuple[str, ...] = ()

    @property
    def change_percent(self) -> float:
        return 100.0 * (self.impact_design_N / self.impact_nominal_N - 1.0)

    @property
    def both_valid(self) -> bool:
        """Both passages inside the envelope (an unchecked one, None, counts as valid)."""
        return self.valid is not False and self.nominal_valid is not False


#: The mark of a row (and of a mean / worst case) that includes a passage outside the validity envelope.
INVALID_MARK = "⚠ outside validity envelope"


def _csv_field(text: str) -> str:
    """``text`` as one CSV field (quoted when it holds a comma, a quote or a line break)."""
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _flag(v: bool | None) -> str:
    return "" if v is None else str(bool(v))


@dataclass(frozen=True)
class Comparison:
    """Per-scenario impact loads of a design and of the nominal crossing, with mean and worst case.

    Every row says whether its passages stayed inside the model's validity envelope; the mean and the worst case
    are over *all* rows (none is dropped) and :meth:`summary` says how many passages were invalid
    (``n_invalid``: the design's, ``n_invalid_nominal``), the CSV and the markdown mark them."""

    rows: tuple[ComparisonRow, ...]
    design: Design
    nominal: Design
    objective_design: float
    objective_nominal: float

    def _agg(self, attr: str, how) -> float:
        return float(how([getattr(r, attr) for r in self.rows]))

    @property
    def mean_nominal(self) -> float:
        return self._agg("impact_nominal_N", np.mean)

    @property
    def mean_design(self) -> float:
        return self._agg("impact_design_N", np.mean)

    @property
    def worst_nominal(self) -> float:
        return self._agg("impact_nominal_N", np.max)

    @property
    def worst_design(self) -> float:
        return self._agg("impact_design_N", np.max)

    @property
    def n_invalid(self) -> int:
        """Passages of the design outside the validity envelope."""
        return sum(r.valid is False for r in self.rows)

    @property
    def n_invalid_nominal(self) -> int:
        """Passages of the nominal crossing outside the validity envelope."""
        return sum(r.nominal_valid is False for r in self.rows)

    @property
    def valid(self) -> bool:
        """Every passage of both designs inside the envelope (unchecked ones count as valid)."""
        return all(r.both_valid for r in self.rows)

    def _invalid_note(self) -> str:
        """'' when every passage is valid, else how many of each design's passages were invalid."""
        parts = [f"{n} of {len(self.rows)} {who} passages outside the validity envelope"
                 for n, who in ((self.n_invalid, "design"), (self.n_invalid_nominal, "nominal")) if n]  # fmt: skip
        return "; ".join(parts)

    def summary(self) -> dict:
        """Mean and worst case over all scenarios (invalid passages included, and counted: ``n_invalid`` of the
        design, ``n_invalid_nominal``; ``valid``: none of either; ``invalid_scenarios``: where)."""
        return {"mean_impact_nominal_kN": self.mean_nominal / 1e3, "mean_impact_design_kN": self.mean_design / 1e3,
                "mean_change_percent": 100 * (self.mean_design / self.mean_nominal - 1),
                "worst_impact_nominal_kN": self.worst_nominal / 1e3, "worst_impact_design_kN": self.worst_design / 1e3,
                "worst_change_percent": 100 * (self.worst_design / self.worst_nominal - 1),
                "objective_nominal": self.objective_nominal, "objective_design": self.objective_design,
                "n_passages": len(self.rows), "n_invalid": self.n_invalid, "n_invalid_nominal": self.n_invalid_nominal,
                "valid": self.valid,
                "invalid_scenarios": [r.scenario for r in self.rows if not r.both_valid]}  # fmt: skip

    def to_csv(self, path: str | Path) -> Path:
        """One row per scenario with ``valid`` (the design's passage), ``nominal_valid`` and
        ``validity_reasons`` (what left the envelope: "design: …" / "nominal: …", joined by " | "); the mean and
        worst rows: ``valid`` False when any passage was invalid, and the count in ``validity_reasons``."""
        lines = ["scenario,impact_nominal_kN,impact_design_kN,change_percent,valid,nominal_valid,validity_reasons"]
        for r in self.rows:
            why = " | ".join([f"design: {t}" for t in r.validity_reasons]
                             + [f"nominal: {t}" for t in r.nominal_validity_reasons])  # fmt: skip
            lines.append(f"{_csv_field(r.scenario)},{r.impact_nominal_N / 1e3:.3f},{r.impact_design_N / 1e3:.3f},"
                         f"{r.change_percent:.3f},{_flag(r.valid)},{_flag(r.nominal_valid)},{_csv_field(why)}")  # fmt: skip
        s = self.summary()
        note = _csv_field(self._invalid_note())
        tail = f",{self.n_invalid == 0},{self.n_invalid_nominal == 0},{note}"
        lines.append(f"mean,{s['mean_impact_nominal_kN']:.3f},{s['mean_impact_design_kN']:.3f},"
                     f"{s['mean_change_percent']:.3f}{tail}")  # fmt: skip
        lines.append(f"worst,{s['worst_impact_nominal_kN']:.3f},{s['worst_impact_design_kN']:.3f},"
                     f"{s['worst_change_percent']:.3f}{tail}")  # fmt: skip
        Path(path).write_text("\n".join(lines) + "\n")
        return Path(path)

    def to_markdown(self) -> str:
        """The table; a row with a passage outside the validity envelope is marked (:data:`INVALID_MARK`, and
        which design's), the mean / worst rows say how many, and a note under the table names the reasons."""

        def mark(r: ComparisonRow) -> str:
            who = [w for w, v in (("design", r.valid), ("nominal", r.nominal_valid)) if v is False]
            return f"{INVALID_MARK} ({', '.join(who)})" if who else ""

        out = ["| scenario | nominal [kN] | design [kN] | change | validity |", "|---|---|---|---|---|"]
        out += [f"| {r.scenario} | {r.impact_nominal_N / 1e3:.1f} | {r.impact_design_N / 1e3:.1f} | "
                f"{r.change_percent:+.1f} % | {mark(r) or 'valid'} |" for r in self.rows]  # fmt: skip
        s = self.summary()
        note = self._invalid_note()
        agg = f"{INVALID_MARK}: {note}" if note else "all valid"
        out.append(f"| **mean** | {s['mean_impact_nominal_kN']:.1f} | {s['mean_impact_design_kN']:.1f} | "
                   f"{s['mean_change_percent']:+.1f} % | {agg} |")  # fmt: skip
        out.append(f"| **worst** | {s['worst_impact_nominal_kN']:.1f} | {s['worst_impact_design_kN']:.1f} | "
                   f"{s['worst_change_percent']:+.1f} % | {agg} |")  # fmt: skip
        bad = [r for r in self.rows if not r.both_valid]
        if bad:
            out += ["", f"{INVALID_MARK}: the mean and worst case include {note} (not dropped); their loads are "
                        f"what the model computed outside its envelope (sim_core.validity):"]  # fmt: skip
            for r in bad:
                out += [f"- {r.scenario}: design: {t}" for t in r.validity_reasons]
                out += [f"- {r.scenario}: nominal: {t}" for t in r.nominal_validity_reasons]
        return "\n".join(out)


def _label(point) -> str:
    return f"{point.wheel} {point.speed * 3.6:.0f} km/h dy {point.lateral_offset * 1e3:+.1f} mm"


def compare(design: Design, scenarios: Any = "robust", *, settings: PassageSettings | None = None,
            nominal: Design | None = None) -> Comparison:  # fmt: skip
    """Evaluate ``design`` and ``nominal`` (default: the nominal crossing — no wing-rail correction,
    120 kN/mm pads) on every scenario of the set."""
    settings = settings or PassageSettings()
    nominal = nominal or Design()
    points = resolve_scenarios(scenarios)
    return comparison(evaluate(design, points, settings=settings), evaluate(nominal, points, settings=settings))


def comparison(design_result, nominal_result) -> Comparison:
    """The :class:`Comparison` of two :class:`crossing_env.EvaluationResult` over the same operating points."""
    pd_, pn = design_result.passages, nominal_result.passages
    if [p.operating_point for p in pd_] != [p.operating_point for p in pn]:
        raise ValueError("comparison: the two results were evaluated on different scenarios")
    rows = tuple(ComparisonRow(_label(n.operating_point), n.impact_load, d.impact_load, valid=d.valid,
                               nominal_valid=n.valid, validity_reasons=tuple(d.validity_reasons),
                               nominal_validity_reasons=tuple(n.validity_reasons)) for n, d in zip(pn, pd_))  # fmt: skip
    return Comparison(rows, design_result.design, nominal_result.design, design_result.objective,
                      nominal_result.objective)  # fmt: skip


# ---- plots ---------------------------------------------------------------------------------------------


def _plt():
    from sim_core.plotting import pyplot

    return pyplot()


X_LABEL = "x from front of turnout [m]"


def _finish(plt, fig, ax, path, xlabel: str, ylabel: str, tcp: bool = False) -> Path:
    """Labels, grid, legend (beside the axes when there are many curves; and the layout's TCP, named in it);
    save as PNG at 120 dpi and close."""
    if tcp:
        ax.axvline(LAYOUT.x_tcp, color="0.35", ls="--", lw=0.8, label=f"TCP ({LAYOUT.x_tcp:g} m)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if len(ax.get_lines()) > 6:
        fig.set_size_inches(fig.get_size_inches()[0] + 3.5, max(fig.get_size_inches()[1], 0.25 * len(ax.get_lines())))
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        ax.legend(fontsize=8, loc="upper right", ncol=2 if len(ax.get_lines()) > 3 else 1)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_history(values: Sequence[float], path: str | Path, title: str = "Optimisation history",
                 nominal: float | None = None,
                 ylabel: str = "objective (impact / static + penalties)") -> Path:  # fmt: skip
    plt = _plt()
    v = np.asarray(values, float)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(np.arange(1, v.size + 1), v, ".", color="0.6", ms=4, label="evaluations")
    ax.plot(np.arange(1, v.size + 1), np.minimum.accumulate(v), color="C0", label="best so far")
    if nominal is not None:
        ax.axhline(nominal, color="C3", ls=":", label="nominal design")
    ax.set_title(title)
    return _finish(plt, fig, ax, path, "evaluation", ylabel)


def plot_profiles(designs: dict[str, Design], path: str | Path) -> Path:
    """Wing-rail height corrections [mm] of the designs along the crossing, with the design zone shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    zones = set()
    for label, d in designs.items():
        hd = d.height_design()
        z0, z1 = d.wing_zone
        zones.add((z0, z1))
        x = np.linspace(z0 - 0.2, z1 + 0.2, 400)
        dz = hd.value(x) if hd is not None else np.zeros_like(x)
        ax.plot(x, dz * 1e3, label=f"{label} (k_p {d.pad_stiffness / 1e6:.0f} kN/mm)")
    for z0, z1 in sorted(zones):
        ax.axvspan(z0, z1, color="tab:olive", alpha=0.08, lw=0, label=f"design zone ({z0:g}–{z1:g} m)")
    return _finish(plt, fig, ax, path, X_LABEL, "wing-rail height correction [mm]", tcp=True)


def force_traces_title(point, settings: PassageSettings) -> str:
    """The scenario of a force-trace figure: wheel, speed, Δy, fidelity and the simulated stretch."""
    return (f"Contact force, {point.wheel}, {point.speed_kmh:.0f} km/h, Δy = {point.lateral_offset * 1e3:+.1f} mm; "
            f"fidelity {settings.fidelity_name}, stretch {settings.x_start:g}–{settings.x_end:g} m")  # fmt: skip


def plot_force_traces(designs: dict[str, Design], path: str | Path, *, settings: PassageSettings | None = None,
                      scenario: Any = "reference") -> Path:  # fmt: skip
    """Contact force of each design for one scenario (default: the paper's reference case), framed on the
    crossing (the layout's impact zone up to the full nose); the title names the scenario, the fidelity and the
    stretch, the legend each design (with its pads and nose impact), the static load and the TCP."""
    plt = _plt()
    settings = settings or PassageSettings()
    points = resolve_scenarios(scenario)
    if len(points) != 1:
        raise ValueError(f"plot_force_traces: scenario must be one operating point, got {len(points)}")
    fig, ax = plt.subplots(figsize=(8, 3.8))
    static, top, bottom = None, 0.0, np.inf
    for label, d in designs.items():
        r = evaluate(d, points, settings=settings, traces=True)
        tr, ps = r.traces[0], r.passages[0]
        static = ps.static_load
        k = (tr.x >= LAYOUT.x_impact_zone[0]) & (tr.x <= LAYOUT.at(LAYOUT.nose_full))
        top, bottom = max(top, float(np.max(tr.contact_force[k]))), min(bottom, float(np.min(tr.contact_force[k])))
        ax.plot(tr.x, tr.contact_force / 1e3,
                label=f"{label}, k_p {d.pad_stiffness / 1e6:.0f} kN/mm: impact {ps.impact_load / 1e3:.0f} kN")  # fmt: skip
    if static is not None:
        ax.axhline(static / 1e3, color="0.2", ls=":", lw=1, label=f"static load ({static / 1e3:.1f} kN)")
    ax.set_xlim(*LAYOUT.span((LAYOUT.impact_zone[0], LAYOUT.nose_full)))  # the wing rail's rise to the full nose
    if np.isfinite(bottom):  # headroom above the traces for the legend
        ax.set_ylim(bottom / 1e3 - 0.05 * (top - bottom) / 1e3, top / 1e3 + 0.55 * (top - bottom) / 1e3)
    ax.set_title(force_traces_title(points[0], settings), fontsize=9)
    return _finish(plt, fig, ax, path, X_LABEL, "vertical contact force [kN]", tcp=True)


def _read_json(path: str | Path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read a JSON design file ({exc})") from None


def load_actions(path: str | Path, dim: int) -> list[np.ndarray] | None:
    """The raw actions of a ``{"actions": [[...], ...]}`` file (each of length ``dim``, finite), or ``None``
    when the file holds designs instead."""
    data = _read_json(path)
    if not (isinstance(data, dict) and "actions" in data):
        return None
    try:
        acts = [np.asarray(a, dtype=float) for a in data["actions"]]
    except (TypeError, ValueError):
        raise ValueError(f"{path}: 'actions' must be a list of lists of numbers") from None
    if not acts:
        raise ValueError(f"{path}: 'actions' is empty")
    for i, a in enumerate(acts):
        if a.shape != (dim,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{path}: actions[{i}] must be {dim} finite numbers, got {a.tolist()}")
    return acts


def load_design(path: str | Path, space: DesignSpace | None = None) -> list[Design]:
    """Designs from a JSON file: a :class:`crossing_env.Design` (``Design.to_json``), a list of them, or an
    ``agents.optimize`` ``best.json`` (its ``best_design``). With ``space``, each design is checked to fit it
    (round trip through the unit box)."""
    data = _read_json(path)
    if isinstance(data, dict) and "best_design" in data:
        designs = [Design.from_dict(data["best_design"])]
    elif isinstance(data, list) and data:
        designs = [Design.from_dict(d) for d in data]
    elif isinstance(data, dict) and data:
        designs = [Design.from_dict(data)]
    else:
        raise ValueError(f"{path}: not a design, a list of designs, a best.json or an actions file")
    if space is not None:
        for d in designs:
            space.to_unit(d)  # raises, naming the field, when the design does not fit the space
    return designs
