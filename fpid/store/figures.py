"""Run figures: responses, control input, convergence, membership functions, fuzzy surfaces."""

import hashlib
import io
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fpid.model.fuzzy import OUTPUTS, TERMS, infer, membership  # noqa: E402
from fpid.paper import PAPER  # noqa: E402
from fpid.store.captions import LABELS, Captions  # noqa: E402
from fpid.store.files import RunWriteError, atomic_path  # noqa: E402

STYLES = ({"ls": "-", "lw": 1.6}, {"ls": "--", "lw": 1.4}, {"ls": "-.", "lw": 1.3}, {"ls": ":", "lw": 1.8})


def png(figure, tight: bool = True) -> bytes:
    """A figure rendered as PNG bytes and closed; tight: cropped to its contents (one more draw), else its layout."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, bbox_inches="tight" if tight else None)
    plt.close(figure)
    return buffer.getvalue()


def write_png(data: bytes, path: Path) -> None:
    """PNG bytes into path, atomically."""
    with atomic_path(path) as temporary:
        Path(temporary).write_bytes(data)


def save(figure, path: Path, tight: bool = True) -> None:
    """Save a figure as PNG atomically and close it."""
    write_png(png(figure, tight), path)


def traces_figure(traces: dict[str, pd.DataFrame], captions: Captions):
    """Depth of each controller against time (each its own line style, so none hides another), with the command."""
    figure, axis = plt.subplots(figsize=(7, 4), layout="constrained")
    for index, (name, frame) in enumerate(traces.items()):
        axis.plot(frame.t, frame.z, label=captions.labels.get(name, name), **STYLES[index % len(STYLES)])
    first = next(iter(traces.values()))
    axis.plot(first.t, first.r, color="k", ls=(0, (4, 3)), lw=0.8, label="step command (what ITAE, Ts, OS measure)"
              if captions.shaped is not None else "command")
    if captions.shaped is not None:
        axis.plot(first.t, captions.shaped, color="0.45", lw=1.0, label=captions.shaped_label)
    axis.set(xlabel="t (s)", ylabel="depth z (m)", title="Depth step response")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return figure


def convergence_figure(history: pd.DataFrame, captions: Captions):
    """The convergence measure against closed-loop evaluations: best J so far, or the front's hypervolume."""
    figure, axis = plt.subplots(figsize=(7, 4), layout="constrained")
    values = history[captions.measure].to_numpy()
    curve = np.maximum.accumulate(values) if captions.measure == "hypervolume" else np.minimum.accumulate(values)
    axis.plot(np.arange(1, curve.size + 1), curve, lw=1.2)
    name = str(history.optimizer.iloc[0]) if "optimizer" in history and len(history) else "not tuned"
    if not len(history):
        axis.text(0.5, 0.5, "nothing tuned (optimizer.budget = 0): the given controller was evaluated",
                  transform=axis.transAxes, ha="center", va="center")
    axis.set(xlabel="closed-loop evaluations", ylabel=captions.measure_label)
    axis.set_title(f"Convergence ({name}): {captions.measure_title}", fontsize=10)
    axis.grid(alpha=0.3)
    return figure


def membership_figure():
    """The seven triangular sets on the normalised universe."""
    x = np.linspace(-3, 3, 601)
    degrees = membership(x)
    figure, axis = plt.subplots(figsize=(7, 3))
    for index, term in enumerate(TERMS):
        axis.plot(x, degrees[:, index], label=term)
    axis.set(xlabel="normalised e, ec, dK", ylabel="membership", title="Membership functions")
    axis.legend(ncol=7, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25))
    return figure


def surfaces_figure():
    """The three control surfaces dKp, dKi, dKd over (e, ec)."""
    grid = np.linspace(-3, 3, 61)
    e, ec = np.meshgrid(grid, grid, indexing="ij")
    values = infer(e, ec)
    figure = plt.figure(figsize=(14, 4.5))
    for index, name in enumerate(OUTPUTS):
        axis = figure.add_subplot(1, 3, index + 1, projection="3d")
        axis.plot_surface(e, ec, values[..., index], cmap="viridis", linewidth=0)
        axis.set(xlabel="e", ylabel="ec", zlabel=name, title=f"{name}(e, ec)")
    return figure


def control_figure(traces: dict[str, pd.DataFrame], u_max: float, captions: Captions):
    """Rudder command over the whole run and around the first command change, with the limits +-u_max."""
    figure, (whole, zoom) = plt.subplots(1, 2, figsize=(13, 4), gridspec_kw={"width_ratios": [3, 2]},
                                         layout="constrained")
    first = next(iter(traces.values()))
    changes = np.flatnonzero(np.diff(first.r.to_numpy(), prepend=0.0))
    start = float(first.t.iloc[changes[0]]) if changes.size else 0.0
    for axis in (whole, zoom):
        for index, (name, frame) in enumerate(traces.items()):
            axis.plot(frame.t, frame.u, label=captions.labels.get(name, name), **STYLES[index % len(STYLES)])
        for limit in (u_max, -u_max):
            axis.axhline(limit, color="k", ls="--", lw=0.8)
        axis.set(xlabel="t (s)", ylabel="rudder command u (rudder units)")
        axis.grid(alpha=0.3)
    zoom.set_xlim(max(0.0, start - 0.05), start + 1.5)
    whole.set_title(f"Control input (dashed: the limits ±{u_max:g})")
    zoom.set_title(f"The first 1.5 s after the command change at t = {start:g} s")
    whole.legend(fontsize=8)
    return figure


FUZZY_FIGURES = {"membership.png": membership_figure, "surfaces.png": surfaces_figure}


def figure_cache() -> Path | None:
    """Where the fuzzy layer's figures are kept: a folder per version of the code and matplotlib that draw them."""
    import fpid.model.fuzzy

    drawn_by = Path(fpid.model.fuzzy.__file__).read_bytes() + Path(__file__).read_bytes()
    key = hashlib.sha256(drawn_by + matplotlib.__version__.encode()).hexdigest()[:16]
    try:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    except RuntimeError:  # no home directory to be found: no cache
        return None
    return root / "fpid" / "figures" / key


def fuzzy_layer_png() -> dict[str, bytes]:
    """Membership functions and correction surfaces as PNG, drawn once (0.8 s) and then read from `figure_cache()`."""
    # no run changes them; an unwritable cache only means drawing them every time
    folder = figure_cache()
    if folder is not None:
        try:
            return {name: (folder / name).read_bytes() for name in FUZZY_FIGURES}
        except OSError:  # not drawn yet
            pass
    rendered = {name: png(draw()) for name, draw in FUZZY_FIGURES.items()}
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            for name, data in rendered.items():
                write_png(data, folder / name)
        except (OSError, RunWriteError):
            pass
    return rendered


def write_figures(directory: Path, traces: dict[str, pd.DataFrame], history: pd.DataFrame, u_max: float,
                  captions: Captions, rendered: dict[str, bytes] | None = None) -> None:
    """All run figures into directory/figures/ (the fuzzy layer's from `rendered` when given)."""
    folder = Path(directory) / "figures"
    # laid out by matplotlib's constrained layout, so each is drawn once (a tight crop draws it twice)
    save(traces_figure(traces, captions), folder / "step_response.png", False)
    save(control_figure(traces, u_max, captions), folder / "control_input.png", False)
    save(convergence_figure(history, captions), folder / "convergence.png", False)
    for name, data in (rendered or fuzzy_layer_png()).items():
        write_png(data, folder / name)


SYMBOLS = {"ITAE": "m s²", "Ts": "s", "OS": "", "Eu": "rudder units² s", "Sr": "", "TV": "rudder units"}


def metric_text(name: str, value: float) -> str:
    """A metric's value with its unit, e.g. 'ITAE 0.151 m s²' (OS and Sr are fractions)."""
    return f"{name} {value:.4g} {SYMBOLS[name]}".rstrip()


UNITS = {"ITAE": "ITAE (m s²)", "Ts": "Ts (s)", "OS": "OS (fraction of the step)", "Eu": "Eu (rudder units² s)",
         "Sr": "Sr (fraction of samples)", "TV": "TV, rudder travel (rudder units)"}
PAPER_POINTS = {f"paper {LABELS[name]}": PAPER[name] for name in ("fuzzy_pid", "pso_fuzzy_pid")}  # its table's rows


def pareto_figure(front: pd.DataFrame, evaluated: pd.DataFrame, baseline: dict, eq7: pd.Series, objectives,
                  box: float = 1.5):
    """The front, feasible evaluations, baseline, eq. 7 optimum and the paper's points, up to box x the baseline."""
    pairs = [(objectives[i], objectives[j]) for i in range(len(objectives)) for j in range(i + 1, len(objectives))]
    figure, axes = plt.subplots(1, len(pairs), figsize=(6.5 * len(pairs), 4.8), squeeze=False)
    for axis, (x, y) in zip(axes[0], pairs):
        axis.scatter(evaluated[x], evaluated[y], s=5, color="0.8", label="feasible evaluations")
        style = "o-" if len(objectives) == 2 else "o"
        axis.plot(front[x], front[y], style, ms=3.5, lw=1, label=f"front ({len(front)})")
        axis.scatter([baseline[x]], [baseline[y]], marker="*", s=160, color="k", zorder=5, label="baseline fuzzy PID")
        axis.scatter([eq7[x]], [eq7[y]], marker="D", s=60, color="tab:red", zorder=5, label="eq. 7 optimum (PSO)")
        if (x, y) == ("ITAE", "Eu"):
            for (label, point), marker in zip(PAPER_POINTS.items(), ("s", "^")):
                axis.scatter([point["ITAE"]], [point["Eu"]], marker=marker, s=60, facecolor="none",
                             edgecolor="tab:green", zorder=5, label=label)
        axis.set(xlabel=UNITS[x], ylabel=UNITS[y], xlim=(0, box * baseline[x]), ylim=(0, box * baseline[y]))
        axis.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title(f"Feasible Pareto front (OS, Sr within limits), up to {box:g} x the baseline")
    figure.tight_layout()
    return figure


def front_steps_figure(traces: dict[str, pd.DataFrame]):
    """Depth and rudder command of a few front points."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, frame in traces.items():
        top.plot(frame.t, frame.z, lw=1.1, label=label)
        bottom.plot(frame.t, frame.u, lw=0.9, label=label)
    first = next(iter(traces.values()))
    top.plot(first.t, first.r, "k--", lw=0.8, label="command")
    top.set(ylabel="depth z (m)", title="Step responses of five points along the front")
    bottom.set(xlabel="t (s)", ylabel="rudder command u (rudder units)")
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
    top.legend(fontsize=7)
    figure.tight_layout()
    return figure
