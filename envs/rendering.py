"""Frames of a spacecraft's attitude for ``render()``: body axes, reference axes, pointing and target.

``Renderer`` draws one picture per call of ``draw(state)``, where ``state`` is the
dict from ``AttitudeCore.render_state``:

* an orthographic 3D view from a fixed inertial viewpoint (azimuth 35 deg,
  elevation 25 deg) of the body axes b1, b2, b3 (red, green, blue, solid), the
  guidance reference axes r1, r2, r3 (same colours, dashed, thinner), the body axis
  that should point (purple) and the direction it should point to (orange; grey
  and dashed when ``reference_valid`` is False), with the great-circle arc between
  them, a unit circle and faint inertial axes n1, n2, n3 for orientation. Axes that
  point away from the viewer are drawn paler and behind those pointing towards it;
* the time [s], the attitude error [deg] and the rate error [deg/s];
* three horizontal bars of the body torque per axis as a fraction of ``max_torque``
  (-1 left, +1 right).

``"rgb_array"`` returns an ``(H, W, 3)`` ``uint8`` array, ``size = (W, H)`` pixels.
The matplotlib figure is built once with the Agg canvas (no pyplot, no display) and
each frame only redraws the changing artists over a cached background, so a frame
takes a few milliseconds and the same state always gives the same pixels.
``"human"`` shows the same frame in a pyplot window (interactive mode), updated
with ``plt.pause``. Without a display (a non-interactive backend such as Agg, as on a
headless CI machine, or a window that cannot open) it warns once per process and draws
off-screen, so code written for a screen, and gymnasium's ``check_env``, run anywhere.
Closing the window stops the display; the env keeps running.

Only public matplotlib API is used: the figure is built under ``matplotlib.style.context``
of matplotlib's default style (not the user's rcParams) plus the settings in ``_RC``.

The 3D projection is done here with a fixed view matrix onto plain 2D axes
(mplot3d is much slower and its look depends on more state).
"""

from __future__ import annotations

import contextlib
import time as _time
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Renderer", "view_matrix"]

RENDER_MODES = ("human", "rgb_array")

#: default viewpoint [deg]: azimuth from n1 towards n2, elevation above the n1-n2 plane
AZIMUTH_DEG = 35.0
ELEVATION_DEG = 25.0

_DPI = 100.0
_REF_PX = 480.0  # font sizes and line widths are given for a 480 px picture and scaled

# colours
_AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")  # b1/r1, b2/r2, b3/r3
_POINT_COLOUR = "#8e44ad"  # pointing axis
_TARGET_COLOUR = "#ff8c00"  # target direction
_INVALID_COLOUR = "#9a9a9a"  # target without a valid reference
_FRAME_COLOUR = "#b8b8b8"  # inertial axes
_TEXT_COLOUR = "#222222"
_BACKGROUND = "#ffffff"

# lengths of the drawn vectors (unit = 1)
_L_BODY = 1.0
_L_REF = 1.0
_L_POINT = 1.3
_L_TARGET = 1.3
_ARC_RADIUS = 0.55
_ARC_POINTS = 33

# rcParams that affect drawing; set over matplotlib's default style while the figure is built,
# and alone while a frame is drawn, so that a user's matplotlibrc or rcParams do not change the frames
_RC = {
    "font.family": "DejaVu Sans",
    "font.monospace": ["DejaVu Sans Mono"],
    "mathtext.fontset": "dejavusans",
    "text.antialiased": True,
    "lines.antialiased": True,
    "patch.antialiased": True,
    "lines.solid_capstyle": "round",
    "lines.dash_capstyle": "butt",
    "lines.solid_joinstyle": "round",
    "lines.dash_joinstyle": "round",
    "lines.scale_dashes": True,
    "path.simplify": True,
    "path.simplify_threshold": 0.111111111111,
    "path.sketch": None,
    "path.effects": [],
    "agg.path.chunksize": 0,
    "text.hinting": "force_autohint",
    "text.usetex": False,
    "text.parse_math": True,
    "axes.unicode_minus": True,
    "figure.facecolor": _BACKGROUND,
}


def view_matrix(azimuth_deg: float = AZIMUTH_DEG, elevation_deg: float = ELEVATION_DEG) -> NDArray[np.float64]:
    """Rows: screen right, screen up and towards the viewer, in inertial N components.

    ``view_matrix() @ v_N`` gives ``(x, y, depth)``: the orthographic screen coordinates
    of ``v_N`` and its component towards the viewer.
    """
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    towards = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.array([-np.sin(az), np.cos(az), 0.0])
    up = np.cross(towards, right)
    return np.vstack([right, up, towards])


def _mix(colour: str, weight: float) -> tuple[float, float, float]:
    """``colour`` blended with white; ``weight`` 0 keeps the colour, 1 gives white."""
    c = np.array([int(colour[k : k + 2], 16) for k in (1, 3, 5)], dtype=np.float64) / 255.0
    w = float(np.clip(weight, 0.0, 1.0))
    m = c * (1.0 - w) + w
    return (float(m[0]), float(m[1]), float(m[2]))


def _unit(v: Any) -> NDArray[np.float64] | None:
    """``v`` as a finite unit 3-vector, or None if it cannot be one."""
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        return None
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        return None
    return a / n


def _slerp(a: NDArray[np.float64], b: NDArray[np.float64], n: int) -> NDArray[np.float64] | None:
    """``n`` points on the short great-circle arc from unit ``a`` to unit ``b`` (rows)."""
    c = float(np.clip(a @ b, -1.0, 1.0))
    angle = float(np.arccos(c))
    if angle < 1e-6:
        return None
    if np.pi - angle < 1e-6:  # antiparallel: any perpendicular great circle
        p = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        p /= np.linalg.norm(p)
        t = np.linspace(0.0, np.pi, n)[:, None]
        return np.cos(t) * a + np.sin(t) * p
    t = np.linspace(0.0, 1.0, n)[:, None]
    s = np.sin(angle)
    return (np.sin((1.0 - t) * angle) * a + np.sin(t * angle) * b) / s


class _Arrow:
    """A projected 3D vector from the origin: a shaft line, a head and an optional label."""

    def __init__(
        self,
        ax: Any,
        colour: str,
        length: float,
        linewidth: float,
        linestyle: str,
        head: str,
        label: str | None,
        fontsize: float,
        scale: float,
    ) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Polygon

        self.colour = colour
        self.length = length
        self.head_kind = head
        self.shaft = Line2D([0.0, 0.0], [0.0, 0.0], color=colour, linewidth=linewidth, linestyle=linestyle, animated=True)
        if linestyle != "-":
            self.shaft.set_dashes((4.0, 2.5))
        ax.add_line(self.shaft)
        if head == "filled":
            self.head: Any = Polygon(
                np.zeros((3, 2)), closed=True, facecolor=colour, edgecolor=colour, linewidth=0.6 * scale, animated=True
            )
            ax.add_patch(self.head)
        else:  # open chevron
            self.head = Line2D([0.0] * 3, [0.0] * 3, color=colour, linewidth=linewidth, linestyle="-", animated=True)
            ax.add_line(self.head)
        self.label = None
        if label is not None:
            self.label = ax.text(
                0.0, 0.0, label, color=colour, fontsize=fontsize, ha="center", va="center", fontweight="bold", animated=True
            )
        self.depth = 0.0
        self.visible = True

    def update(
        self, view: NDArray[np.float64], v: NDArray[np.float64] | None, colour: str | None = None, linestyle: str | None = None
    ) -> None:
        """Point the arrow along unit ``v`` (N components); None hides it."""
        if v is None:
            self.visible = False
            return
        self.visible = True
        colour = self.colour if colour is None else colour
        p = view @ (self.length * v)
        tip, self.depth = p[:2], float(p[2]) / self.length
        # pale when pointing away from the viewer
        shade = _mix(colour, 0.55 * max(0.0, -self.depth))
        proj = float(np.hypot(tip[0], tip[1]))
        self.shaft.set_data([0.0, tip[0]], [0.0, tip[1]])
        self.shaft.set_color(shade)
        if linestyle is not None and linestyle != self.shaft.get_linestyle():
            self.shaft.set_linestyle(linestyle)
            if linestyle != "-":
                self.shaft.set_dashes((4.0, 2.5))
        if proj < 1e-9:
            d, n = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        else:
            d = tip / proj
            n = np.array([-d[1], d[0]])
        head_len = min(0.13, 0.16 * proj)
        head_w = 0.045 * max(0.45, proj / self.length)
        back = tip - head_len * d
        corners = np.array([back + head_w * n, tip, back - head_w * n])
        if self.head_kind == "filled":
            self.head.set_xy(np.vstack([corners[1], corners[0], corners[2]]))
            self.head.set_facecolor(shade)
            self.head.set_edgecolor(shade)
        else:
            self.head.set_data(corners[:, 0], corners[:, 1])
            self.head.set_color(shade)
        if self.label is not None:
            off = 0.09 if proj > 1e-9 else 0.0
            pos = tip + off * d + (0.0 if proj > 0.2 else 0.07) * np.array([1.0, 1.0])
            self.label.set_position((float(pos[0]), float(pos[1])))
            self.label.set_color(shade)

    def artists(self) -> list[Any]:
        if not self.visible:
            return []
        out = [self.shaft, self.head]
        if self.label is not None:
            out.append(self.label)
        return out


class Renderer:
    """Draws ``AttitudeCore.render_state`` dicts; see the module docstring for the picture.

    Parameters
    ----------
    render_mode:
        ``"rgb_array"`` (``draw`` returns an ``(H, W, 3)`` uint8 frame) or ``"human"``
        (``draw`` shows the frame in a pyplot window and returns None).
    title:
        Text at the top left of the picture, e.g. the env's class name.
    size:
        ``(width, height)`` of the frame in pixels.
    fps:
        ``"human"`` only: if given, ``draw`` waits so that frames are shown at most
        this often; otherwise it pauses just long enough to update the window.
    """

    def __init__(self, render_mode: str, title: str = "", size: tuple[int, int] = (480, 480), fps: float | None = None) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {list(RENDER_MODES)}, got {render_mode!r}.")
        try:
            w, h = (int(s) for s in size)
        except (TypeError, ValueError):
            raise ValueError(f"size must be (width, height) in pixels, got {size!r}.") from None
        if len(tuple(size)) != 2 or w != size[0] or h != size[1] or w < 64 or h < 64:
            raise ValueError(f"size must be two integers >= 64 (width, height) in pixels, got {size!r}.")
        if fps is not None and not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number or None, got {fps!r}.")
        try:
            import matplotlib
            import matplotlib.style
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError as exc:
            raise ImportError(
                'Rendering needs matplotlib, which the env-only install leaves out: pip install "attitude-gym[render]" '
                '(or "pip install matplotlib").'
            ) from exc

        self.render_mode = render_mode
        self.title = str(title)
        self.size = (w, h)
        self.fps = None if fps is None else float(fps)
        self._mpl = matplotlib
        self._view = view_matrix()
        self._closed = False
        self._plt: Any = None
        self._window: Any = None
        self._image: Any = None
        self._last_show = -np.inf
        with matplotlib.style.context(["default", _RC]):
            # +0.01 px so that int(width_in * dpi) in the Agg canvas is exactly w, h
            self._fig = Figure(figsize=((w + 0.01) / _DPI, (h + 0.01) / _DPI), dpi=_DPI, facecolor=_BACKGROUND)
            self._canvas = FigureCanvasAgg(self._fig)
            self._build()
            self._canvas.draw()  # static parts; the animated artists are skipped
            self._background = self._canvas.copy_from_bbox(self._fig.bbox)
        if render_mode == "human":
            self._open_window()

    # ------------------------------------------------------------------ layout

    def _build(self) -> None:
        w, h = self.size
        s = min(w, h) / _REF_PX  # scale of fonts and lines
        self._scale = s
        fig = self._fig
        mono = {"family": "monospace"}

        # overlay for texts, in figure fractions
        over = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        over.set_axis_off()
        over.set_xlim(0.0, 1.0)
        over.set_ylim(0.0, 1.0)
        over.text(0.03, 0.965, self.title, fontsize=12.5 * s, fontweight="bold", color=_TEXT_COLOUR, ha="left", va="center")
        self._t_time = over.text(
            0.97, 0.965, "", fontsize=11.5 * s, color=_TEXT_COLOUR, ha="right", va="center", fontdict=mono, animated=True
        )
        over.plot([0.03, 0.97], [0.93, 0.93], color="#dddddd", linewidth=1.0 * s)
        over.plot([0.03, 0.97], [0.215, 0.215], color="#dddddd", linewidth=1.0 * s)

        # legend at the top of the view
        ly = 0.895
        items = [
            ("-", _AXIS_COLOURS[2], 2.6, "body b1 b2 b3", 0.03),
            ("--", _AXIS_COLOURS[2], 1.4, "reference r1 r2 r3", 0.03),
            ("-", _POINT_COLOUR, 2.2, "pointing axis", 0.60),
            ("-", _TARGET_COLOUR, 2.2, "target", 0.60),
        ]
        for k, (ls, col, lw, text, x0) in enumerate(items):
            y = ly - 0.04 * (k % 2)
            if ls == "-" and col == _AXIS_COLOURS[2]:
                segs = [(x0 + 0.022 * j, x0 + 0.022 * j + 0.018, _AXIS_COLOURS[j]) for j in range(3)]
                for a, b, c in segs:
                    over.plot([a, b], [y, y], color=c, linewidth=lw * s, solid_capstyle="butt")
            elif ls == "--":
                for j in range(3):
                    a = x0 + 0.022 * j
                    over.plot(
                        [a, a + 0.018], [y, y], color=_AXIS_COLOURS[j], linewidth=lw * s, linestyle=(0, (2.0, 1.2)), solid_capstyle="butt"
                    )
            else:
                over.plot([x0 + 0.004, x0 + 0.058], [y, y], color=col, linewidth=lw * s, solid_capstyle="butt")
            over.text(x0 + 0.075, y, text, fontsize=9.5 * s, color=_TEXT_COLOUR, ha="left", va="center")

        # errors, bottom left
        self._t_att = over.text(0.03, 0.165, "", fontsize=11 * s, color=_TEXT_COLOUR, ha="left", va="center", fontdict=mono, animated=True)
        self._t_rate = over.text(0.03, 0.105, "", fontsize=11 * s, color=_TEXT_COLOUR, ha="left", va="center", fontdict=mono, animated=True)
        self._t_ref = over.text(0.5, 0.24, "", fontsize=10 * s, color="#b03030", ha="center", va="center", fontweight="bold", animated=True)
        self._overlay = over

        # torque bars, bottom right
        bx0, bx1 = 0.60, 0.86
        tq = fig.add_axes((bx0, 0.028, bx1 - bx0, 0.165))
        tq.set_xlim(-1.0, 1.0)
        tq.set_ylim(-0.5, 2.5)
        tq.set_axis_off()
        over.text(0.5 * (bx0 + bx1), 0.198, "torque / max", fontsize=9 * s, color="#555555", ha="center", va="center")
        from matplotlib.patches import Rectangle

        self._bars = []
        self._t_bar = []
        for j in range(3):
            y = 2 - j
            tq.add_patch(Rectangle((-1.0, y - 0.32), 2.0, 0.64, facecolor="#f1f1f1", edgecolor="#c8c8c8", linewidth=0.8 * s))
            bar = Rectangle((0.0, y - 0.32), 0.0, 0.64, facecolor=_AXIS_COLOURS[j], edgecolor="none", linewidth=0.0, animated=True)
            tq.add_patch(bar)
            self._bars.append(bar)
            over.text(
                bx0 - 0.012,
                0.028 + 0.165 * (y + 0.5) / 3.0,
                rf"$\tau_{j + 1}$",
                fontsize=10.5 * s,
                color=_AXIS_COLOURS[j],
                ha="right",
                va="center",
            )
            self._t_bar.append(
                over.text(
                    bx1 + 0.012,
                    0.028 + 0.165 * (y + 0.5) / 3.0,
                    "",
                    fontsize=9.5 * s,
                    color=_TEXT_COLOUR,
                    ha="left",
                    va="center",
                    fontdict=mono,
                    animated=True,
                )
            )
        tq.plot([0.0, 0.0], [-0.5, 2.5], color="#666666", linewidth=0.9 * s, zorder=5)
        self._torque_ax = tq

        # the 3D view
        vx0, vy0, vw, vh = 0.0, 0.22, 1.0, 0.62
        ax = fig.add_axes((vx0, vy0, vw, vh))
        ax.set_axis_off()
        radius = 1.42
        aspect = (vw * w) / (vh * h)
        if aspect >= 1.0:
            ax.set_xlim(-radius * aspect, radius * aspect)
            ax.set_ylim(-radius, radius)
        else:
            ax.set_xlim(-radius, radius)
            ax.set_ylim(-radius / aspect, radius / aspect)
        self._ax = ax

        # static: unit circle (the silhouette of the unit sphere), equator and inertial axes
        t = np.linspace(0.0, 2.0 * np.pi, 181)
        ax.plot(np.cos(t), np.sin(t), color="#e4e4e4", linewidth=1.0 * s)
        eq = self._view @ np.vstack([np.cos(t), np.sin(t), np.zeros_like(t)])
        front = eq[2] >= 0
        ax.plot(np.where(front, eq[0], np.nan), np.where(front, eq[1], np.nan), color="#e4e4e4", linewidth=1.0 * s)
        ax.plot(np.where(~front, eq[0], np.nan), np.where(~front, eq[1], np.nan), color="#ececec", linewidth=0.8 * s, linestyle=(0, (2, 2)))
        for j in range(3):
            e = self._view @ np.eye(3)[j]
            ax.plot(
                [-1.15 * e[0], 1.15 * e[0]], [-1.15 * e[1], 1.15 * e[1]], color=_FRAME_COLOUR, linewidth=0.8 * s, linestyle=(0, (1.0, 2.0))
            )
            ax.text(1.24 * e[0], 1.24 * e[1], f"n{j + 1}", color="#a0a0a0", fontsize=9 * s, ha="center", va="center")
        ax.plot([0.0], [0.0], marker="o", markersize=3.5 * s, color="#555555")

        lw_body, lw_ref = 2.8 * s, 1.5 * s
        self._body = [_Arrow(ax, _AXIS_COLOURS[j], _L_BODY, lw_body, "-", "filled", f"b{j + 1}", 10.5 * s, s) for j in range(3)]
        self._ref = [_Arrow(ax, _AXIS_COLOURS[j], _L_REF, lw_ref, "--", "open", f"r{j + 1}", 8.5 * s, s) for j in range(3)]
        self._point = _Arrow(ax, _POINT_COLOUR, _L_POINT, 2.0 * s, "-", "filled", None, 9 * s, s)
        self._target = _Arrow(ax, _TARGET_COLOUR, _L_TARGET, 2.0 * s, "-", "filled", None, 9 * s, s)
        from matplotlib.lines import Line2D

        self._arc = Line2D([], [], color=_TARGET_COLOUR, linewidth=1.2 * s, alpha=0.9, animated=True)
        ax.add_line(self._arc)

    # ------------------------------------------------------------------ drawing

    def _update(self, state: dict[str, Any]) -> list[Any]:
        """Set every animated artist from ``state``; returns them in drawing order."""
        view = self._view
        BN = np.asarray(state["BN"], dtype=np.float64).reshape(3, 3)
        RN = np.asarray(state["RN"], dtype=np.float64).reshape(3, 3)
        valid = bool(state.get("reference_valid", True))
        for j in range(3):
            self._body[j].update(view, _unit(BN[j]))
            # without a valid reference the guidance frame carries no information
            self._ref[j].update(view, _unit(RN[j]) if valid else None)
        axis = _unit(state["axis_N"])
        target = _unit(state["target_N"])
        self._point.update(view, axis)
        if valid:
            self._target.update(view, target, colour=_TARGET_COLOUR, linestyle="-")
        else:
            self._target.update(view, target, colour=_INVALID_COLOUR, linestyle="--")
        arc = None if (axis is None or target is None or not valid) else _slerp(axis, target, _ARC_POINTS)
        if arc is None:
            self._arc.set_data([], [])
        else:
            p = view @ (_ARC_RADIUS * arc.T)
            self._arc.set_data(p[0], p[1])

        # back to front by the depth of each vector's tip
        groups: list[tuple[float, int, list[Any]]] = []
        for k, arrow in enumerate([*self._ref, self._target, self._point, *self._body]):
            if arrow.visible:
                groups.append((arrow.depth, k, arrow.artists()))
        groups.sort(key=lambda g: (g[0], g[1]))
        order: list[Any] = [self._arc]
        for _, _, arts in groups:
            order.extend(arts)

        # texts and torque bars
        t = float(state["time"])
        att = float(state["attitude_error_deg"])
        rate = float(np.degrees(float(state["rate_error"])))
        self._t_time.set_text(f"t = {t:7.1f} s")
        self._t_att.set_text(f"attitude error {att:7.2f} deg")
        self._t_rate.set_text(f"rate error   {rate:7.3f} deg/s")
        self._t_ref.set_text("" if valid else "no reference: target not in view")
        torque = np.asarray(state["torque_B"], dtype=np.float64).reshape(3)
        tmax = np.abs(np.asarray(state["max_torque"], dtype=np.float64).reshape(3))
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(tmax > 0, torque / np.where(tmax > 0, tmax, 1.0), 0.0)
        frac = np.clip(np.nan_to_num(frac, nan=0.0), -1.0, 1.0)
        for j in range(3):
            f = float(frac[j])
            self._bars[j].set_x(min(0.0, f))
            self._bars[j].set_width(abs(f))
            self._t_bar[j].set_text(f"{f:+5.2f}")
        order.extend([self._t_time, self._t_att, self._t_rate, self._t_ref, *self._bars, *self._t_bar])
        return order

    def _render(self, state: dict[str, Any]) -> NDArray[np.uint8]:
        with self._mpl.rc_context(_RC):
            artists = self._update(state)
            canvas = self._canvas
            canvas.restore_region(self._background)
            renderer = canvas.get_renderer()
            for a in artists:
                a.draw(renderer)
            frame = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        w, h = self.size
        if frame.shape != (h, w, 3):  # pragma: no cover - guarded by the +0.01 px in __init__
            out = np.full((h, w, 3), 255, dtype=np.uint8)
            hh, ww = min(h, frame.shape[0]), min(w, frame.shape[1])
            out[:hh, :ww] = frame[:hh, :ww]
            frame = out
        return frame

    def draw(self, state: dict[str, Any]) -> NDArray[np.uint8] | None:
        """Draw ``state``; the ``(H, W, 3)`` uint8 frame for ``"rgb_array"``, None for ``"human"``."""
        if self._closed:
            raise RuntimeError("draw() was called after close().")
        frame = self._render(state)
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    # ------------------------------------------------------------------ human window

    def _open_window(self) -> None:
        """Open the pyplot window, or warn (once per process) and stay off-screen if there is no display."""
        try:
            import matplotlib.pyplot as plt

            backend = str(plt.get_backend())
        except Exception as exc:  # pragma: no cover - pyplot import failures are backend problems
            _warn_off_screen(f"matplotlib.pyplot failed ({type(exc).__name__}: {exc})")
            return
        if _is_non_interactive(backend):
            _warn_off_screen(f"the matplotlib backend {backend!r} is non-interactive")
            return
        w, h = self.size
        try:
            plt.ion()
            win = plt.figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI, facecolor=_BACKGROUND)
            with contextlib.suppress(Exception):  # a window title is cosmetic
                manager: Any = win.canvas.manager
                manager.set_window_title(self.title or "attitude")
            ax = win.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image = ax.imshow(np.full((h, w, 3), 255, dtype=np.uint8), interpolation="nearest", aspect="equal")
            plt.show(block=False)
        except Exception as exc:
            _warn_off_screen(f"the window could not open ({type(exc).__name__}: {exc})")
            return
        self._plt = plt
        self._window = win

    def _show(self, frame: NDArray[np.uint8]) -> None:
        plt = self._plt
        if self._window is None or not plt.fignum_exists(self._window.number):  # off-screen, or closed
            self._window = None  # closed by the user: keep running without a display
            return
        self._image.set_data(frame)
        self._window.canvas.draw_idle()
        wait = 0.001
        if self.fps is not None:
            wait = max(wait, self._last_show + 1.0 / self.fps - _time.perf_counter())
        plt.figure(self._window.number)  # make it the figure pause() updates
        plt.pause(wait)
        self._last_show = _time.perf_counter()

    def close(self) -> None:
        """Close the window (``"human"``) and free the figure; further ``draw`` calls raise."""
        if self._closed:
            return
        self._closed = True
        if self._window is not None and self._plt is not None:
            with contextlib.suppress(Exception):  # closing must not fail
                self._plt.close(self._window)
        self._window = None
        self._image = None
        self._fig.clear()


_warned_off_screen = False


def _warn_off_screen(reason: str) -> None:
    """Say once per process that human frames are drawn but not shown, and why."""
    global _warned_off_screen
    if _warned_off_screen:
        return
    _warned_off_screen = True
    warnings.warn(
        f'render_mode="human" cannot show a window: {reason}. Frames are drawn off-screen and not shown; use '
        'render_mode="rgb_array" to get them, or run with a display and a GUI backend (MPLBACKEND="TkAgg" or "QtAgg").',
        UserWarning,
        stacklevel=4,
    )


def _is_non_interactive(backend: str) -> bool:
    name = backend.lower()
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        non_interactive = {b.lower() for b in backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE)}
    except ImportError:  # matplotlib < 3.9
        non_interactive = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}
    return name in non_interactive
