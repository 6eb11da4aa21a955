"""The report's figures (matplotlib, Agg backend, PNG bytes); core: no rclpy.

One function per figure; each takes the metrics' input (``glider_metrics.metrics.MissionSeries``)
or plain arrays, draws on a fresh ``matplotlib.figure.Figure`` (never pyplot, so no GUI
backend is ever selected and nothing is kept between calls) and :func:`png_bytes` renders
it with the Agg canvas.

Figures of one run (:func:`run_figures`), after the paper (Lu et al. 2026):

* ``trajectories``      Figure 9a: XY paths over the current field, the silent zones, the vortices
* ``longitudinal``      Figure 9b: along-track distance of each follower from the leader
* ``lateral``           Figure 9c: cross-track distance of each follower from the leader
* ``energy``            Figure 9d: energy per glider (cumulative, and per time bin)
* ``current_field``     Figure 6: the current field at the start of the mission
* ``leader_timeline``   the leader over time and every glider's controller mode
* ``comms_drops``       every dropped message, one row per directed link, coloured by reason

and of a sweep: :func:`sensitivity_figure` (Figure 5), :func:`over_time_figure` (Figure 9 for
several controllers side by side), :func:`paired_figure` (glider_eval.paired's differences).

Glider labels are the ROS ids (``glider k`` is ``/glider_k``, index k - 1, the paper's
"Glider k-1"). Lines are decimated for drawing (at most ``MAX_LINE_POINTS`` samples per
line); every statistic is computed by ``glider_metrics.metrics`` on the full series.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence

import numpy as np

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Patch, Polygon

from glider_metrics import metrics

__all__ = [
    "MAX_LINE_POINTS",
    "RUN_FIGURES",
    "comms_drops_figure",
    "current_field_figure",
    "energy_figure",
    "leader_timeline_figure",
    "over_time_figure",
    "paired_figure",
    "png_bytes",
    "relative_distance_figure",
    "run_figures",
    "sensitivity_figure",
    "trajectories_figure",
]

#: How the controllers are named in titles and labels.
CONTROLLER_LABELS = {"enhanced_dmpc": "DMPC", "conventional_mpc": "conventional MPC", "adrc": "ADRC"}
#: Largest number of samples drawn per line (decimation for drawing only).
MAX_LINE_POINTS = 2000
#: Names and captions of :func:`run_figures`, in report order.
RUN_FIGURES = {
    "trajectories": "XY trajectories over the depth-mean current speed at the start of the mission, "
                    "with the silent zones and the vortex cores (paper Figure 9a)",
    "longitudinal": "Longitudinal (along-track) distance of each glider from the leader (paper Figure 9b)",
    "lateral": "Lateral (cross-track) distance of each glider from the leader (paper Figure 9c)",
    "energy": "Energy drawn by each glider: cumulative, and per time bin (paper Figure 9d)",
    "current_field": "The current field at the start of the mission, at the surface and at half the dive "
                     "depth (paper Figure 6)",
    "leader_timeline": "The formation leader over time and each glider's controller mode",
    "comms_drops": "Every dropped message, one row per directed link, coloured by reason",
}

_DPI = 100
_MODE_COLOURS = ("#9e9e9e", "#2e7d32", "#c62828", "#ef6c00")  # DORMANT, ACTIVE, FALLBACK, TRANSITION
_MODE_NAMES = ("dormant", "active", "fallback", "transition")
_REASON_COLOURS = {1: "#6a1b9a", 2: "#1565c0", 3: "#f9a825", 4: "#c62828"}
_KIND_NAMES = ("trajectory", "announcement", "report")


def png_bytes(fig: Figure) -> bytes:
    """Render a figure to PNG with the Agg canvas.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    bytes
        The PNG file (starts with the PNG signature).
    """
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    return buf.getvalue()


def _stride(count: int, max_points: int = MAX_LINE_POINTS) -> int:
    return max(1, int(math.ceil(count / max_points)))


def _hours(t_s: np.ndarray) -> np.ndarray:
    return np.asarray(t_s, dtype=float) / 3600.0


def _glider_colours(n: int) -> list:
    cmap = matplotlib.colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _zone_intervals_h(series: metrics.MissionSeries) -> list[tuple[float, float]]:
    """Time intervals (h) during which at least one glider is inside a silent zone."""
    any_in = series.in_silent_zone.any(axis=1)
    if not any_in.any():
        return []
    t_h = _hours(series.t_s)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], any_in.astype(np.int8), [0]])))
    dt_h = series.dt_s / 3600.0
    return [(float(t_h[a]), float(t_h[b - 1] + dt_h)) for a, b in zip(edges[::2], edges[1::2])]


def _switch_times_h(series: metrics.MissionSeries) -> np.ndarray:
    ks = np.flatnonzero(np.diff(series.leader_index) != 0) + 1
    return _hours(series.t_s[ks])


def _time_decorations(ax, series: metrics.MissionSeries) -> None:
    """Silent-zone intervals shaded, leader switches as dashed lines, legend entries for both."""
    for i, (a, b) in enumerate(_zone_intervals_h(series)):
        ax.axvspan(a, b, color="#b0bec5", alpha=0.35, lw=0, label="a glider in a silent zone" if i == 0 else None)
    for i, t in enumerate(_switch_times_h(series)):
        ax.axvline(t, color="k", ls="--", lw=0.8, label="leader switch" if i == 0 else None)


def _domain_extent(scenario, series: metrics.MissionSeries | None = None, margin_m: float = 200.0):
    d = scenario.domain
    x0, x1, y0, y1 = d.x_min_m, d.x_max_m, d.y_min_m, d.y_max_m
    if series is not None:
        p = series.positions_m
        x0, x1 = min(x0, float(p[..., 0].min()) - margin_m), max(x1, float(p[..., 0].max()) + margin_m)
        y0, y1 = min(y0, float(p[..., 1].min()) - margin_m), max(y1, float(p[..., 1].max()) + margin_m)
    return x0, x1, y0, y1


def _current_on_grid(scenario, extent, t_s: float, depths_m: Sequence[float], nx: int = 120, ny: int = 48):
    """Mean over ``depths_m`` of the current on a regular grid.

    Returns
    -------
    xs : ndarray, shape (nx,)  east (m)
    ys : ndarray, shape (ny,)  north (m)
    u, v : ndarray, shape (ny, nx)  east and north components (m/s)
    """
    field = scenario.current_field()
    x0, x1, y0, y1 = extent
    xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
    gx, gy = np.meshgrid(xs, ys)
    u = np.zeros_like(gx)
    v = np.zeros_like(gx)
    for depth in depths_m:
        vel = field.velocity_reference(gx, gy, np.full_like(gx, float(depth)), float(t_s))
        u += vel[..., 0]
        v += vel[..., 1]
    return xs, ys, u / len(depths_m), v / len(depths_m)


def _draw_zones_and_vortices(ax, scenario, extent, t_s: float) -> None:
    # The outlines and centres are glider_viz.scene's, the primitives of /viz/scene: the report
    # and Foxglove draw the same zones at the same places (a zone is cut at the domain in both).
    from glider_viz import scene

    for i, outline in enumerate(scene.zone_outlines(scenario)):
        ax.add_patch(Polygon(outline.points[:, :2], closed=True, facecolor="#ffffff", alpha=0.35,
                             edgecolor="#37474f", hatch="//", lw=1.0, clip_on=True,
                             label="silent zone" if i == 0 else None))
    field = scenario.current_field()
    centres = scene.vortex_centres(field, t_s)
    if centres is None:
        return
    for i, (vortex, centre) in enumerate(zip(field.vortices, centres.points)):
        cx, cy = float(centre[0]), float(centre[1])
        ax.add_patch(Circle((cx, cy), _vortex_peak_radius_m(vortex), fill=False, edgecolor="#212121", ls=":", lw=1.2,
                            label="vortex (peak-speed radius)" if i == 0 else None))
        ax.plot([cx], [cy], marker="x", color="#212121", ms=5)


def _draw_final_slots(ax, scenario, series: metrics.MissionSeries) -> None:
    """The formation slots at the end of the mission, relative to the last leader (as /viz/scene's
    ``formation_slots`` and the formation error of docs/metrics.md place them)."""
    from glider_viz import scene

    leader = int(series.leader_index[-1])
    x, y = (float(v) for v in series.positions_m[-1, leader])
    slots = scene.formation_slots(scenario, scene.GliderView(leader + 1, x, y, 0.0, 0.0, 0.0))
    if slots is not None:
        ax.plot(slots.points[:, 0], slots.points[:, 1], "D", mfc="none", mec="#6a1b9a", ms=6, mew=1.2,
                label="formation slots at the end")


def _vortex_peak_radius_m(vortex) -> float:
    """Radius of the largest tangential speed of a Lamb-Oseen vortex, 1.1209 r_c (m)."""
    from ocean_env.current_field import LAMB_OSEEN_PEAK_RADIUS_FACTOR

    return float(LAMB_OSEEN_PEAK_RADIUS_FACTOR * vortex.core_radius_m)


def _speed_background(fig, ax, scenario, extent, t_s: float, depths_m: Sequence[float], label: str):
    xs, ys, u, v = _current_on_grid(scenario, extent, t_s, depths_m)
    speed = np.hypot(u, v)
    mesh = ax.pcolormesh(xs, ys, speed, cmap="Blues", shading="auto", alpha=0.8, rasterized=True)
    fig.colorbar(mesh, ax=ax, label=label, fraction=0.03, pad=0.01)
    ax.streamplot(xs, ys, u, v, color="#546e7a", density=1.0, linewidth=0.5, arrowsize=0.6)
    return speed


def trajectories_figure(series: metrics.MissionSeries, scenario, title: str = "") -> Figure:
    """Paper Figure 9a: every glider's XY path over the current field.

    Parameters
    ----------
    series : MissionSeries
        Positions (T, N, 2) m ENU, leader (T,).
    scenario : ocean_env.scenario.Scenario
        The scenario as run (domain, current field, silent zones, dive depth).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Background: speed of the current averaged over five depths from the surface to the
        dive depth at the start of the mission (m/s) with its streamlines; silent zones
        hatched; vortex centres (x) and peak-speed circles; paths with start (o) and end (s)
        markers; leader switches (*) on the new leader's path.
    """
    fig = Figure(figsize=(11, 4.6))
    ax = fig.add_subplot()
    extent = _domain_extent(scenario, series)
    t0 = float(series.t_s[0])
    depths = np.linspace(0.0, float(scenario.glider.dive_depth_m), 5)
    _speed_background(fig, ax, scenario, extent, t0, depths, "depth-mean current speed / (m/s)")
    _draw_zones_and_vortices(ax, scenario, extent, t0)
    step = _stride(series.step_count)
    colours = _glider_colours(series.glider_count)
    p = series.positions_m
    for i in range(series.glider_count):
        ax.plot(p[::step, i, 0], p[::step, i, 1], color=colours[i], lw=1.4, label=f"glider {i + 1}")
        ax.plot(p[0, i, 0], p[0, i, 1], "o", color=colours[i], ms=5)
        ax.plot(p[-1, i, 0], p[-1, i, 1], "s", color=colours[i], ms=5)
    ks = np.flatnonzero(np.diff(series.leader_index) != 0) + 1
    for j, k in enumerate(ks):
        leader = int(series.leader_index[k])
        ax.plot(p[k, leader, 0], p[k, leader, 1], "*", color="gold", mec="k", ms=13,
                label="leader switch (new leader)" if j == 0 else None)
    if series.glider_count == scenario.formation.glider_count:
        _draw_final_slots(ax, scenario, series)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east x / m")
    ax.set_ylabel("north y / m")
    ax.set_title(title or "Formation trajectories")
    ax.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.85)
    fig.tight_layout()
    return fig


def relative_distance_figure(series: metrics.MissionSeries, which: str, title: str = "") -> Figure:
    """Paper Figure 9b / 9c: distance of each glider from the leader in the track frame.

    Parameters
    ----------
    series : MissionSeries
    which : {'longitudinal', 'lateral'}
        Along-track (positive forward) or cross-track (positive left) distance,
        ``metrics.longitudinal_distance_m`` / ``metrics.lateral_distance_m``, (T, N) m.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One line per glider (0 while it is the leader), silent-zone intervals shaded,
        leader switches dashed.
    """
    if which == "longitudinal":
        values, label = metrics.longitudinal_distance_m(series), "longitudinal distance from the leader / m"
    elif which == "lateral":
        values, label = metrics.lateral_distance_m(series), "lateral distance from the leader / m"
    else:
        raise ValueError(f"which = {which!r}: allowed 'longitudinal', 'lateral'")
    fig = Figure(figsize=(10, 3.8))
    ax = fig.add_subplot()
    t_h = _hours(series.t_s)
    step = _stride(series.step_count)
    colours = _glider_colours(series.glider_count)
    for i in range(series.glider_count):
        ax.plot(t_h[::step], values[::step, i], color=colours[i], lw=1.2, label=f"glider {i + 1}")
    _time_decorations(ax, series)
    ax.axhline(0.0, color="#424242", lw=0.5)
    ax.set_xlabel("mission time / h")
    ax.set_ylabel(label)
    ax.set_xlim(t_h[0], t_h[-1] if t_h[-1] > t_h[0] else t_h[0] + series.dt_s / 3600.0)
    ax.grid(alpha=0.3)
    ax.set_title(title or label.split(" from")[0].capitalize())
    ax.legend(loc="best", fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def _energy_bin_s(duration_s: float, dt_s: float) -> float:
    """1 h bins for a mission of 5 h or more, else a tenth of the mission (at least one step)."""
    if duration_s >= 5 * 3600.0:
        return 3600.0
    return max(dt_s, dt_s * round(duration_s / 10.0 / dt_s)) if duration_s > 0 else dt_s


def energy_figure(series: metrics.MissionSeries, title: str = "") -> Figure:
    """Paper Figure 9d: energy drawn by each glider.

    Parameters
    ----------
    series : MissionSeries
        energy_j (T, N), J since the start.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Top: cumulative energy (kJ) per glider. Bottom: energy drawn per time bin divided by
        the bin length (kJ/h; 1 h bins for missions of 5 h or more, else a tenth of the
        mission), as steps.
    """
    fig = Figure(figsize=(10, 5.6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t_h = _hours(series.t_s)
    step = _stride(series.step_count)
    colours = _glider_colours(series.glider_count)
    e_kj = (series.energy_j - series.energy_j[0]) / 1000.0
    duration = float(series.t_s[-1] - series.t_s[0])
    bin_s = _energy_bin_s(duration, series.dt_s)
    edges = np.arange(series.t_s[0], series.t_s[-1] + 0.5 * series.dt_s, bin_s)
    if edges[-1] < series.t_s[-1] - 1e-9:
        edges = np.append(edges, series.t_s[-1])
    if edges.size < 2:
        edges = np.array([series.t_s[0], series.t_s[0] + series.dt_s])
    for i in range(series.glider_count):
        ax1.plot(t_h[::step], e_kj[::step, i], color=colours[i], lw=1.2, label=f"glider {i + 1}")
        at_edges = np.interp(edges, series.t_s, e_kj[:, i])
        rate = np.diff(at_edges) / (np.diff(edges) / 3600.0)
        ax2.step(_hours(edges), np.append(rate, rate[-1]), where="post", color=colours[i], lw=1.2)
    for ax in (ax1, ax2):
        _time_decorations(ax, series)
        ax.grid(alpha=0.3)
    ax1.set_ylabel("energy drawn / kJ")
    ax2.set_ylabel(f"mean power over {bin_s / 3600.0:.3g} h bins / (kJ/h)", fontsize=9)
    ax2.set_xlabel("mission time / h")
    ax1.set_title(title or "Energy per glider")
    ax1.legend(loc="upper left", fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def current_field_figure(scenario, t_s: float | None = None, title: str = "") -> Figure:
    """Paper Figure 6: the current field over the mission domain.

    Parameters
    ----------
    scenario : ocean_env.scenario.Scenario
    t_s : float, optional
        Mission time (s); default the scenario's start time.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Two panels (surface; half the dive depth): speed (m/s) as colour, streamlines,
        silent zones hatched, vortex centres and peak-speed circles.
    """
    t = float(scenario.mission.start_time_s if t_s is None else t_s)
    extent = _domain_extent(scenario)
    fig = Figure(figsize=(11, 7.2))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, depth in zip(axes, (0.0, 0.5 * float(scenario.glider.dive_depth_m))):
        _speed_background(fig, ax, scenario, extent, t, [depth], "current speed / (m/s)")
        _draw_zones_and_vortices(ax, scenario, extent, t)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal", adjustable="box")
        ax.set_ylabel("north y / m")
        ax.set_title(f"depth {depth:g} m, t = {t / 3600.0:g} h", fontsize=9)
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    axes[-1].set_xlabel("east x / m")
    fig.suptitle(title or f"Current field ({scenario.name})")
    fig.tight_layout()
    return fig


def leader_timeline_figure(series: metrics.MissionSeries, title: str = "") -> Figure:
    """The leader over time and every glider's reported controller mode.

    Parameters
    ----------
    series : MissionSeries
        leader_index (T,), mode (T, N) (``glider_dmpc.modes.Mode`` codes).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Top: leader (glider id) as a step line, switches dashed. Bottom: one row per
        glider, coloured by mode (dormant, active, fallback, transition).
    """
    fig = Figure(figsize=(10, 4.8))
    ax1, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1.3]})
    t_h = _hours(series.t_s)
    dt_h = series.dt_s / 3600.0
    ax1.step(t_h, series.leader_index + 1, where="post", color="#1a237e", lw=1.6, label="leader")
    _time_decorations(ax1, series)
    ax1.set_yticks(np.arange(1, series.glider_count + 1))
    ax1.set_ylim(0.5, series.glider_count + 0.5)
    ax1.set_ylabel("leader (glider)")
    ax1.grid(alpha=0.3)
    ax1.legend(loc="upper right", fontsize=7)
    step = _stride(series.step_count, 4 * MAX_LINE_POINTS)
    image = series.mode[::step].T
    ax2.imshow(image, aspect="auto", interpolation="nearest", cmap=ListedColormap(_MODE_COLOURS), vmin=-0.5,
               vmax=3.5, extent=(t_h[0], t_h[-1] + dt_h, series.glider_count + 0.5, 0.5))
    ax2.set_yticks(np.arange(1, series.glider_count + 1))
    ax2.set_ylabel("glider")
    ax2.set_xlabel("mission time / h")
    ax2.legend(handles=[Patch(color=c, label=n) for c, n in zip(_MODE_COLOURS, _MODE_NAMES)], loc="upper right",
               fontsize=7, ncol=4, framealpha=0.85)
    ax1.set_title(title or "Leader and controller modes")
    fig.tight_layout()
    return fig


def _link_label(src: int, dst: int, n: int) -> str:
    def name(i: int) -> str:
        return "E" if i == n else str(i + 1)
    return f"{name(src)}\u2192{name(dst)}"


def comms_drops_figure(events: np.ndarray, t_s: np.ndarray, n_gliders: int, title: str = "") -> Figure:
    """Every dropped message, one row per directed link, coloured by reason.

    Parameters
    ----------
    events : ndarray of ``glider_mission.record.COMMS_DTYPE``
        Comms events (delivered ones are ignored); ``source``/``destination`` are glider
        indices, N for the leader evaluator (E).
    t_s : ndarray, shape (T,)
        Simulated time of each step (s); ``events['step_index']`` indexes it.
    n_gliders : int
        N.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One row per link with at least one drop (glider-to-glider, glider-to-evaluator,
        evaluator-to-glider), a tick per drop at its step's time, colour by reason;
        a note when no message was dropped.
    """
    n = int(n_gliders)
    drops = events[~events["delivered"]] if events.size else events
    t_h = _hours(t_s)
    links = sorted({(int(s), int(d)) for s, d in zip(drops["source"], drops["destination"])},
                   key=lambda sd: (sd[0] == n, sd[1] == n, sd))
    height = 2.2 + 0.18 * max(len(links), 4)
    fig = Figure(figsize=(10, min(height, 9.0)))
    ax = fig.add_subplot()
    if not links:
        ax.text(0.5, 0.5, "no message dropped", ha="center", va="center", transform=ax.transAxes, fontsize=12)
        ax.set_yticks([])
    else:
        row = {link: r for r, link in enumerate(links)}
        rows = np.array([row[(int(s), int(d))] for s, d in zip(drops["source"], drops["destination"])])
        steps = np.clip(drops["step_index"].astype(np.int64), 0, len(t_h) - 1)
        times = t_h[steps]
        for reason, colour in _REASON_COLOURS.items():
            sel = drops["reason"] == reason
            if sel.any():
                ax.scatter(times[sel], rows[sel], marker="|", s=40, color=colour, lw=0.8,
                           label=f"{metrics.COMMS_REASONS[reason]} ({int(sel.sum())})")
        ax.set_yticks(np.arange(len(links)))
        ax.set_yticklabels([_link_label(s, d, n) for s, d in links], fontsize=6 if len(links) > 20 else 8)
        ax.set_ylim(len(links) - 0.5, -0.5)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.85, title="reason", title_fontsize=7)
    ax.set_xlim(t_h[0], t_h[-1] if t_h[-1] > t_h[0] else t_h[0] + 1e-3)
    ax.set_xlabel("mission time / h")
    ax.set_ylabel("link (source\u2192destination; E = leader evaluator)")
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(title or f"Dropped messages ({len(drops)})")
    fig.tight_layout()
    return fig


def run_figures(series: metrics.MissionSeries, scenario, events: np.ndarray, label: str = "") -> dict[str, bytes]:
    """Every figure of one run, as PNG bytes, keyed as :data:`RUN_FIGURES`.

    Parameters
    ----------
    series : MissionSeries
    scenario : ocean_env.scenario.Scenario
    events : ndarray of COMMS_DTYPE
        The run's comms events (only drops are drawn).
    label : str
        Prefix of every title (e.g. the controller).
    """
    pre = f"{label}: " if label else ""
    makers = {
        "trajectories": lambda: trajectories_figure(series, scenario, f"{pre}formation trajectories"),
        "longitudinal": lambda: relative_distance_figure(series, "longitudinal", f"{pre}longitudinal distance"),
        "lateral": lambda: relative_distance_figure(series, "lateral", f"{pre}lateral distance"),
        "energy": lambda: energy_figure(series, f"{pre}energy per glider"),
        "current_field": lambda: current_field_figure(scenario, float(series.t_s[0]),
                                                      f"{pre}current field ({scenario.name})"),
        "leader_timeline": lambda: leader_timeline_figure(series, f"{pre}leader and controller modes"),
        "comms_drops": lambda: comms_drops_figure(events, series.t_s, series.glider_count,
                                                  f"{pre}dropped messages"),
    }
    return {name: png_bytes(make()) for name, make in makers.items()}


def sensitivity_figure(points: Sequence[Mapping], title: str = "") -> Figure:
    """Paper Figure 5: the indicators over the RUI parameters (w_e, Psi_th).

    Parameters
    ----------
    points : sequence of mapping
        One per run: ``w_e`` and ``psi_th`` (dimensionless), ``lateral_distance_std_m``
        (m), ``reconfiguration_time_h`` (h), ``switches`` (count); missing indicator
        values are None. Runs with the same (w_e, psi_th) are averaged.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        Three panels. When the combinations fill a grid of at least 2 x 2, heat maps over
        w_e x Psi_th with the mean (and n) annotated; otherwise bars per combination with
        the standard deviation over the runs as error bars.
    """
    keys = (("lateral_distance_std_m", "lateral distance std / m"),
            ("reconfiguration_time_h", "reconfiguration time / h"),
            ("switches", "switch count"))
    combos: dict[tuple[float, float], list[Mapping]] = {}
    for p in points:
        combos.setdefault((round(float(p["w_e"]), 6), round(float(p["psi_th"]), 6)), []).append(p)
    w_values = sorted({c[0] for c in combos})
    psi_values = sorted({c[1] for c in combos})
    grid = len(w_values) >= 2 and len(psi_values) >= 2 and len(combos) == len(w_values) * len(psi_values)

    def stats(runs: list[Mapping], key: str) -> tuple[float, float, int]:
        vals = np.array([float(r[key]) for r in runs if r.get(key) is not None], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size == 0:
            return math.nan, math.nan, 0
        return float(vals.mean()), float(vals.std(ddof=1)) if vals.size > 1 else 0.0, int(vals.size)

    fig = Figure(figsize=(13, 4.2))
    axes = fig.subplots(1, 3)
    if not combos:
        for ax in axes:
            ax.text(0.5, 0.5, "no sensitivity run", ha="center", va="center", transform=ax.transAxes)
    for ax, (key, label) in zip(axes, keys):
        if not combos:
            ax.set_title(label)
            continue
        if grid:
            mean = np.full((len(psi_values), len(w_values)), np.nan)
            count = np.zeros_like(mean, dtype=int)
            for (w, psi), runs in combos.items():
                m, _s, c = stats(runs, key)
                mean[psi_values.index(psi), w_values.index(w)], count[psi_values.index(psi), w_values.index(w)] = m, c
            img = ax.imshow(np.ma.masked_invalid(mean), origin="lower", cmap="viridis", aspect="auto")
            fig.colorbar(img, ax=ax, fraction=0.046, pad=0.02)
            ax.set_xticks(range(len(w_values)), [f"{w:g}" for w in w_values])
            ax.set_yticks(range(len(psi_values)), [f"{p:g}" for p in psi_values])
            ax.set_xlabel("w_e")
            ax.set_ylabel("\u03a8_th")
            finite = mean[np.isfinite(mean)]
            if not finite.size:
                ax.text(0.5, 0.5, "undefined in every run", ha="center", va="center", transform=ax.transAxes,
                        fontsize=9, bbox={"facecolor": "#fff3e0", "edgecolor": "#ef6c00"})
            mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
            for r in range(mean.shape[0]):
                for c in range(mean.shape[1]):
                    text = "n/a" if not np.isfinite(mean[r, c]) else f"{mean[r, c]:.3g}\nn={count[r, c]}"
                    ax.text(c, r, text, ha="center", va="center", fontsize=8,
                            color="w" if np.isfinite(mean[r, c]) and mean[r, c] < mid else "k")
        else:
            names = sorted(combos)
            means, stds = [], []
            for combo in names:
                m, s, _c = stats(combos[combo], key)
                means.append(m)
                stds.append(s)
            x = np.arange(len(names))
            ax.bar(x, np.nan_to_num(means), yerr=np.nan_to_num(stds), color="#5c6bc0", capsize=3)
            ax.set_xticks(x, [f"w_e={w:g}\n\u03a8={p:g}" for w, p in names], fontsize=7)
            ax.grid(alpha=0.3, axis="y")
        ax.set_title(label)
    fig.suptitle(title or "RUI parameter sensitivity")
    fig.tight_layout()
    return fig


def over_time_figure(series_by_label: Mapping[str, metrics.MissionSeries], title: str = "") -> Figure:
    """Paper Figure 9 side by side: rows formation error / lateral / longitudinal distance, one
    column per controller, shared y per row.

    Parameters
    ----------
    series_by_label : mapping of str to MissionSeries
        Column title -> the run's series (same scenario).
    """
    labels = list(series_by_label)
    fig = Figure(figsize=(4.6 * max(1, len(labels)), 8.4))
    axes = np.atleast_2d(fig.subplots(3, max(1, len(labels)), sharex=True, sharey="row", squeeze=False))
    rows = (("formation error / m", lambda s: metrics.formation_error_m(s)),
            ("lateral distance from the leader / m", metrics.lateral_distance_m),
            ("longitudinal distance from the leader / m", metrics.longitudinal_distance_m))
    for c, label in enumerate(labels):
        series = series_by_label[label]
        t_h = np.asarray(series.t_s, dtype=float) / 3600.0
        step = max(1, int(np.ceil(series.step_count / MAX_LINE_POINTS)))
        colours = _glider_colours(series.glider_count)
        for r, (ylabel, fn) in enumerate(rows):
            ax = axes[r, c]
            values = fn(series)
            for i in range(series.glider_count):
                ax.plot(t_h[::step], values[::step, i], color=colours[i], lw=1.0, label=f"glider {i + 1}")
            _time_decorations(ax, series)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(ylabel, fontsize=8)
            if r == 0:
                ax.set_title(label)
            if r == 2:
                ax.set_xlabel("mission time / h")
    axes[0, 0].legend(loc="upper left", fontsize=7, ncol=2)
    fig.suptitle(title or "Formation error and distances from the leader")
    fig.tight_layout()
    return fig


def paired_figure(analysis, group: str, study: str = "comparison") -> Figure:
    """Per-seed relative differences (subject - reference) / reference in %, one panel per
    lower-is-better indicator, one column of points per reference arm, the median with its
    bootstrap 95 % interval as a bar, n and the Holm-corrected Wilcoxon p above each column.

    Parameters
    ----------
    analysis : glider_eval.paired.PairedAnalysis
    group : str
        Preset (or 'default').
    study : str
        'comparison' (or 'ablation').
    """
    from glider_eval.paired import INDICATOR_DIRECTION

    indicators = [k for k, v in INDICATOR_DIRECTION.items() if v == "lower"]
    stats = [s for s in analysis.stats if s.study == study and s.group == group]
    # A column per arm that varies: the baselines of the comparison (the DMPC is the subject of
    # each pair), the ablated variants of the ablation (each paired against the full DMPC).
    arm_of = (lambda s: s.reference.label) if study == "comparison" else (lambda s: s.subject.label)
    references = sorted({arm_of(s) for s in stats})
    # Up to four columns a panel: the panels side by side. More (the ablation's nine variants):
    # a 2 x 2 grid of wide panels with the variants' names slanted, so that every label reads.
    many = len(references) > 4
    if many:
        fig = Figure(figsize=(max(12.0, 1.35 * len(references) * 2), 10.0))
        axes = fig.subplots(2, (len(indicators) + 1) // 2, squeeze=False).ravel()
    else:
        fig = Figure(figsize=(3.4 * len(indicators), 4.2))
        axes = fig.subplots(1, len(indicators), squeeze=False)[0]
    gen = np.random.default_rng(0)  # horizontal jitter only
    for ax, indicator in zip(axes, indicators):
        for x, ref in enumerate(references):
            found = [s for s in stats if s.indicator == indicator and arm_of(s) == ref]
            if not found:
                continue
            s = found[0]
            rel = s.relative_differences[np.isfinite(s.relative_differences)] * 100.0
            ax.scatter(x + gen.uniform(-0.15, 0.15, rel.size), rel, s=10, alpha=0.55, color="#455a64")
            if s.median_rel.value is not None:
                lo = s.median_rel.low if s.median_rel.low is not None else s.median_rel.value
                hi = s.median_rel.high if s.median_rel.high is not None else s.median_rel.value
                ax.errorbar([x + 0.3], [s.median_rel.value * 100.0],
                            yerr=[[(s.median_rel.value - lo) * 100.0], [(hi - s.median_rel.value) * 100.0]],
                            fmt="D", color="#c62828", capsize=4, ms=5)
            p = "-" if s.p_holm is None else f"{s.p_holm:.2g}"
            ax.annotate(f"n={s.n}\np={p}", (x, 1.0), xycoords=("data", "axes fraction"), xytext=(0, 3),
                        textcoords="offset points", ha="center", va="bottom", fontsize=7)
        if not any(s.indicator == indicator and s.n for s in stats):
            ax.text(0.5, 0.5, "no seed with the indicator\ndefined for both", ha="center", va="center",
                    transform=ax.transAxes, fontsize=8)
        ax.axhline(0.0, color="#424242", lw=0.8)
        if many:
            ax.set_xticks(range(len(references)), [r.partition("/")[2] for r in references], fontsize=8,
                          rotation=30, ha="right", rotation_mode="anchor")
        else:
            ax.set_xticks(range(len(references)), [_short(r) for r in references], fontsize=7)
        ax.set_xlim(-0.6, len(references) - 0.4)
        ax.set_title(indicator, fontsize=9, pad=26)
        ax.grid(alpha=0.3, axis="y")
    if study == "comparison":
        axes[0].set_ylabel("(DMPC - baseline) / baseline / %")
        lower = "DMPC lower"
    else:
        for ax in (axes[::2] if many else axes[:1]):
            ax.set_ylabel("(variant - full DMPC) / full DMPC / %")
        lower = "the variant lower"
    fig.suptitle(f"{study}, {group}: per-seed relative differences (points), median and 95 % interval (red), "
                 f"n seeds and Holm-corrected Wilcoxon p above; below 0: {lower}", fontsize=10)
    fig.tight_layout()
    return fig


def _short(arm_label: str) -> str:
    controller, _, variant = arm_label.partition("/")
    return f"{CONTROLLER_LABELS.get(controller, controller).replace('conventional ', '')}\n{variant}"
