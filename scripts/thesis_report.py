"""Regenerates docs/thesis-comparison.md and its plots (docs/thesis-comparison/*.svg).

    scripts/thesis-report           write the page and the plots
    scripts/thesis-report --check   exit 1 if the checked-in files differ

(`scripts/thesis-report` runs this file in the project's venv.)

The numbers and time series come from the Rust example
`cargo run -p ballbot-core --example thesis_comparison` (JSON on stdout;
the dev build `cargo test` makes anyway, ~20 s of runs, rather than a
release build of the core's dev-dependencies for a 1 s run); this script only formats them: tables and verdicts that follow the
numbers, filled into the page's prose in scripts/thesis_report.md
(`string.Template`), and line plots drawn with matplotlib (pinned in
crates/ballbot-py/requirements-test.txt; a fixed `svg.hashsalt` and no date
keep the SVG files byte-stable for `--check`).
"""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from pathlib import Path
from string import Template

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ballbot_codegen import generated_files  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "scripts/thesis_report.md"
DOC = Path("docs/thesis-comparison.md")
PLOTS = Path("docs/thesis-comparison")

COORDS = ("x", "y", "psi_x", "psi_y", "psi_z")
MODELS = (("thesis", "thesis model"), ("physical", "physical model"))


def run_example() -> dict:
    cmd = ["cargo", "run", "--locked", "-p", "ballbot-core", "--example", "thesis_comparison"]
    print("thesis-report: " + " ".join(cmd) + " (a build the first time, then ~20 s of runs)", flush=True)
    out = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    print("thesis-report: formatting the page and drawing the plots", flush=True)
    return json.loads(out)


# ------------------------------------------------------------------- plots

PANEL_SIZE = (4.3, 2.5)  # inches, one panel
#: Samples drawn per series at most (a long run is thinned evenly, its last sample kept).
MAX_POINTS = 600
plt.rcParams.update({"svg.hashsalt": "thesis-report", "svg.fonttype": "none", "font.size": 8,
                     "axes.titlesize": 8, "axes.titleweight": "bold", "lines.linewidth": 1.2})


def panel(ax, title: str, series: list, xlabel: str, ylabel: str, note: str | None) -> None:
    """One line plot: series are (label, colour, xs, ys)."""
    for label, colour, xs, ys in series:
        step = max(1, len(xs) // MAX_POINTS)
        ax.plot(xs[::step] + xs[-1:], ys[::step] + ys[-1:], color=colour, label=label)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(color="#eee")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7)  # beside the data, never over it
    if note:
        ax.text(0.02, 0.95, note, transform=ax.transAxes, va="top", color="#b00")


def figure(rows: list[list[dict]]) -> str:
    """An SVG of panels in rows and columns."""
    cols = max(len(r) for r in rows)
    fig, axes = plt.subplots(len(rows), cols, squeeze=False,
                             figsize=(cols * PANEL_SIZE[0], len(rows) * PANEL_SIZE[1]), layout="constrained")
    for r, row in enumerate(rows):
        for c, p in enumerate(row):
            panel(axes[r][c], **p)
    out = io.StringIO()
    fig.savefig(out, format="svg", metadata={"Date": None})
    plt.close(fig)
    return out.getvalue()


def series(run: dict, names: tuple, key: str = "q", offset: int = 0) -> list:
    """The time series of `run[key]` from column `offset` on, one per name, each in the colour of
    its column (so a coordinate keeps its colour from plot to plot)."""
    return [(n, f"C{offset + i}", run["t"], [v[offset + i] for v in run[key]]) for i, n in enumerate(names)]


# ------------------------------------------------------------------ the page

def fmt(v: float, digits: int = 4) -> str:
    if v == 0:
        return "0"
    if abs(v) < 10 ** -(digits - 1) or abs(v) >= 1e5:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 1 else f"{v:.{digits - 1}f}"


def eig_text(eigs: list, digits: int = 4) -> str:
    """Eigenvalues as `a`, `b +- c i`, with their multiplicities."""
    terms, seen = [], []
    for re, im in eigs:
        # Rounded first: a real eigenvalue that rounding split into a pair
        # `+- 1e-17 i` counts twice, as the real value it is.
        key = (round(re, 6) + 0.0, round(im, 6) + 0.0)
        if key[1] < 0:
            continue
        for entry in seen:
            if entry[0] == key:
                entry[1] += 1
                break
        else:
            seen.append([key, 1])
    for (re, im), n in seen:
        t = fmt(re, digits) if im == 0 else f"{fmt(re, digits)} ± {fmt(im, digits)}i"
        terms.append(t + (f" (×{n})" if n > 1 else ""))
    return ", ".join(terms)


#: Gains below this fraction of the largest are the Riccati solve's rounding, shown as 0.
GAIN_ROUNDING = 1e-12


def gain_table(k: list) -> list[str]:
    head = "| wheel | psi_x | psi_y | psi_z | psi_x_dot | psi_y_dot | psi_z_dot |"
    lines = [head, "| --- " * 7 + "|"]
    floor = GAIN_ROUNDING * max(abs(v) for row in k for v in row)
    for i, row in enumerate(k):
        lines.append(f"| {i + 1} | " + " | ".join(fmt(v if abs(v) > floor else 0.0, 4) for v in row) + " |")
    return lines


def outcome(run: dict) -> str:
    if run["outcome"] == "fell":
        return f"**falls** after {run['fell_at']:.2f} s"
    if run["outcome"] != "completed":
        return run["outcome_text"]
    if run["settled_at"] is None:
        return "stays up, angles not settled"
    return f"settles in {run['settled_at']:.1f} s"


def final_speed(run: dict) -> float:
    (t1, q1), (t0, q0) = (run["t"][-1], run["q"][-1]), (run["t"][-2], run["q"][-2])
    return math.hypot(q1[0] - q0[0], q1[1] - q0[1]) / (t1 - t0)


def run_row(name: str, pair: dict) -> str:
    cells = [name]
    for m, _ in MODELS:
        r = pair[m]
        cells.append(outcome(r))
        cells.append(f"{r['peak_torque']:.2f}")
        drift = "—" if r["outcome"] != "completed" else f"{math.hypot(*r['final_position']):.3g} m, {final_speed(r):.2g} m/s"
        cells.append(drift)
    return "| " + " | ".join(cells) + " |"


def at(run: dict, t: float) -> list:
    """The state sample of `run` nearest to time t."""
    i = min(range(len(run["t"])), key=lambda k: abs(run["t"][k] - t))
    return run["q"][i]


def max_re(eigs: list) -> float:
    return max(e[0] for e in eigs)


def plots(d: dict) -> dict[Path, str]:
    """The SVG files, by path."""
    files = {}
    s = d["settings"]
    for i, test in enumerate(d["torque_tests"]):
        tau = ", ".join(f"{v:g}" for v in test["tau"])
        row = []
        for m, label in MODELS:
            r = test[m]
            note = f"tilt past {s['max_tilt_deg']:g} deg at {r['fell_at']:.2f} s" if r["fell_at"] else None
            row.append(dict(title=f"{label}: tau = ({tau}) N m", series=series(r, COORDS), xlabel="t (s)",
                            ylabel="m, rad", note=note))
        files[PLOTS / f"torque-test-{i + 1}.svg"] = figure([row])
    for name, title, pair in closed_loops(d):
        angles, ball, torques = [], [], []
        for m, label in MODELS:
            r = pair[m]
            wheels = tuple(f"tau_{k + 1}" for k in range(len(r["tau"][0])))
            note = f"fell at {r['fell_at']:.2f} s" if r["fell_at"] else None
            angles.append(dict(title=f"{title}: {label}", series=series(r, COORDS[2:], offset=2), xlabel="t (s)",
                               ylabel="rad", note=note))
            ball.append(dict(title=f"ball position, {label}", series=series(r, COORDS[:2]), xlabel="t (s)",
                             ylabel="m", note=None))
            torques.append(dict(title=f"wheel torques, {label}", series=series(r, wheels, key="tau"),
                                xlabel="t (s)", ylabel="N m", note=None))
        files[PLOTS / f"closed-loop-{name}.svg"] = figure([angles, ball, torques])
    return files


def closed_loops(d: dict) -> list[tuple[str, str, dict]]:
    """The plotted closed-loop runs: (file name, title, runs on both models)."""
    return [("pid", "thesis PID (Kp = Ki = Kd = 5)", d["pid"]),
            ("lqr", f"thesis-model LQR gain ({d['lqr'][0]['weights']})", d["lqr_runs"][0]["thesis_gain"]),
            ("lqr-fast", f"thesis-model LQR gain ({d['lqr'][1]['weights']})", d["lqr_runs"][1]["thesis_gain"])]


#: The verdict on the thesis's PID gains, when they balance the physical robot.
PID_WORKS = Template("""\
- **Its PID gains happen to work.** K = 5 with the unit wheel mixing balances the physical robot
  too: it $on_physical with a peak of $peak N m. On the thesis model it $on_thesis,
  close to the thesis's "about 30 s", but with overshoot where the thesis reports none: psi_y
  swings back to $overshoot of its initial tilt (the thesis's PID diagram, figures 9 and 10, is
  not in its text, so its loop may differ from this one in detail). The gains work on the
  physical robot because the proportional loop's torque per radian exceeds the physical gravity
  slope. That is luck, not design: the tilt needs K_p above $kp_min N m/rad, a factor of
  $margin below the thesis's 5, and nothing in the thesis's model could have shown that margin:
  its gravity slope is zero.""")
#: The verdict on the thesis's PID gains, when they do not.
PID_FAILS = Template("""\
- **Its PID gains do not carry over.** K = 5 with the unit wheel mixing does not balance the
  physical robot: it $on_physical; on the thesis model it $on_thesis.""")


def page(d: dict) -> str:
    """The Markdown page: the template filled with the numbers and verdicts of `d`."""
    s = d["settings"]
    up = d["upright"]
    ta, pa = up["thesis"]["inertia"], up["physical"]["inertia"]
    tb, pb = up["thesis"]["input"], up["physical"]["input"]
    base_lqr = d["lqr"][0]
    base_runs = d["lqr_runs"][0]
    pid = d["pid"]
    pid_t, pid_p = pid["thesis"], pid["physical"]
    own_p = base_runs["physical_gain"]["physical"]
    tt = d["torque_tests"]
    early = 0.1
    tilt_ratio = at(tt[0]["physical"], early)[3] / at(tt[0]["thesis"], early)[3]
    head_ratio = at(tt[1]["physical"], early)[4] / at(tt[1]["thesis"], early)[4]
    rate = max_re(d["open_loop_eigenvalues"]["physical"])
    unstable = [x["weights"] for x in d["lqr"] if max_re(x["closed_loop_eigenvalues"]["thesis_gain_on_physical"]) > 0]
    pid_values = dict(on_physical=outcome(pid_p), on_thesis=outcome(pid_t), peak=f"{pid_p['peak_torque']:.2f}")
    if pid_p["outcome"] == "completed":
        kp_min = d["physical_tilt_loop"]["kp_min"]
        overshoot = max(v[3] for v in pid_t["q"]) / abs(pid_t["q"][0][3])
        pid_verdict = PID_WORKS.substitute(pid_values, overshoot=f"{overshoot:.0%}", kp_min=f"{kp_min:.2f}",
                                           margin=f"{5 / kp_min:.1f}")
    else:
        pid_verdict = PID_FAILS.substitute(pid_values)
    gain_tables = []
    for m, label in MODELS:
        gain_tables += [f"Designed on the {label}:", "", *gain_table(base_lqr["gain"][m]), ""]
    closed_loop_rows = []
    for design in d["lqr"]:
        e = design["closed_loop_eigenvalues"]
        closed_loop_rows.append(f"| {design['weights']} | {eig_text(e['thesis_gain_on_thesis'], 3)} | "
                                f"{eig_text(e['thesis_gain_on_physical'], 3)} | "
                                f"{eig_text(e['physical_gain_on_physical'], 3)} |")
    run_rows = [run_row("thesis PID, K = 5", pid)]
    run_rows += [run_row(f"LQR designed on the thesis model, {r['weights']}", r["thesis_gain"]) for r in d["lqr_runs"]]
    run_rows += [run_row(f"LQR designed on the physical model, {r['weights']}", r["physical_gain"])
                 for r in d["lqr_runs"]]
    torque_figures = []
    for i, test in enumerate(tt):
        tau = ", ".join(f"{v:g}" for v in test["tau"])
        torque_figures.append(f"![torques ({tau}) on both models](thesis-comparison/torque-test-{i + 1}.svg)")
    values = dict(
        heading_lever=f"{d['thesis_q1_levers']['heading']:.4f}",
        thesis_ball_inertia=fmt(ta[0][0]), physical_ball_inertia=fmt(pa[0][0]),
        thesis_coupling=fmt(ta[0][3]), physical_coupling=fmt(pa[0][3]),
        thesis_tilt_inertia=fmt(ta[2][2]), physical_tilt_inertia=fmt(pa[2][2]),
        thesis_heading_inertia=fmt(ta[4][4]), physical_heading_inertia=fmt(pa[4][4]),
        thesis_gravity=fmt(up["thesis"]["gravity_stiffness"]), physical_gravity=fmt(up["physical"]["gravity_stiffness"]),
        thesis_wheel1_psi_y=fmt(tb[3][0]), physical_wheel1_psi_y=fmt(pb[3][0]),
        thesis_wheel1_x=fmt(tb[0][0]), physical_wheel1_x=fmt(pb[0][0]),
        thesis_wheel_psi_z=fmt(tb[4][0]), physical_wheel_psi_z=fmt(pb[4][0]),
        open_loop_rows="\n".join(f"| {label} | {eig_text(d['open_loop_eigenvalues'][m])} |" for m, label in MODELS),
        gain_tables="\n".join(gain_tables).rstrip("\n"),
        closed_loop_rows="\n".join(closed_loop_rows),
        unstable_weights=" and ".join(unstable) if unstable else "none of the weightings",
        duration=f"{s['closed_loop_duration']:g}", rate=f"{1 / s['dt']:g}", max_tilt=f"{s['max_tilt_deg']:g}",
        settled_below=f"{s['settled_below']:g}",
        run_rows="\n".join(run_rows),
        lever=f"{ta[0][3] / ta[0][0]:.3f}",
        closed_loop_figures="\n\n".join(f"![{title} on both models](thesis-comparison/closed-loop-{name}.svg)"
                                        for name, title, _ in closed_loops(d)),
        torque_duration=f"{s['torque_test_duration']:g}",
        torque_figures="\n\n".join(torque_figures),
        early=f"{early:g}", tilt_ratio=f"{tilt_ratio:.0f}", heading_ratio=f"{head_ratio:.0f}",
        growth_rate=f"{rate:.2f}", doubling_time=f"{math.log(2) / rate:.2f}",
        first_fall=f"{min(t['physical']['fell_at'] or math.inf for t in tt):.2f}",
        pid_verdict=pid_verdict,
        lqr_on_thesis=outcome(base_runs["thesis_gain"]["thesis"]),
        lqr_on_physical=outcome(base_runs["thesis_gain"]["physical"]),
        own_tilt_gain=f"{base_lqr['gain']['physical'][0][1]:.3g}",
        thesis_tilt_gain=f"{base_lqr['gain']['thesis'][0][1]:.3g}",
        own_outcome=outcome(own_p), own_peak=f"{own_p['peak_torque']:.2f}",
    )
    return Template(TEMPLATE.read_text()).substitute(values)


def build(d: dict) -> dict[Path, str]:
    """Every file the report makes, by path relative to the repository root."""
    return {**plots(d), DOC: page(d)}


def main(argv=None) -> int:
    return generated_files.main(__doc__, lambda: build(run_example()).items(), root=ROOT, name="thesis-report",
                                regenerate="scripts/thesis-report", argv=argv)


if __name__ == "__main__":
    sys.exit(main())
