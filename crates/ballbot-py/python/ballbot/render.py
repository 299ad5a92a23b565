"""Pictures of a ballbot's state: a side view and a top view, drawn with
matplotlib (``pip install 'ballbot[render]'``) into an RGB array.

:func:`draw` is what the Gymnasium environments' ``render()`` returns in
``render_mode="rgb_array"``; the same state gives the same pixels.

- **Side view** (left, looking along +y, the robot kept in the middle): the
  floor, the ball, the body (a bar from the ball centre along the body's z
  axis, twice the centre-of-mass height long, its centre of mass marked),
  and the wheels on the ball.
- **Top view** (right, the whole arena): the arena's edge, the ball, the
  body's axis as seen from above (the tilt's direction and size), the
  wheels at their azimuths, and the heading (the body's x axis).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from ballbot._ballbot import Ballbot

__all__ = ["HEIGHT", "WIDTH", "draw"]

#: Size of a picture (pixels).
WIDTH, HEIGHT = 640, 320
_DPI = 80

_BALL, _BODY, _WHEEL, _FLOOR = "#4c72b0", "#dd8452", "#333333", "#999999"


def _matplotlib() -> tuple[Any, Any, Any]:
    """matplotlib's Agg canvas, Figure and Circle (no pyplot: no global
    state), or an ImportError saying how to install matplotlib."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle
    except ImportError as missing:
        raise ImportError("rendering a ballbot needs matplotlib: pip install 'ballbot[render]'") from missing
    return FigureCanvasAgg, Figure, Circle


def _rotation(psi_x: float, psi_y: float, psi_z: float) -> npt.NDArray[np.float64]:
    """The body orientation ``Rx(psi_x) Ry(psi_y) Rz(psi_z)``."""
    cx, sx = math.cos(psi_x), math.sin(psi_x)
    cy, sy = math.cos(psi_y), math.sin(psi_y)
    cz, sz = math.cos(psi_z), math.sin(psi_z)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


def draw(model: Ballbot, state: npt.ArrayLike, *, arena: float) -> npt.NDArray[np.uint8]:
    """The side and top views of ``model`` in ``state`` ``(10,)`` as an
    ``(HEIGHT, WIDTH, 3)`` uint8 RGB array; ``arena`` (m) is the half-width
    of the square the top view shows."""
    canvas_class, figure_class, circle = _matplotlib()
    x = np.asarray(state, dtype=np.float64)
    p = model.params
    r_b, r_w, l_com = p["ball_radius"], p["wheel_radius"], p["body_com_height"]
    zenith = p["contact_zenith"]
    rot = _rotation(x[2], x[3], x[4])
    centre = np.array([x[0], x[1], r_b])
    top = centre + rot @ np.array([0.0, 0.0, 2.0 * l_com])
    com = centre + rot @ np.array([0.0, 0.0, l_com])
    heading = centre + rot @ np.array([r_b + r_w, 0.0, 0.0])
    d = r_b + r_w
    wheels = [
        centre + rot @ (d * np.array([math.sin(zenith) * math.cos(a), math.sin(zenith) * math.sin(a), math.cos(zenith)]))
        for a in model.wheel_azimuths
    ]

    fig = figure_class(figsize=(WIDTH / _DPI, HEIGHT / _DPI), dpi=_DPI)
    canvas = canvas_class(fig)
    side, plan = fig.subplots(1, 2)
    reach = 2.0 * l_com + r_b

    side.set_title("side (x, z)", fontsize=9)
    side.set_xlim(x[0] - 0.6 * reach, x[0] + 0.6 * reach)
    side.set_ylim(-0.05 * reach, 1.15 * reach)
    side.axhline(0.0, color=_FLOOR, linewidth=2)
    side.add_patch(circle((centre[0], centre[2]), r_b, color=_BALL))
    side.plot([centre[0], top[0]], [centre[2], top[2]], color=_BODY, linewidth=6, solid_capstyle="round")
    side.plot([com[0]], [com[2]], "o", color=_WHEEL, markersize=4)
    for w in wheels:
        side.add_patch(circle((w[0], w[2]), r_w, color=_WHEEL))

    plan.set_title("top (x, y)", fontsize=9)
    plan.set_xlim(-arena, arena)
    plan.set_ylim(-arena, arena)
    plan.add_patch(circle((centre[0], centre[1]), r_b, color=_BALL, alpha=0.6))
    plan.plot([centre[0], top[0]], [centre[1], top[1]], color=_BODY, linewidth=3)
    plan.plot([centre[0], heading[0]], [centre[1], heading[1]], color=_WHEEL, linewidth=1)
    for w in wheels:
        plan.add_patch(circle((w[0], w[1]), r_w, color=_WHEEL))

    for ax in (side, plan):
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    canvas.draw()
    return np.array(canvas.buffer_rgba())[:, :, :3]

