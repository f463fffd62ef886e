"""Live 3D space-time braid views through viser: :class:`ViserBridge` and :class:`BraidView`.

One :class:`viser.ViserServer` serves every sandbox tab. Each tab's iframe loads viser's own
client with the ``websocket`` URL parameter (a feature of viser's client) pointing at
``ws://<viser host>:<port>/sandbox/<session id>``; viser's websocket server accepts any path,
and the bridge reads the path of the client's websocket request to learn which sandbox session
the client belongs to, then draws that session into the client's own scene
(:attr:`viser.ClientHandle.scene`) and GUI. Nothing is added to the shared server scene, so
every tab sees only its own session.

viser 1.1 exposes no public accessor for a client's request path; :func:`client_request_path`
reads it from the websocket server's live connections (a private attribute). viser is pinned
to 1.1.x and :meth:`ViserBridge.start` checks that the attribute exists, failing loudly (and
the tests failing) if an upgrade removes it.

The picture (time is the vertical axis, ``z = t * z_per_s``):

* one line-segments node per agent, its space-time strand ``(x, y, t)``, updated in place as
  the run grows (downsampled to at most :data:`MAX_STRAND_POINTS` samples);
* the projection line (the braid's x axis, at ``t = 0``) and, on a wall behind the scene
  (``y`` beyond the workspace), every strand projected onto the ``(x, t)`` plane: the braid
  diagram whose crossings are the generators;
* each generator's crossing marked twice: a segment between the two agents at the crossing
  time (orange for ``sigma_i``, violet for ``sigma_i^-1``) and a dot with its label on the wall;
* the camera starts on the ``-y`` side looking along ``+y``, so ``x`` runs to the right and
  time upwards: the braid reads as drawn in the thesis.

Replays (a saved episode, a study stimulus, the session so far) add a timeline slider; a
stimulus' query pair is drawn thick in red and blue, the other agents thin and grey (as the
participants' videos show them).

The page's timeline moves a *time slice* (:meth:`BraidView.set_cursor`): a frame around the
workspace at the cursor's height and the agents' positions at that moment. The view's own
panel has "Fit to view" (the camera frames everything drawn), layer toggles (strands,
projection wall, crossing marks, time slice) and a legend.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Optional, Sequence
from urllib.parse import urlsplit

import numpy as np

from planners.episode import Episode
from planners.errors import SocnavError
from planners.topology import DEFAULT_PROJECTION_ANGLE, Braid
from planners.world import Scenario, Workspace
from server.presentation import agent_colour, word_text
from server.sandbox.analysis import crossing_agents

log = logging.getLogger(__name__)

#: The websocket path prefix that names a sandbox session: ``/sandbox/<session id>``.
SESSION_PATH_PREFIX = "/sandbox/"
#: A strand is drawn from at most this many samples (evenly spaced, the newest kept).
MAX_STRAND_POINTS = 400
#: At most this many crossings get a text label (every crossing gets its marks).
MAX_CROSSING_LABELS = 60
#: At most this many crossings are drawn (the first ones; a random walk of 40 agents can have
#: millions, which no view could show and no message should carry).
MAX_CROSSINGS_DRAWN = 2000
#: Colours of the crossing marks: ``sigma_i`` and ``sigma_i^-1`` (RGB). The agents' colours are
#: :data:`server.presentation.PALETTE`, the palette every page gets from the server.
POSITIVE_COLOUR = (235, 130, 0)
NEGATIVE_COLOUR = (120, 60, 210)
#: Seconds of simulated time per workspace extent on the vertical axis.
SECONDS_PER_EXTENT = 12.0
#: Vertical field of view of the initial camera, degrees.
CAMERA_FOV_DEG = 40.0
#: The live view's time axis (and camera) is laid out for this many seconds, and doubled
#: whenever the run grows past it (the camera follows).
LIVE_HEIGHT_S = 15.0
#: Screen scale of the crossing labels (sigma_i) and of the axis labels (viser's unit: 1 is
#: its default label size).
CROSSING_LABEL_SCALE = 1.0
AXIS_LABEL_SCALE = 0.9
#: A stimulus' query pair: red and blue (RGB), and the grey of the other agents.
QUERY_RED = (215, 40, 40)
QUERY_BLUE = (35, 95, 215)
QUERY_OTHERS = (150, 150, 150)
#: The layers the viewer can toggle: name -> label.
LAYERS = {"strands": "Strands (agents)", "wall": "Projection wall", "crossings": "Crossing marks",
          "slice": "Time slice (the page's cursor)"}
LEGEND = ("**Legend** · time runs upward · coloured lines: each agent's strand (x, y, t) · grey "
          "on the back wall: the strands projected onto x, whose crossings make the braid word · "
          "orange σᵢ / violet σᵢ⁻¹: a crossing (the two agents joined at that time) · frame and "
          "dots: the time slice at the page's timeline cursor")


def client_request_path(server: Any, client_id: int) -> Optional[str]:
    """The path (with query) of viser client ``client_id``'s websocket request, or ``None``.

    Reads viser 1.1's private ``ViserServer._websock_server._live_connections``; see the
    module docstring.
    """
    websock = getattr(server, "_websock_server", None)
    connections = getattr(websock, "_live_connections", None)
    if connections is None:
        return None
    connection = connections.get(client_id)
    request = getattr(connection, "request", None)
    return getattr(request, "path", None)


def client_request_headers(server: Any, client_id: int) -> dict[str, str]:
    """The headers (lower-case names) of viser client ``client_id``'s websocket request (the
    same private attribute as :func:`client_request_path`); empty when unknown."""
    websock = getattr(server, "_websock_server", None)
    connection = (getattr(websock, "_live_connections", None) or {}).get(client_id)
    headers = getattr(getattr(connection, "request", None), "headers", None)
    if headers is None:
        return {}
    return {str(name).lower(): str(value) for name, value in headers.raw_items()}


def host_allowed(host: Optional[str], allowed: Sequence[str]) -> bool:
    """Whether host name ``host`` matches ``allowed`` (names, ``"*"``, or ``"*.example.org"``),
    as Starlette's ``TrustedHostMiddleware`` matches them."""
    if "*" in allowed:
        return True
    if not host:
        return False
    host = host.lower().strip("[]")
    return any(host == pattern.lower().strip("[]")
               or (pattern.startswith("*") and host.endswith(pattern[1:].lower()))
               for pattern in allowed)


def _hostname(value: Optional[str]) -> Optional[str]:
    """The host name of a ``Host`` header (``name[:port]``) or an origin (``scheme://name``)."""
    if not value:
        return None
    try:
        return urlsplit(value if "//" in value else f"//{value}").hostname
    except ValueError:
        return None


def session_id_from_path(path: Optional[str]) -> Optional[str]:
    """``/sandbox/<id>`` (query ignored) -> ``<id>``; ``None`` for any other path."""
    if not path:
        return None
    route = urlsplit(path).path
    if not route.startswith(SESSION_PATH_PREFIX):
        return None
    session_id = route[len(SESSION_PATH_PREFIX):].strip("/")
    return session_id if session_id and all(c.isalnum() or c in "-_" for c in session_id) \
        else None


def replay_braid(episode: Episode) -> tuple[list[tuple[float, int, int, int]], str]:
    """The crossings (at most :data:`MAX_CROSSINGS_DRAWN`, :func:`crossing_agents`) and the
    braid word's text of a replayed episode. CPU-heavy for long, tangled runs: the sandbox
    computes it in the session's worker process, never in the server's."""
    try:
        braid = Braid.from_trajectories(episode.positions, episode.times,
                                        DEFAULT_PROJECTION_ANGLE, perturb_on_coincidence=True)
    except SocnavError as error:
        return [], f"braid undefined: {error}"
    crossings = crossing_agents(braid)
    word = word_text(braid.word)
    if len(crossings) > MAX_CROSSINGS_DRAWN:
        word += f" ({len(crossings)} crossings; the first {MAX_CROSSINGS_DRAWN} are drawn)"
        crossings = crossings[:MAX_CROSSINGS_DRAWN]
    return crossings, word


def _extent(workspace: Workspace) -> tuple[float, float, float, float, float]:
    """``(xmin, ymin, xmax, ymax, extent)`` of a workspace, metres."""
    return (*workspace.bounds(), workspace.extent)


def z_per_second(workspace: Workspace) -> float:
    """Metres of the vertical (time) axis per simulated second."""
    return workspace.extent / SECONDS_PER_EXTENT


def downsample_indices(count: int, limit: int = MAX_STRAND_POINTS) -> np.ndarray:
    """At most ``limit`` indices into ``range(count)``, evenly spread, first and last kept."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, limit).round().astype(int))


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """``(k, 3)`` points -> ``(max(k - 1, 1), 2, 3)`` float32 segments of the polyline (a single
    zero-length segment for one point). A segment with a NaN end (an absent agent) becomes a
    zero-length segment at the first finite point, so nothing is drawn for it."""
    points = np.asarray(points, dtype=np.float32)
    if points.shape[0] < 2:
        segments = np.repeat(points[:1, None, :], 2, axis=1)
    else:
        segments = np.stack([points[:-1], points[1:]], axis=1)
    bad = ~np.isfinite(segments).all(axis=(1, 2))
    if bad.any():
        finite = points[np.isfinite(points).all(axis=1)]
        segments[bad] = finite[0] if finite.shape[0] else 0.0
    return segments


class BraidView:
    """The 3D braid of one sandbox session in one viser client's own scene.

    Args:
        client: a :class:`viser.ClientHandle` (its ``scene``, ``gui`` and ``camera`` are used).
        session_id: the sandbox session drawn.
        on_live: called when the viewer clicks "back to live" (the session redraws).
    """

    def __init__(self, client: Any, session_id: str, *,
                 on_live: Optional[Callable[[], None]] = None) -> None:
        self.client = client
        self.session_id = session_id
        self.mode = "live"
        self.replay_title: Optional[str] = None
        self._on_live = on_live
        self._lock = threading.RLock()
        self._scenario: Optional[Scenario] = None
        self._workspace: Any = None
        self._n = 0
        self._zs = 1.0
        self._wall_y = 0.0
        self._strands: list[Any] = []
        self._nodes: dict[str, Any] = {}
        self._labels: list[Any] = []
        self._crossing_labels: list[Any] = []
        self._label_state: list[tuple[str, tuple[float, ...]]] = []  # what each label shows
        self._gui: list[Any] = []
        self._status: Any = None
        self._slider: Any = None
        self._replay: Optional[tuple[Episode, list[tuple[float, int, int, int]]]] = None
        self._highlight: Optional[tuple[int, int]] = None
        self._height_s = LIVE_HEIGHT_S
        self._axis_labels: list[Any] = []
        self._data: Optional[tuple[np.ndarray, np.ndarray]] = None  # (times, positions) drawn
        self.cursor: Optional[float] = None  #: the page's timeline cursor, seconds
        self.layers = {name: True for name in LAYERS}
        self._layer_boxes: dict[str, Any] = {}
        self._animating = threading.Event()
        self._detached = False
        self.client_gone = False  #: set by the bridge when the viser client disconnected
        self.updates = 0  #: how many times the strands were redrawn (for tests and stats)
        with self._lock:
            self._status = client.gui.add_markdown("**socnav braid** · waiting for a scenario")
            self._controls()

    def _controls(self) -> None:
        """The view's own panel: fit to view, layer toggles, legend (once per client)."""
        gui = self.client.gui
        try:  # a small panel that folds away: the braid keeps the view
            gui.configure_theme(control_width="small",
                                show_share_button=False)
        except Exception:  # noqa: BLE001 - an older client API: its default panel
            pass
        with gui.add_folder("View", expand_by_default=False):
            fit = gui.add_button("Fit to view")
            fit.on_click(lambda _event: self.fit())
            for name, label in LAYERS.items():
                box = gui.add_checkbox(label, True)
                box.on_update(lambda _event, name=name, box=box: self.set_layer(name, box.value))
                self._layer_boxes[name] = box
            self._legend = gui.add_markdown(LEGEND)

    def set_layer(self, name: str, shown: bool) -> None:
        """Show or hide one layer of :data:`LAYERS`."""
        with self._lock:
            self.layers[name] = bool(shown)
            self._apply_layers()

    def _apply_layers(self) -> None:
        show = self.layers
        groups = {"strands": [*self._strands, self._nodes.get("heads")],
                  "wall": [self._nodes.get("shadow")],
                  "slice": [self._nodes.get("slice"), self._nodes.get("slice_heads"),
                            self._nodes.get("slice_label")]}
        for name, handles in groups.items():
            for handle in handles:
                if handle is not None:
                    handle.visible = show[name] and (name != "slice" or self.cursor is not None)
        has_crossings = bool(self._label_state)
        for key in ("crossings", "crossing_dots"):
            node = self._nodes.get(key)
            if node is not None:
                node.visible = show["crossings"] and getattr(self, "_crossings_drawn", False)
        for label in self._crossing_labels:
            label.visible = show["crossings"] and has_crossings

    def fit(self) -> None:
        """Aim the camera so that everything drawn (the whole time axis) is in view."""
        with self._lock:
            if self._workspace is not None:
                top = self._height_s
                if self._data is not None and self._data[0].size:
                    top = max(top, float(self._data[0][-1]))
                self._aim_camera(self._workspace, top)

    # ------------------------------------------------------------------ scene building

    def _clear_scene(self) -> None:
        for handle in [*self._strands, *self._nodes.values(), *self._labels,
                       *self._crossing_labels]:
            try:
                handle.remove()
            except Exception:  # noqa: BLE001 - the client may be gone
                pass
        for handle in self._axis_labels:
            try:
                handle.remove()
            except Exception:  # noqa: BLE001 - the client may be gone
                pass
        self._strands, self._nodes, self._labels, self._crossing_labels = [], {}, [], []
        self._axis_labels, self._label_state, self._data = [], [], None

    def _build(self, workspace: Any, n: int, height_s: float) -> None:
        """Static geometry (workspace outline, projection line, time axis) and empty strands."""
        scene = self.client.scene
        self._clear_scene()
        self._workspace, self._n = workspace, n
        self._zs = z_per_second(workspace)
        xmin, ymin, xmax, ymax, extent = _extent(workspace)
        self._wall_y = ymax + 0.25 * extent
        outline = workspace.outline()  # (k, 2), closed
        ring = np.column_stack([outline, np.zeros(outline.shape[0])])
        self._height_s = height_s
        self._nodes["workspace"] = scene.add_line_segments(
            "/braid/workspace", polyline_segments(ring), (120, 120, 120), thickness=0.015)
        pad = 0.1 * extent
        line = np.array([[[xmin - pad, self._wall_y, 0.0], [xmax + pad, self._wall_y, 0.0]],
                         [[xmin - pad, 0.5 * (ymin + ymax), 0.0],
                          [xmax + pad, 0.5 * (ymin + ymax), 0.0]]], dtype=np.float32)
        self._nodes["projection"] = scene.add_line_segments(
            "/braid/projection_line", line, (20, 20, 20), thickness=0.03)
        self._labels.append(scene.add_label(
            "/braid/projection_label", "projection line (x): strands ordered by x",
            position=(xmax + pad, 0.5 * (ymin + ymax), 0.0), font_screen_scale=AXIS_LABEL_SCALE))
        self._time_axis(height_s)
        empty = np.zeros((1, 2, 3), dtype=np.float32)
        pair = self._highlight
        for i in range(n):
            if pair is None:
                colour, thickness = agent_colour(i), 0.035
            else:
                colour = QUERY_RED if i == pair[0] else QUERY_BLUE if i == pair[1] else QUERY_OTHERS
                thickness = 0.08 if i in pair else 0.02
            self._strands.append(scene.add_line_segments(
                f"/braid/agents/{i}", empty, colour, thickness=thickness))
        frame = np.column_stack([outline, np.zeros(outline.shape[0])])
        self._nodes["slice"] = scene.add_line_segments(
            "/braid/slice", polyline_segments(frame), (30, 30, 30), thickness=0.025,
            visible=False)
        self._nodes["slice_heads"] = scene.add_point_cloud(
            "/braid/slice_heads", np.zeros((1, 3), dtype=np.float32), (30, 30, 30),
            point_size=0.22, point_shape="circle", visible=False)
        self._nodes["slice_label"] = scene.add_label(
            "/braid/slice_label", "t = 0 s", position=(xmax + pad, ymin, 0.0),
            font_screen_scale=AXIS_LABEL_SCALE, anchor="center-left", visible=False)
        self._nodes["shadow"] = scene.add_line_segments(
            "/braid/projection_wall", empty, (170, 170, 170), thickness=0.02)
        self._nodes["heads"] = scene.add_point_cloud(
            "/braid/heads", np.zeros((n, 3), dtype=np.float32),
            np.array([agent_colour(i) for i in range(n)], dtype=np.uint8), point_size=0.18,
            point_shape="circle")
        self._nodes["crossings"] = scene.add_line_segments(
            "/braid/crossings", empty, POSITIVE_COLOUR, thickness=0.02, visible=False)
        self._nodes["crossing_dots"] = scene.add_point_cloud(
            "/braid/crossing_dots", np.zeros((1, 3), dtype=np.float32), POSITIVE_COLOUR,
            point_size=0.12, point_shape="diamond", visible=False)
        self._aim_camera(workspace, height_s)
        self._apply_layers()

    def _time_axis(self, height_s: float) -> None:
        """The time axis on the wall with its ticks and labels, up to ``height_s`` seconds
        (redrawn when a live run outgrows it)."""
        scene = self.client.scene
        for handle in self._axis_labels:
            try:
                handle.remove()
            except Exception:  # noqa: BLE001 - the client may be gone
                pass
        self._axis_labels = []
        xmin, _, _, _, extent = _extent(self._workspace)
        top = max(height_s, 1.0) * self._zs
        axis_x = xmin - 0.1 * extent
        ticks = [[[axis_x, self._wall_y, 0.0], [axis_x, self._wall_y, top]]]
        step = 2.0 if height_s <= 12 else 5.0 if height_s <= 40 else 10.0 if height_s <= 120 \
            else 30.0
        t = 0.0
        while t <= height_s + 1e-9:
            z = t * self._zs
            ticks.append([[axis_x - 0.04 * extent, self._wall_y, z], [axis_x, self._wall_y, z]])
            self._axis_labels.append(scene.add_label(
                f"/braid/tick_{len(self._axis_labels)}", f"{t:g} s",
                position=(axis_x - 0.05 * extent, self._wall_y, z),
                font_screen_scale=AXIS_LABEL_SCALE, anchor="center-right"))
            t += step
        self._nodes["time_axis"] = scene.add_line_segments(
            "/braid/time_axis", np.array(ticks, dtype=np.float32), (60, 60, 60), thickness=0.012)
        self._axis_labels.append(scene.add_label(
            "/braid/time_label", "time ↑", position=(axis_x, self._wall_y, top + 0.04 * extent),
            font_screen_scale=AXIS_LABEL_SCALE))

    def set_cursor(self, t: float) -> None:
        """Mark the time slice at ``t`` seconds (the page's timeline cursor): a frame around
        the workspace at that height and the agents' positions then; in a replay the strands
        are drawn up to ``t`` (the slider follows)."""
        with self._lock:
            self.cursor = float(t)
            if self._detached or self.client_gone or "slice" not in self._nodes:
                return
            if self.mode == "replay" and self._slider is not None \
                    and abs(float(self._slider.value) - self.cursor) > 1e-6:
                self._slider.value = min(self.cursor, float(self._slider.max))
            self._draw_slice()

    def _draw_slice(self) -> None:
        if self.cursor is None or self._data is None or "slice" not in self._nodes:
            return
        times, positions = self._data
        t = min(self.cursor, float(times[-1]))
        z = t * self._zs
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 1))
        here = positions[k]
        shown = np.isfinite(here[:, 0])
        points = np.column_stack([here[shown], np.full(int(shown.sum()), z)]).astype(np.float32)
        colours = np.array([self._strand_colour(i) for i in np.flatnonzero(shown)],
                           dtype=np.uint8).reshape(-1, 3)
        self._nodes["slice"].position = (0.0, 0.0, z)
        if points.shape[0]:
            self._nodes["slice_heads"].points = points
            self._nodes["slice_heads"].colors = colours
        label = self._nodes["slice_label"]
        label.text = f"t = {t:.1f} s"
        label.position = (label.position[0], label.position[1], z)
        self._apply_layers()

    def _strand_colour(self, i: int) -> tuple[int, int, int]:
        pair = self._highlight
        if pair is None:
            return agent_colour(i)
        return QUERY_RED if i == pair[0] else QUERY_BLUE if i == pair[1] else QUERY_OTHERS

    def _aim_camera(self, workspace: Any, height_s: float) -> None:
        """From the ``-y`` side, a little to the right and above, looking at the braid's middle:
        x runs to the right and time upwards, as the braid is drawn; the braid fills the
        view's height (vertical field of view :data:`CAMERA_FOV_DEG`)."""
        xmin, ymin, xmax, ymax, extent = _extent(workspace)
        height = max(height_s, 4.0) * self._zs
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        half_fov = math.radians(CAMERA_FOV_DEG) / 2.0
        distance = 0.58 * max(height + 0.25 * extent, 0.8 * extent) / math.tan(half_fov) \
            + 0.5 * extent
        middle = 0.5 * height
        camera = self.client.camera
        try:
            camera.fov = math.radians(CAMERA_FOV_DEG)
            camera.position = (cx + 0.2 * distance, cy - distance, middle + 0.12 * distance)
            camera.look_at = (cx, cy, middle)
            camera.up_direction = (0.0, 0.0, 1.0)
        except (AssertionError, ValueError):  # no camera state yet (a client that never sent one)
            pass

    def _draw(self, times: np.ndarray, positions: np.ndarray,
              crossings: list[tuple[float, int, int, int]] | tuple, until: float) -> None:
        """Redraw strands, heads, wall projection and crossings up to time ``until``."""
        if not self._strands or positions.shape[1] != self._n:
            return
        keep = int(np.searchsorted(times, until + 1e-9, side="right"))
        keep = max(1, min(keep, times.shape[0]))
        t, pos = times[:keep], positions[:keep]
        self._data = (times, positions)
        idx = downsample_indices(keep)
        z = t[idx] * self._zs
        shadow = []
        for i, handle in enumerate(self._strands):
            xyz = np.column_stack([pos[idx, i, 0], pos[idx, i, 1], z])
            handle.points = polyline_segments(xyz)
            wall = xyz.copy()
            wall[:, 1] = self._wall_y
            shadow.append(polyline_segments(wall))
        self._nodes["shadow"].points = np.concatenate(shadow, axis=0)
        present = np.isfinite(pos[-1, :, 0])
        heads = np.column_stack([pos[-1, present], np.full(int(present.sum()), t[-1] * self._zs)])
        if heads.shape[0]:
            self._nodes["heads"].points = heads.astype(np.float32)
            self._nodes["heads"].colors = np.array(
                [self._strand_colour(i) for i in np.flatnonzero(present)], dtype=np.uint8)
        shown = [c for c in crossings[:MAX_CROSSINGS_DRAWN]
                 if math.isfinite(c[0]) and c[0] <= until + 1e-9]
        self._draw_crossings(times, positions, shown)
        self._draw_slice()
        self.updates += 1

    def _draw_crossings(self, times: np.ndarray, positions: np.ndarray,
                        crossings: list[tuple[float, int, int, int]]) -> None:
        """Every crossing's segment between its two agents and its dot on the wall, computed
        for all crossings at once (a 40-agent run has a thousand); labels are sent only when
        they change."""
        node, dot_node = self._nodes["crossings"], self._nodes["crossing_dots"]
        self._crossings_drawn = bool(crossings)
        if not crossings:
            node.visible = False
            dot_node.visible = False
            dots = np.zeros((0, 3))
        else:
            table = np.asarray(crossings, dtype=float)
            tc, a, b, g = table[:, 0], table[:, 1].astype(int), table[:, 2].astype(int), table[:, 3]
            # linear interpolation of the two agents' positions at each crossing time
            k = np.clip(np.searchsorted(times, tc, side="right"), 1, max(1, times.shape[0] - 1))
            if times.shape[0] > 1:
                span = np.maximum(times[k] - times[k - 1], 1e-12)
                f = np.clip((tc - times[k - 1]) / span, 0.0, 1.0)[:, None]
                pa = positions[k - 1, a] * (1 - f) + positions[k, a] * f
                pb = positions[k - 1, b] * (1 - f) + positions[k, b] * f
            else:
                pa, pb = positions[0, a], positions[0, b]
            z = tc * self._zs
            segments = np.stack([np.column_stack([pa, z]), np.column_stack([pb, z])], axis=1)
            colour = np.where(g[:, None] > 0, np.array(POSITIVE_COLOUR), np.array(NEGATIVE_COLOUR))
            dots = np.column_stack([0.5 * (pa[:, 0] + pb[:, 0]),
                                    np.full(tc.shape, self._wall_y - 0.01), z])
            node.points = segments.astype(np.float32)
            node.colors = np.repeat(colour[:, None, :], 2, axis=1).astype(np.uint8)
            node.visible = self.layers["crossings"]
            dot_node.points = dots.astype(np.float32)
            dot_node.colors = colour.astype(np.uint8)
            dot_node.visible = self.layers["crossings"]
        wanted = min(len(crossings), MAX_CROSSING_LABELS)
        labels = self._crossing_labels
        while len(labels) > wanted:
            labels.pop().remove()
            self._label_state.pop()
        for k in range(wanted):
            text = word_text((int(crossings[k][3]),))
            position = tuple(round(float(x), 4) for x in dots[k])
            if k < len(labels):
                if self._label_state[k] != (text, position):
                    labels[k].text = text
                    labels[k].position = position
                    self._label_state[k] = (text, position)
            else:
                labels.append(self.client.scene.add_label(
                    f"/braid/crossing_labels/{k}", text, position=position,
                    font_screen_scale=CROSSING_LABEL_SCALE, anchor="bottom-center",
                    visible=self.layers["crossings"]))
                self._label_state.append((text, position))

    # ------------------------------------------------------------------ the session's calls

    def load(self, scenario: Scenario) -> None:
        """A new scenario in the session: rebuild the live scene (unless replaying)."""
        with self._lock:
            self._scenario = scenario
            if self._detached or self.client_gone or self.mode != "live":
                return
            self._build(scenario.workspace, scenario.n, min(scenario.time_limit, LIVE_HEIGHT_S))
            self._status.content = (f"**Live** · {scenario.name} · {scenario.n} agents · "
                                    f"time runs upward")

    def live(self, data: Any) -> None:
        """Redraw the live run (a :class:`server.sandbox.session.LiveData`)."""
        with self._lock:
            if self._detached or self.client_gone or self.mode != "live":
                return
            if self._scenario is not None and (not self._strands
                                               or data.positions.shape[1] != self._n):
                self._build(self._scenario.workspace, self._scenario.n,
                            min(self._scenario.time_limit, LIVE_HEIGHT_S))
            now = float(data.times[-1])
            if now > self._height_s and self._workspace is not None:  # the run outgrew the view
                self._height_s = min(max(2.0 * self._height_s, now), max(
                    now, float(self._scenario.time_limit) if self._scenario else now))
                self._time_axis(self._height_s)
                self._aim_camera(self._workspace, self._height_s)
            self._draw(data.times, data.positions, data.crossings, float(data.times[-1]))
            self._status.content = (f"**Live** · t = {data.times[-1]:.1f} s · "
                                    f"{len(data.crossings)} crossings")

    def replay(self, episode: Episode, title: str, *,
               braid: Optional[tuple[list[tuple[float, int, int, int]], str]] = None,
               highlight: Optional[Sequence[int]] = None) -> None:
        """Show a recorded episode with a timeline slider (the live run waits). ``braid``:
        its :func:`replay_braid`, computed here when not given; ``highlight``: a query pair
        ``(red, blue)`` drawn thick in red and blue."""
        crossings, word = braid if braid is not None else replay_braid(episode)
        with self._lock:
            if self._detached or self.client_gone:
                return
            self._stop_animation()
            self._remove_gui()
            self.mode = "replay"
            self.replay_title = title
            self._replay = (episode, crossings)
            pair = tuple(int(i) for i in highlight) if highlight is not None else None
            self._highlight = pair if pair and len(pair) == 2 and max(pair) < episode.n else None
            duration = max(float(episode.duration), float(episode.scenario.dt))
            self._build(episode.scenario.workspace, episode.n, duration)
            for name, i in zip(("red", "blue"), self._highlight or ()):
                end = episode.positions[-1, i]
                self._labels.append(self.client.scene.add_label(
                    f"/braid/query_{name}", f"query pair: {name} (agent {i})",
                    position=(float(end[0]), float(end[1]), duration * self._zs),
                    font_screen_scale=AXIS_LABEL_SCALE, anchor="bottom-center"))
            query = "" if self._highlight is None else (
                f"\n\nquery pair: **red** = agent {self._highlight[0]}, **blue** = agent "
                f"{self._highlight[1]} (the others grey)")
            self._status.content = (f"**Replay** · {title} · {episode.n} agents · "
                                    f"{episode.duration:.1f} s\n\nbraid: {word}{query}")
            gui = self.client.gui
            self._slider = gui.add_slider("time (s)", min=0.0, max=round(duration, 3),
                                          step=float(episode.scenario.dt),
                                          initial_value=round(duration, 3))
            self._slider.on_update(lambda _event: self._scrub())
            play = gui.add_button("Play from start")
            play.on_click(lambda _event: self._animate())
            back = gui.add_button("Back to live")
            back.on_click(lambda _event: self._back_to_live())
            self._gui = [self._slider, play, back]
            self._draw(episode.times, episode.positions, crossings, duration)

    def set_time(self, t: float) -> None:
        """Move the replay's timeline slider to ``t`` seconds (redraws)."""
        with self._lock:
            if self._slider is not None:
                self._slider.value = float(t)

    def _scrub(self) -> None:
        with self._lock:
            if self._replay is None or self._slider is None:
                return
            episode, crossings = self._replay
            self._draw(episode.times, episode.positions, crossings, float(self._slider.value))

    def _animate(self) -> None:
        if self._replay is None:
            return
        self._stop_animation()
        self._animating.set()
        episode = self._replay[0]

        def run() -> None:
            started = time.monotonic()
            while self._animating.is_set() and not self._detached:
                t = min(time.monotonic() - started, episode.duration)
                self.set_time(round(t, 3))
                if t >= episode.duration:
                    break
                time.sleep(0.05)
            self._animating.clear()

        threading.Thread(target=run, name=f"braid-replay-{self.session_id[:6]}",
                         daemon=True).start()

    def _stop_animation(self) -> None:
        self._animating.clear()

    def _back_to_live(self) -> None:
        self.leave_replay()
        if self._on_live is not None:
            self._on_live()

    def _remove_gui(self) -> None:
        for handle in self._gui:
            try:
                handle.remove()
            except Exception:  # noqa: BLE001
                pass
        self._gui, self._slider = [], None

    def leave_replay(self) -> None:
        """Back to the live run (the session pushes its state next)."""
        with self._lock:
            self._stop_animation()
            self._remove_gui()
            self._replay = None
            self._highlight = None
            self.replay_title = None
            if self.mode != "live":
                self.mode = "live"
                self._strands = []  # rebuilt for the live scenario on the next live()
                self._clear_scene()
                if self._scenario is not None and not self._detached:
                    self.load(self._scenario)

    def detach(self) -> None:
        """The session ended: clear the scene and say so."""
        with self._lock:
            self._detached = True
            self._stop_animation()
            if self.client_gone:
                return
            self._remove_gui()
            self._clear_scene()
            try:
                self._status.content = "**The sandbox session ended.** Reload the sandbox page."
            except Exception:  # noqa: BLE001
                pass

    @property
    def strand_names(self) -> list[str]:
        """Scene names of the agents' strand nodes (one per agent)."""
        return [f"/braid/agents/{i}" for i in range(len(self._strands))]

    def strand_points(self, i: int) -> np.ndarray:
        """The current segments ``(S, 2, 3)`` of agent ``i``'s strand."""
        return np.asarray(self._strands[i].points)


@contextmanager
def _quiet_rich() -> Iterator[None]:
    """Send what :func:`rich.print` prints meanwhile to nowhere: viser 1.1 prints a panel
    advertising its own port at start, which shows nothing useful on its own (the 3D view is
    used inside ``/sandbox``). Only rich's global console is swapped; other output is kept."""
    import io

    try:
        import rich
        from rich.console import Console
    except ImportError:
        yield
        return
    saved = getattr(rich, "_console", None)
    rich._console = Console(file=io.StringIO())
    try:
        yield
    finally:
        rich._console = saved


class ViserBridge:
    """Owns the :class:`viser.ViserServer` and pairs its clients with sandbox sessions.

    Args:
        resolve: ``session id -> SandboxSession | None``.
        host: where viser listens (default loopback only).
        port: its port; ``0`` picks a free one; a taken port makes viser try the next ones.
        public_url: the base URL browsers reach viser at (default ``http://<the page's host
            name>:<port>``).
        allowed_hosts: host names a client's websocket request may carry in ``Host`` and in
            ``Origin`` (a browser's page must come from one of them); ``"*"`` allows any. A
            refused client is paired with no session and sees only a refusal.
    """

    def __init__(self, resolve: Callable[[str], Any], *, host: str = "127.0.0.1", port: int = 8080,
                 public_url: Optional[str] = None,
                 allowed_hosts: Sequence[str] = ("*",)) -> None:
        self._resolve = resolve
        self.allowed_hosts = tuple(allowed_hosts)
        self.host = host
        self.requested_port = port
        self.public_url = public_url
        self.server: Any = None
        self._views: dict[int, BraidView] = {}
        self._lock = threading.Lock()

    @property
    def running(self) -> bool:
        return self.server is not None

    @property
    def port(self) -> Optional[int]:
        return self.server.get_port() if self.server is not None else None

    def start(self) -> "ViserBridge":
        """Start viser (its own thread and event loop)."""
        try:
            import viser
        except ImportError as error:  # a required dependency; say so plainly
            raise SocnavError(f"viser is not installed ({error}); pip install 'viser>=1.1.1,<1.2'"
                              ) from None
        with _quiet_rich():  # viser prints a banner of its port whatever `verbose` says
            server = viser.ViserServer(host=self.host, port=self.requested_port,
                                       label="socnav · space-time braid", verbose=False)
        if getattr(getattr(server, "_websock_server", None), "_live_connections", None) is None:
            server.stop()
            raise SocnavError(f"viser {viser.__version__} does not keep its clients' websocket "
                              f"requests where the sandbox reads them; pin viser 1.1.x")
        server.scene.set_up_direction("+z")
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self.server = server
        log.info("viser listening on %s:%s", self.host, server.get_port())
        return self

    def stop(self) -> None:
        server, self.server = self.server, None
        with self._lock:
            self._views.clear()
        if server is not None:
            with _quiet_rich():  # viser's "(viser) Server stopped"
                server.stop()

    def base_url(self, page_host: Optional[str] = None) -> Optional[str]:
        """Where browsers reach viser: ``public_url``, else ``http://<page_host>:<port>`` — the
        host name the page was requested at (validated by the app's host allowlist), so a
        remote browser reaches the server it loaded the page from — or, without a page,
        viser's own host."""
        if self.server is None:
            return None
        if self.public_url:
            return self.public_url.rstrip("/")
        host = page_host or self.host
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    def url_for(self, session_id: str, page_host: Optional[str] = None) -> Optional[str]:
        """The iframe URL of session ``session_id``'s 3D view."""
        base = self.base_url(page_host)
        if base is None:
            return None
        split = urlsplit(base)
        scheme = "wss" if split.scheme == "https" else "ws"
        socket_url = f"{scheme}://{split.netloc}{split.path.rstrip('/')}" \
                     f"{SESSION_PATH_PREFIX}{session_id}"
        return f"{base}/?websocket={socket_url}&hideViserLogo"

    def views_of(self, session_id: str) -> list[BraidView]:
        with self._lock:
            return [v for v in self._views.values() if v.session_id == session_id]

    def refusal(self, client_id: int) -> Optional[str]:
        """Why client ``client_id``'s websocket request is refused, or ``None``: its ``Host``
        is not an allowed host, or its ``Origin`` (a browser's page) is not one — with any
        host allowed (``"*"``), the page's host name must be the one viser was reached at."""
        headers = client_request_headers(self.server, client_id)
        host = _hostname(headers.get("host"))
        if not host_allowed(host, self.allowed_hosts):
            return f"the host {headers.get('host')!r} is not one this server answers to"
        origin = headers.get("origin")
        if origin is not None:
            page = _hostname(origin)
            same_site = page is not None and host is not None and page.lower() == host.lower()
            allowed = same_site if "*" in self.allowed_hosts else \
                host_allowed(page, self.allowed_hosts)
            if not allowed:
                return f"pages from {origin!r} may not open this server's 3D views"
        return None

    def _on_connect(self, client: Any) -> None:
        refused = self.refusal(client.client_id)
        if refused is not None:
            log.warning("viser client refused: %s", refused)
            client.gui.add_markdown(f"**Refused:** {refused}.")
            return
        session_id = session_id_from_path(client_request_path(self.server, client.client_id))
        session = self._resolve(session_id) if session_id else None
        if session is None:
            client.gui.add_markdown(
                "**No sandbox session here.** Open the 3D view from the sandbox page "
                "(`/sandbox`); this view shows the session that page runs.")
            return
        view = BraidView(client, session_id, on_live=session.show_live)
        with self._lock:
            self._views[client.client_id] = view
        session.add_view(view)

    def _on_disconnect(self, client: Any) -> None:
        with self._lock:
            view = self._views.pop(client.client_id, None)
        if view is None:
            return
        view.client_gone = True
        session = self._resolve(view.session_id)
        if session is not None:
            session.remove_view(view)
