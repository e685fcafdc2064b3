"""What drives the energy differences of the paper's experiments, in words (Markdown).

:func:`explain` gives, for one experiment, the energy by loss term and by actuator
of every configuration, then for each comparison (the proposed configuration
against another) how much of the difference is time-proportional (standby,
electronics) and which motion terms lead the rest. :func:`verdicts` says, table
by table, where the model agrees with the paper and where not; :data:`PHYSICS`
says why.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

from ..energy.meter import ENERGY_TERMS
from ..results.run import Run
from .paper import TIME_TERMS, ExperimentResult, PaperResults, term_differences
from .paper_rows import metered_energy
from .tabular import markdown_table

__all__ = [
    "PAIRS",
    "PHYSICS",
    "SAME_DURATION",
    "TERM_WORDS",
    "currents_note",
    "explain",
    "standby_power",
    "verdicts",
]

#: Relative difference of durations below which the explanation calls two runs
#: equally long.
SAME_DURATION = 0.01

#: The comparisons the explanation makes: (proposed, compared-with) configuration keys.
PAIRS = MappingProxyType(
    {
        "table1": (("with_roc", "without_roc"),),
        "experiment2": (("with_roc", "without_roc"),),
        "table2": (("iv", "i"), ("iv", "ii"), ("iv", "iii")),
    }
)

#: The energy terms, with a phrase saying what they are (the explanation's legend).
TERM_WORDS = MappingProxyType(
    {
        "copper": "copper loss R·i² (holding torque against gravity and acceleration currents)",
        "mechanical": "mechanical work delivered at the joints and wheels",
        "viscous_friction": "viscous gear and chain friction b·ω² (grows with speed)",
        "coulomb_friction": "Coulomb friction (per radian turned, not per second)",
        "rotor_kinetic": "rotor kinetic energy",
        "gearbox": "the gearbox term (k_e/k_t − 1)·τ_m·ω",
        "standby": "servo standby current",
        "drive_loss": "drive losses (1/η_d − 1)·p (and λ(1 − η_d)·|p| when regenerating)",
        "braking": "braking, not recovered: (1 − λ)·|p| of the motors' negative power",
        "electronics": "on-board computer and electronics",
    }
)


def _run(result: ExperimentResult, key: str) -> Run:
    return result.runs[f"{result.name}/{key}"]


def _row(result: ExperimentResult, key: str) -> Mapping[str, Any]:
    return next(r for r in result.rows if r["key"] == key)


def _pct(part: float, whole: float) -> str:
    return f"{100.0 * part / whole:+.1f} %" if whole else "-"


def _terms_table(result: ExperimentResult) -> str:
    keys = [row["key"] for row in result.rows]
    runs = [_run(result, k) for k in keys]
    pairs = PAIRS[result.name]
    head = ["term [J]", *[_row(result, k)["configuration"] for k in keys]]
    head += [f"Δ {a} − {b}" for a, b in pairs]
    body = []
    for term in (*ENERGY_TERMS, "total"):
        cells = [term]
        for run in runs:
            e = metered_energy(run)
            cells.append(f"{e['energy'] if term == 'total' else e['by_term'][term]:.0f}")
        for a, b in pairs:
            ea, eb = metered_energy(_run(result, a)), metered_energy(_run(result, b))
            if term == "total":
                d = ea["energy"] - eb["energy"]
            else:
                d = ea["by_term"][term] - eb["by_term"][term]
            cells.append(f"{d:+.0f}")
        body.append(cells)
    return markdown_table(head, body)


def _actuators_table(result: ExperimentResult) -> str:
    keys = [row["key"] for row in result.rows]
    runs = [_run(result, k) for k in keys]
    names = list(runs[0].meta["actuators"])
    arm = set(runs[0].meta["arm_joints"])
    platform = [n for n in names if n not in arm]
    head = ["actuator [J]", *[_row(result, k)["configuration"] for k in keys]]
    body = [
        [name, *[f"{metered_energy(r)['by_actuator'][name]:.0f}" for r in runs]] for name in names
    ]
    groups = (
        (f"platform ({' + '.join(platform)})", platform),
        ("arm (joints)", [n for n in names if n in arm]),
    )
    for label, members in groups:
        cells = [f"**{label}**"]
        for r in runs:
            part = sum(metered_energy(r)["by_actuator"][n] for n in members)
            cells.append(f"{part:.0f} ({100 * part / metered_energy(r)['energy']:.0f} %)")
        body.append(cells)
    body.append(
        ["electronics", *(f"{metered_energy(r)['by_term']['electronics']:.0f}" for r in runs)]
    )
    return markdown_table(head, body)


def _pair_sentence(result: ExperimentResult, a: str, b: str) -> str:
    ra, rb = _run(result, a), _run(result, b)
    ea, eb = metered_energy(ra), metered_energy(rb)
    la, lb = _row(result, a)["configuration"], _row(result, b)["configuration"]
    diff = term_differences(ra, rb)
    d_total = ea["energy"] - eb["energy"]
    d_time = sum(diff[t]["difference"] for t in TIME_TERMS)
    d_motion = d_total - d_time
    dt = ra.summary.duration - rb.summary.duration
    motion = sorted(
        (t for t in diff if t not in TIME_TERMS),
        key=lambda t: abs(diff[t]["difference"]),
        reverse=True,
    )[:3]
    more = "more" if d_total > 0 else "less"
    led = ", ".join(f"{t} {diff[t]['difference']:+.0f} J" for t in motion)
    return (
        f"**{la}** draws {abs(d_total):.0f} J {more} than **{lb}** "
        f"({_pct(d_total, eb['energy'])}) over the same progress. It runs "
        + (
            f"about as long ({ra.summary.duration:.1f} s against {rb.summary.duration:.1f} s)"
            if abs(dt) <= SAME_DURATION * rb.summary.duration
            else f"{abs(dt):.1f} s {'longer' if dt > 0 else 'shorter'} "
            f"({ra.summary.duration:.1f} s against {rb.summary.duration:.1f} s)"
        )
        + ", so the "
        f"time-proportional terms (standby + electronics, "
        f"{_row(result, a)['time_power_W']:.1f} W whatever the motion) change by "
        f"{d_time:+.0f} J; the motion-dependent terms change by {d_motion:+.0f} J, led by "
        f"{led}."
    )


def explain(result: ExperimentResult) -> str:
    """Return the Markdown explanation of one experiment's energy differences.

    It gives the energy by term and by actuator of every configuration, then for
    each comparison (the proposed configuration against another) how much of the
    difference is time-proportional (standby, electronics) and which motion terms
    lead the rest.
    """
    parts = [
        _terms_table(result),
        "",
        "Terms: " + "; ".join(f"{term}: {words}" for term, words in TERM_WORDS.items()) + ".",
        "",
        _actuators_table(result),
        "",
        *[f"- {_pair_sentence(result, a, b)}" for a, b in PAIRS[result.name]],
    ]
    return "\n".join(parts)


def _save_phrase(percent: float) -> str:
    """``saves 3.10 %`` or ``spends 3.10 % more`` for a saving in percent."""
    return f"saves {percent:.2f} %" if percent > 0 else f"spends {-percent:.2f} % more"


def _verdict_table1(result: ExperimentResult) -> str:
    ours, paper = result.rows, result.paper
    saved = ours[1]["saving_percent"]
    printed = paper[1]["saving_percent"]
    readings = ours[1]["saving_servo_readings_percent"]
    agree = "agrees" if (readings > 0) == (printed > 0) else "does not agree"
    return (
        f"**Table 1.** The paper saves {printed:.2f} % with ROC, measured through the servos' "
        f"present-current readings. Our model {_save_phrase(saved)} in scope bus (the "
        f"headline scope), {_save_phrase(ours[1]['servo_saving_percent'])} in scope servos, "
        f"{_save_phrase(ours[1]['saving_motion_percent'])} in scope motion and "
        f"{_save_phrase(readings)} in scope servo-readings, the paper's own measurement, "
        f"with which it {agree} in sign. Both slow down: ROC takes "
        f"{ours[1]['time_s'] / ours[0]['time_s']:.2f}× the time here and "
        f"{paper[1]['time_s'] / paper[0]['time_s']:.2f}× in the paper. The paper's mean "
        f"power falls from {paper[0]['mean_power_W']:.1f} W to {paper[1]['mean_power_W']:.1f} W; "
        f"ours, read as the paper did (servo readings × V_bus), from "
        f"{ours[0]['readings_power_W']:.1f} W to {ours[1]['readings_power_W']:.1f} W, and on "
        f"the bus from {ours[0]['mean_power_W']:.1f} W to {ours[1]['mean_power_W']:.1f} W, with "
        f"a floor of {ours[1]['time_power_W']:.1f} W (standby + electronics) that the slower "
        "run pays for longer."
    )


def _verdict_experiment2(result: ExperimentResult) -> str:
    ours, (p0, p1) = result.rows, result.paper
    saved = ours[1]["saving_percent"]
    by_total = 100 * (p0["energy_J"] - p1["energy_J"]) / p0["energy_J"]
    e0, e1 = p0["energy_per_metre_J_per_m"], p1["energy_per_metre_J_per_m"]
    faster = ours[1]["time_s"] < ours[0]["time_s"]
    return (
        f"**Experiment 2.** ROC at {p1['v_max_m_per_s']} m/s against "
        f"{p0['v_max_m_per_s']} m/s without: our model {_save_phrase(saved)} "
        f"({ours[0]['energy_per_metre_J_per_m']:.0f} → "
        f"{ours[1]['energy_per_metre_J_per_m']:.0f} J/m); the paper's totals say "
        f"{by_total:.1f} % and its per-metre figures {100 * (e0 - e1) / e0:.1f} %. The ROC run "
        f"is the {'faster' if faster else 'slower'} one here ({ours[1]['time_s']:.0f} s "
        f"against {ours[0]['time_s']:.0f} s), so it pays the time-proportional terms for "
        f"{'less' if faster else 'more'} time"
        + (
            ": the saving comes from the higher v_max more than from slowing in curves."
            if faster and saved > 0
            else "."
        )
    )


def _verdict_table2(result: ExperimentResult) -> str:
    rows = {r["key"]: r for r in result.rows}
    best = min(result.rows, key=lambda r: r["energy_J"])
    ref = rows["iv"]
    ours = ", ".join(
        f"{rows[k]['energy_saved_percent']:+.2f} % vs ({k})" for k in ("i", "ii", "iii")
    )
    printed = ", ".join(
        f"{p['energy_saved_percent']:+.2f} % vs ({p['key']})" for p in result.paper[:3]
    )
    manip_const = _pct(rows["iii"]["energy_J"] - rows["i"]["energy_J"], rows["i"]["energy_J"])
    manip_roc = _pct(ref["energy_J"] - rows["ii"]["energy_J"], rows["ii"]["energy_J"])
    roc = _pct(rows["ii"]["energy_J"] - rows["i"]["energy_J"], rows["i"]["energy_J"])
    return (
        f"**Table 2.** The paper's reference (iv) draws the least energy "
        f"({result.paper[3]['energy_J']:.0f} J). In our model the least is "
        f"{best['configuration']} ({best['energy_J']:.0f} J) and (iv) draws "
        f"{ref['energy_J']:.0f} J; the paper's 'Energy saved' (E_ref − E_i)/E_i is {ours} "
        f"(paper: {printed}), positive where (iv) drew more. "
        f"ROC alone changes the energy by {roc} (ii against i; "
        f"{rows['ii']['time_s']:.1f} s against {rows['i']['time_s']:.1f} s); the "
        f"manipulability term by {manip_const} without ROC and {manip_roc} with it. "
        + _error_ranking(result)
    )


def _error_ranking(result: ExperimentResult) -> str:
    """Say whether our accumulated errors rank the configurations as the paper's do."""

    def order(rows: Sequence[Mapping[str, Any]]) -> list[str]:
        return [r["key"] for r in sorted(rows, key=lambda r: -r["accumulated_error"])]

    ours, paper = order(result.rows), order(result.paper)
    shown = " > ".join(f"({k})" for k in paper)
    if ours == paper:
        return (
            f"The accumulated error ranks the configurations as the paper's does ({shown}), "
            "though the paper gives no definition or unit to compare magnitudes."
        )
    return (
        f"The accumulated error ranks the configurations "
        f"{' > '.join(f'({k})' for k in ours)}; the paper's ranks them {shown}."
    )


def verdicts(results: PaperResults) -> list[str]:
    """Return one Markdown list item per experiment: where the model agrees with the paper."""
    write = {
        "table1": _verdict_table1,
        "experiment2": _verdict_experiment2,
        "table2": _verdict_table2,
    }
    return [f"- {write[result.name](result)}" for result in results.experiments]


PHYSICS = """\
With the skid-steer friction model the plant uses (Kozłowski & Pazderski 2004),
turning friction per radian and rolling resistance per metre do not depend on speed.
Slowing down in curves therefore saves energy per metre only through the
speed-dependent losses: viscous gear and chain friction (b·ω², per metre ∝ speed),
drive losses on larger motor power, and copper loss of acceleration currents. Against
that, the servos' standby current and the on-board electronics cost energy per
second, and so does holding the arm against gravity (copper loss of the holding
torque): a slower run pays them for longer. Whether the ROC law saves energy is the
balance of the two, and the model's numbers above are that balance as it comes out;
nothing was tuned to match the paper (docs/results.md). The paper measured
current with the servos' own readings (§5.1), which see neither the computer
nor the control board; a meter that misses most of the time-proportional draw
favours the slower ROC run."""


def currents_note(results: PaperResults) -> str:
    """Say how far the current figures' 'total' (servos only) sits below the tables' current."""
    for result in results.experiments:
        for run in result.runs.values():
            e = metered_energy(run)
            amps = e["by_term"]["electronics"] / e["duration"] / e["bus_voltage"]
            return (
                " The current figures plot each servo's bus current and their sum, without "
                f"the electronics' {amps:.2f} A that the tables' currents include."
            )
    return ""


def standby_power(results: PaperResults) -> float | None:
    """Mean standby power of the servos in the first run [W], or None without runs."""
    for result in results.experiments:
        for run in result.runs.values():
            e = metered_energy(run)
            return e["by_term"]["standby"] / e["duration"]
    return None
