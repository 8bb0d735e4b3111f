"""What a redraw puts on the page, as plain data: the plots' sources, their ranges, the
readout's HTML, the cloud's image and the plots' keys.

Nothing here needs Bokeh: :mod:`gaitopt.explore.page` sends these to the browser (one
:class:`~gaitopt.explore.page.GaitFrame` per redraw). The climb is drawn as
:func:`gaitopt.views.plotting.plot_climb` draws it: the COM path, the footholds (left hand
circles, right hand squares, numbered by step) and the body at four instants with the
attached arm solid and the swinging one dashed, on equal scales.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from gaitopt.core.robot import RobotParams
from gaitopt.explore.gait_view import GaitView

#: Fixed plot frames (px): the data ranges are set with the data (equal scales on the wall
#: and on the velocity plane), so a redraw paints each plot once and lays out nothing.
CLIMB_FRAME = (400, 510)
CLOUD_FRAME = (360, 300)
PROFILE_FRAME = (400, 105)
#: Colours: the hands as :mod:`gaitopt.views.plotting` draws them, the sprawl motor; the
#: readout's limit violated, warning, holds; the asked-for velocity.
LEFT_COLOR, RIGHT_COLOR, SPRAWL_COLOR = "#1f77b4", "#d62728", "#2ca02c"
RED, AMBER, GREEN, PURPLE = "#c0392b", "#b9770e", "#1e8449", "#7d3c98"
#: Pixels of the cloud's image (vx, vy).
CLOUD_PIXELS = 240
#: The sources a redraw changes, by key (:func:`frame_sources`).
FRAME_SOURCES = ("com", "feet", "body", "arms", "here", "profile")


def _key(*items: tuple[str, str, str]) -> str:
    """An HTML key: (colour, symbol, label) items on one line."""
    return "<div style='font-size:11px'>" + " &nbsp; ".join(
        f"<span style='color:{c}'>{sym}</span> {html.escape(label)}"
        for c, sym, label in items) + "</div>"


#: The plots' keys (legends), as HTML.
CLIMB_KEY = _key(("black", "━", "COM"), (LEFT_COLOR, "●", "left-hand footholds"),
                 (RIGHT_COLOR, "■", "right-hand footholds (numbered)"),
                 ("#4d4d4d", "▭", "body: attached arm solid, swinging dashed"))
MOTOR_KEY = _key((LEFT_COLOR, "━", "L arm motor"), (RIGHT_COLOR, "╍", "R arm motor"),
                 (SPRAWL_COLOR, "━", "sprawl motor"), ("#333333", "┄", "the limits"))
CLOUD_KEY = _key(("#6e6e6e", "■", "gaits within the robot's bounds (8 steps from rest)"),
                 (PURPLE, "✕", "asked for"), (RED, "★", "this gait"))


def cloud_image(velocity: np.ndarray, pixels: int = CLOUD_PIXELS) -> dict[str, list]:
    """The velocity cloud as an RGBA image: grey where gaits land, darker where more do.

    Parameters
    ----------
    velocity : ndarray, shape (n, 2)
        Steady velocities (vx, vy), m/s.
    pixels : int
        Pixels along the longer side.

    Returns
    -------
    dict
        The image source's data: ``image`` (one uint32 RGBA array), ``x``, ``y`` (its
        lower-left corner, m/s), ``dw``, ``dh`` (its size, m/s).
    """
    v = np.asarray(velocity, float).reshape(-1, 2)
    if len(v) == 0:
        return {"image": [], "x": [], "y": [], "dw": [], "dh": []}
    lo, hi = v.min(axis=0), v.max(axis=0)
    span = float(max(hi - lo)) or 0.1
    lo, hi = lo - 0.03 * span, hi + 0.03 * span
    step = float(max(hi - lo)) / pixels
    n = np.maximum(np.ceil((hi - lo) / step).astype(int), 1)
    extent = ((lo[1], lo[1] + n[1] * step), (lo[0], lo[0] + n[0] * step))
    counts, _, _ = np.histogram2d(v[:, 1], v[:, 0], bins=(n[1], n[0]), range=extent)
    grown = counts.copy()  # each gait a few pixels wide: a point, not a speck
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1)):
        grown = np.maximum(grown, np.roll(np.roll(counts, dy, axis=0), dx, axis=1))
    alpha = np.where(grown > 0, 90 + 150 * np.log1p(grown) / np.log1p(grown.max()), 0)
    grey = 110
    rgba = (grey | grey << 8 | grey << 16 | alpha.astype(np.uint32) << 24).astype(np.uint32)
    return {"image": [rgba], "x": [float(lo[0])], "y": [float(lo[1])],
            "dw": [float(n[0] * step)], "dh": [float(n[1] * step)]}


def equal_scale(x: tuple[float, float], y: tuple[float, float], frame: tuple[int, int],
                pad: float = 0.05) -> tuple[tuple[float, float], tuple[float, float]]:
    """Ranges that show the box x, y (data units) in a frame of ``frame`` px with the same
    scale on both axes (as ``plot_climb``'s equal aspect), padded by ``pad`` of the span."""
    cx, cy = (x[0] + x[1]) / 2, (y[0] + y[1]) / 2
    sx, sy = max(x[1] - x[0], 1e-6) * (1 + 2 * pad), max(y[1] - y[0], 1e-6) * (1 + 2 * pad)
    per_px = max(sx / frame[0], sy / frame[1])
    hx, hy = per_px * frame[0] / 2, per_px * frame[1] / 2
    return (cx - hx, cx + hx), (cy - hy, cy + hy)


def frame_ranges(v: GaitView) -> dict[str, tuple[float, float]]:
    """The plots' ranges for a gait: the climb (equal scales, everything drawn in view), the
    stride's time and the motor angles."""
    pts = [v.com, v.footholds] + [np.vstack([b["corners"], b["shoulders"], b["hands"]])
                                  for b in v.bodies]
    allp = np.vstack(pts)
    (x0, x1), (y0, y1) = equal_scale((float(allp[:, 0].min()), float(allp[:, 0].max())),
                                     (float(allp[:, 1].min()), float(allp[:, 1].max())),
                                     CLIMB_FRAME)
    out = {"climb_x": (x0, x1), "climb_y": (y0, y1)}
    t = np.asarray(v.profile.get("t", []))
    out["profile_t"] = (0.0, float(t[-1]) if len(t) else v.settings.tp)
    ang = [np.asarray(v.profile[k]) for k in ("phi_L", "phi_R", "phi_S") if k in v.profile]
    if ang:
        lo, hi = float(min(a.min() for a in ang)), float(max(a.max() for a in ang))
        span = max(hi - lo, 1.0)
        out["angle"] = (lo - 0.08 * span, hi + 0.08 * span)
    else:
        out["angle"] = (-1.0, 1.0)
    return out


def frame_sources(v: GaitView) -> dict[str, dict[str, list]]:
    """The data of the redrawn sources (:data:`FRAME_SOURCES`) for a gait, as plain lists:
    the COM path, the footholds (``hand`` left or right, numbered), the body rectangles and
    arms at the drawn instants (the attached arm solid, the swinging one dashed, as
    :func:`gaitopt.views.plotting.plot_climb`), the velocity marker on its heading's ray, and
    the motor profiles."""
    fh = v.footholds
    out: dict[str, dict[str, list]] = {
        "com": {"x": v.com[:, 0].tolist(), "y": v.com[:, 1].tolist()},
        "feet": {"x": fh[:, 0].tolist(), "y": fh[:, 1].tolist(),
                 "label": [str(i) for i in range(len(fh))],
                 "hand": ["left" if i % 2 == 0 else "right" for i in range(len(fh))]},
        "body": {"xs": [b["corners"][:, 0].tolist() for b in v.bodies],
                 "ys": [b["corners"][:, 1].tolist() for b in v.bodies]},
    }
    arms: dict[str, list] = {"xs": [], "ys": [], "color": [], "dash": [], "width": []}
    for b in v.bodies:
        for j, side, color in ((0, 1, LEFT_COLOR), (1, -1, RIGHT_COLOR)):
            on = b["attached"] == side
            arms["xs"].append([float(b["shoulders"][j, 0]), float(b["hands"][j, 0])])
            arms["ys"].append([float(b["shoulders"][j, 1]), float(b["hands"][j, 1])])
            arms["color"].append(color)
            arms["dash"].append("solid" if on else "dashed")
            arms["width"].append(2.5 if on else 1.2)
    out["arms"] = arms
    vx, vy = float(v.velocity[0]), float(v.velocity[1])
    far = 5 * max(0.1, v.speed) / max(v.speed, 1e-12)
    out["here"] = {"vx": [0.0, vx, far * vx], "vy": [0.0, vy, far * vy]}
    prof = {"t": np.asarray(v.profile.get("t", [])).tolist()}
    for key in ("phi", "V", "i"):
        for m in ("L", "R", "S"):
            prof[f"{key}_{m}"] = np.asarray(v.profile.get(f"{key}_{m}", [])).tolist()
    out["profile"] = prof
    return out


def gait_line(v: GaitView) -> str:
    """The gait drawn, as the readout's first line (``:g`` digits)."""
    s = v.settings
    return (f"Am {s.Am:g}°, Om {s.Om:g}°, φm {s.phim:g}°, tp {s.tp:g} s; {s.steps} steps from "
            f"θb(0) {s.theta_b0:g}°; F {s.F:g} N, C {s.C:g} N s/m")


def span(text: str, color: str, cls: str = "") -> str:
    """``text`` (HTML-escaped) in a <span> of CSS colour ``color`` and class ``cls``."""
    klass = f" class='{cls}'" if cls else ""
    return f"<span{klass} style='color:{color}'>{html.escape(text)}</span>"


def readout_html(v: GaitView, robot: RobotParams) -> str:
    """The readout of a gait as HTML: velocity, speed, heading (``gaitopt simulate``'s digits),
    the Floquet multipliers and the hardware rows (red where a limit is violated)."""
    vx, vy = (round(float(x), 4) + 0.0 for x in v.velocity)  # no "-0.0000"
    mult = np.abs(v.floquet)
    if np.all(np.isfinite(mult)):
        stab = ("stable" if v.stable else "unstable")
        floquet = (f"<span id='floquet'>{', '.join(f'{m:.3f}' for m in mult)}</span> "
                   f"(<span id='stable' style='color:{GREEN if v.stable else RED}'>{stab}"
                   "</span>)")
    else:
        floquet = f"<span id='floquet' style='color:{RED}'>{html.escape(v.orbit_message)}</span>"
    lines = [
        f"<div id='gait' style='font-weight:bold;font-size:12px'>{html.escape(gait_line(v))}"
        "</div>",
        "<table style='font-size:12px;border-collapse:collapse'>",
        f"<tr><td>steady velocity</td><td>vx <span id='vx'>{vx:+.4f}</span> m/s, "
        f"vy <span id='vy'>{vy:+.4f}</span> m/s</td></tr>",
        f"<tr><td>speed, heading</td><td><span id='speed'>{v.speed:.4f}</span> m/s, "
        f"<span id='heading'>{v.heading_deg:.1f}</span> deg</td></tr>",
        f"<tr><td>Floquet |λ|</td><td>{floquet}</td></tr>",
        "</table>",
        "<table id='limits' style='font-size:11px;border-collapse:collapse;margin-top:4px'>",
        "<tr><th align='left'>hardware check</th><th align='left'>this gait</th>"
        "<th align='left'>limit</th><th></th></tr>",
    ]
    for lim in v.limits:
        color = GREEN if lim.ok else (AMBER if lim.warning else RED)
        state = "ok" if lim.ok else ("warning" if lim.warning else "violated")
        lines.append(f"<tr data-ok='{state}' style='color:{color}' title="
                     f"'{html.escape(lim.source, quote=True)}'><td>{html.escape(lim.name)}</td>"
                     f"<td>{html.escape(lim.value)}</td><td>{html.escape(lim.bound)}</td>"
                     f"<td>{state}</td></tr>")
    lines.append("</table>")
    bad = v.violations
    verdict = (span("within every hardware limit: exportable", GREEN) if not bad else
               span("violated: " + ", ".join(bad) + " (export refuses it)", RED))
    where = html.escape(Path(str(robot.source)).name)
    return ("".join(lines) + f"<div id='verdict'>{verdict}</div><div style='font-size:10px;"
            f"color:#666'>limits of {where}: hover a row for its robot-file key</div>")


__all__ = ["CLIMB_FRAME", "CLIMB_KEY", "CLOUD_FRAME", "CLOUD_KEY", "CLOUD_PIXELS", "FRAME_SOURCES",
           "MOTOR_KEY", "PROFILE_FRAME", "cloud_image", "equal_scale", "frame_ranges",
           "frame_sources", "gait_line", "readout_html", "span"]
