"""Overlays drawn with OpenCV on rendered frames: path, TRG edges, encounters, barriers, HUD.

Everything is drawn in world coordinates and mapped to pixels by :class:`CameraProjection`, built from the
camera pose MuJoCo computed for the frame (``data.cam_xpos``, ``data.cam_xmat``) and the model's ``cam_fovy``
and ``cam_projection``. The mapping is MuJoCo's own: the camera looks along its ``-z`` axis with ``x`` to the
right and ``y`` up; a perspective camera has the focal length ``f = (H / 2) / tan(fovy / 2)`` pixels, an
orthographic one ``H / fovy`` pixels per metre (``fovy`` is then the vertical extent in metres). Pixel
coordinates ``(u, v)`` are continuous, with pixel ``i`` covering ``[i, i + 1)``, so the top camera's mapping is
exact to the pixel. Lines are clipped at the near plane before projection, so a chase view never draws a
segment that passes behind the camera.

Colours are RGB tuples (frames are RGB; OpenCV does not care about channel order).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from usv_mj.colregs import ENCOUNTER_NAMES, Encounter

WAYPOINT_RGB = (255, 215, 0)
CURRENT_WAYPOINT_RGB = (255, 0, 255)
PATH_RGB = (235, 235, 235)
EGO_RGB = (0, 255, 140)
TRAFFIC_RGB = (255, 255, 255)
BARRIER_RGB = (255, 0, 90)
PROPOSAL_RGB = (255, 255, 140)
OBSTACLE_EDGE_RGB = (200, 170, 120)
VESSEL_EDGE_RGB = (170, 170, 190)
MAP_EDGE_RGB = (120, 140, 160)
#: TRG ego-vessel edge and label colour by the ego's encounter code with that vessel.
ENCOUNTER_RGB: dict[int, tuple[int, int, int]] = {
    Encounter.NONE: (160, 200, 255),
    Encounter.HEAD_ON: (255, 70, 70),
    Encounter.CROSSING_GIVE_WAY: (255, 150, 0),
    Encounter.CROSSING_STAND_ON: (80, 230, 80),
    Encounter.OVERTAKING: (0, 220, 255),
    Encounter.OVERTAKEN: (170, 130, 255),
}
_FONT = cv2.FONT_HERSHEY_SIMPLEX
_SHIFT = 4  # OpenCV fixed-point bits: sub-pixel line positions
_SCALE = 1 << _SHIFT


@dataclasses.dataclass(frozen=True)
class CameraProjection:
    """World (MuJoCo x east, y north, z up) to pixel mapping of one camera at one frame."""

    position: np.ndarray
    """Camera position in the world (3,)."""
    rotation: np.ndarray
    """Camera axes as the columns of a (3, 3) matrix (MuJoCo's ``cam_xmat``)."""
    fovy: float
    """Vertical field of view: degrees (perspective) or metres (orthographic)."""
    orthographic: bool
    width: int
    height: int
    near: float = 0.1
    """Points closer than this (m, along the view axis) are behind the image plane."""

    @classmethod
    def from_data(cls, model, data, camera_id: int, width: int, height: int) -> CameraProjection:
        """The projection of camera ``camera_id`` after ``mj_camlight`` (any MuJoCo forward call)."""
        return cls(position=data.cam_xpos[camera_id].copy(), rotation=data.cam_xmat[camera_id].reshape(3, 3).copy(),
                   fovy=float(model.cam_fovy[camera_id]), orthographic=bool(model.cam_projection[camera_id]),
                   width=width, height=height, near=float(model.vis.map.znear * model.stat.extent))

    def to_camera(self, xyz: np.ndarray) -> np.ndarray:
        """Camera-frame coordinates (..., 3) of world points (..., 3); the view axis is ``-z``."""
        return (np.asarray(xyz, float) - self.position) @ self.rotation

    def _pixels(self, cam: np.ndarray) -> np.ndarray:
        half_w, half_h = 0.5 * self.width, 0.5 * self.height
        if self.orthographic:
            scale = self.height / self.fovy
            return np.stack([half_w + scale * cam[..., 0], half_h - scale * cam[..., 1]], axis=-1)
        focal = half_h / np.tan(np.deg2rad(0.5 * self.fovy))
        depth = np.maximum(-cam[..., 2], 1e-9)
        return np.stack([half_w + focal * cam[..., 0] / depth, half_h - focal * cam[..., 1] / depth], axis=-1)

    def project(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates ``(u, v)`` (..., 2) of world points and whether each is in front of the camera."""
        cam = self.to_camera(xyz)
        return self._pixels(cam), -cam[..., 2] > self.near

    def segments(self, start: np.ndarray, end: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Pixel segments of world segments ``start[i] -> end[i]`` (P, 3), clipped at the near plane."""
        a, b = self.to_camera(start), self.to_camera(end)
        out = []
        for pa, pb in zip(a, b):
            if not (np.isfinite(pa).all() and np.isfinite(pb).all()):
                continue
            da, db = -pa[2] - self.near, -pb[2] - self.near
            if da < 0 and db < 0:
                continue
            if da < 0 or db < 0:
                crossing = pa + (pb - pa) * (da / (da - db))
                pa, pb = (crossing, pb) if da < 0 else (pa, crossing)
            ua, ub = self._pixels(np.stack([pa, pb]))
            clipped = _clip_to_rect(ua, ub, self.width, self.height)
            if clipped is not None:
                out.append(clipped)
        return out


def _clip_to_rect(a: np.ndarray, b: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Liang-Barsky clip of a pixel segment to the image grown by one image size on each side."""
    lo, hi = np.array([-width, -height], float), np.array([2.0 * width, 2.0 * height])
    t0, t1, d = 0.0, 1.0, b - a
    for axis in (0, 1):
        for p, q in ((-d[axis], a[axis] - lo[axis]), (d[axis], hi[axis] - a[axis])):
            if p == 0.0:
                if q < 0.0:
                    return None
                continue
            t = q / p
            if p < 0.0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    return None if t0 > t1 else (a + t0 * d, a + t1 * d)


def _near_image(uv: np.ndarray, proj: CameraProjection) -> bool:
    """Whether a pixel position lies within one image size of the image (drawable without overflow)."""
    return bool(-proj.width <= uv[0] <= 2 * proj.width and -proj.height <= uv[1] <= 2 * proj.height)


def _fixed(uv: np.ndarray) -> tuple[int, int]:
    """OpenCV fixed-point point of a continuous pixel coordinate (pixel centres at ``i + 0.5``)."""
    return int(round((uv[0] - 0.5) * _SCALE)), int(round((uv[1] - 0.5) * _SCALE))


def world_points(north_east: np.ndarray, z: float = 0.0) -> np.ndarray:
    """MuJoCo world points (..., 3) from ``[north, east]`` (..., 2) at height ``z``."""
    ne = np.asarray(north_east, float)
    return np.stack([ne[..., 1], ne[..., 0], np.full(ne.shape[:-1], z)], axis=-1)


def draw_polyline(img: np.ndarray, proj: CameraProjection, north_east: np.ndarray, rgb, thickness: int = 1,
                  closed: bool = False) -> None:
    """A world polyline through ``[north, east]`` points (P, 2) on the sea surface."""
    pts = world_points(north_east)
    if len(pts) < 2:
        return
    ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
    for ua, ub in proj.segments(pts[: len(ends)], ends):
        cv2.line(img, _fixed(ua), _fixed(ub), rgb, thickness, cv2.LINE_AA, _SHIFT)


def draw_circle(img: np.ndarray, proj: CameraProjection, centre_ne: np.ndarray, radius: float, rgb,
                thickness: int = 1) -> None:
    """A world circle on the sea surface, as a 48-gon (exact shape in any camera)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    ring = np.asarray(centre_ne, float) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    draw_polyline(img, proj, ring, rgb, thickness, closed=True)


def draw_dot(img: np.ndarray, proj: CameraProjection, north_east: np.ndarray, radius_px: int, rgb,
             thickness: int = -1) -> np.ndarray | None:
    """A pixel-sized disc at a world point; returns its pixel position (None when behind the camera)."""
    uv, visible = proj.project(world_points(north_east))
    if not visible or not np.isfinite(uv).all():
        return None
    if -radius_px <= uv[0] <= proj.width + radius_px and -radius_px <= uv[1] <= proj.height + radius_px:
        cv2.circle(img, _fixed(uv), radius_px * _SCALE, rgb, thickness, cv2.LINE_AA, _SHIFT)
    return uv


def hull_outline(eta: np.ndarray, length: float, beam: float) -> np.ndarray:
    """``[north, east]`` (5, 2) of a pointed hull outline (bow, shoulders, stern corners) at pose ``eta``."""
    north, east, psi = eta
    body = np.array([[0.5, 0.0], [0.2, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.2, -0.5]]) * [length, beam]
    forward, starboard = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    return np.array([north, east]) + body[:, :1] * forward + body[:, 1:] * starboard


def draw_vessel(img: np.ndarray, proj: CameraProjection, eta: np.ndarray, length: float, beam: float, rgb,
                min_px: int) -> np.ndarray | None:
    """The hull outline, or an arrowhead ``min_px`` long pointing to the bow where the hull is smaller on screen.

    Returns the pixel position of the vessel's centre, or None when it is behind the camera or far off screen.
    """
    outline = hull_outline(eta, length, beam)
    uv, visible = proj.project(world_points(outline))
    centre, centre_visible = proj.project(world_points(eta[:2]))
    if not centre_visible or not _near_image(centre, proj):
        return None
    bow_stern = 0.5 * (uv[2] + uv[3])
    axis = uv[0] - bow_stern
    size = float(np.hypot(*axis))
    if visible.all() and size >= min_px:
        cv2.polylines(img, [np.round((uv - 0.5) * _SCALE).astype(np.int32)], True, rgb, 1, cv2.LINE_AA, _SHIFT)
        return centre
    direction = axis / size if size > 1e-6 else np.array([0.0, -1.0])
    normal = np.array([-direction[1], direction[0]])
    dart = centre + min_px * np.array([0.6 * direction, -0.4 * direction + 0.32 * normal, -0.15 * direction,
                                       -0.4 * direction - 0.32 * normal])  # a notched arrowhead: bow unambiguous
    cv2.fillPoly(img, [np.round((dart - 0.5) * _SCALE).astype(np.int32)], rgb, cv2.LINE_AA, _SHIFT)
    return centre


def put_text(img: np.ndarray, text: str, origin: tuple[float, float], rgb, scale: float = 0.45,
             panel: bool = True) -> None:
    """Text, by default on a translucent dark panel; ``origin`` is the baseline's left end in pixels."""
    org = (int(origin[0]), int(origin[1]))
    if panel:
        (tw, th), base = cv2.getTextSize(text, _FONT, scale, 1)
        shade(img, org[0] - 2, org[1] - th - 3, org[0] + tw + 2, org[1] + base + 1)
    cv2.putText(img, text, org, _FONT, scale, rgb, 1, cv2.LINE_AA)


def shade(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, alpha: float = 0.55) -> None:
    """Darkens the pixel box ``[x0, x1) x [y0, y1)`` (a translucent panel behind text)."""
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, img.shape[1]), min(y1, img.shape[0])
    if x1 > x0 and y1 > y0:
        img[y0:y1, x0:x1] = (img[y0:y1, x0:x1] * (1.0 - alpha)).astype(np.uint8)


def draw_trg_edges(img: np.ndarray, proj: CameraProjection, positions: np.ndarray, adjacency: np.ndarray,
                   valid: np.ndarray, encounter: np.ndarray, num_vessels: int) -> None:
    """TRG edges between entity positions (N, 2) [north, east], one line per undirected pair.

    Entities ``0 .. num_vessels - 1`` are the vessel slots (0 the ego, usv_mj.tasks.trg's layout), the rest static
    obstacles. Ego-vessel edges take the colour of the ego's encounter with that vessel, vessel-vessel and
    obstacle edges fixed colours.
    """
    upper = np.triu(np.asarray(adjacency, bool), k=1) & valid[:, None] & valid[None, :]
    for i, j in zip(*np.nonzero(upper)):
        if i == 0 and j < num_vessels:
            rgb = ENCOUNTER_RGB.get(int(encounter[j]), ENCOUNTER_RGB[Encounter.NONE])
        elif j >= num_vessels:
            rgb = OBSTACLE_EDGE_RGB
        else:
            rgb = VESSEL_EDGE_RGB
        draw_polyline(img, proj, positions[[i, j]], rgb, 1)


def encounter_label(slot: int, code: int) -> str:
    """``"v2 crossing_give_way"``, or ``"v2"`` without an encounter."""
    code = int(code)
    name = ENCOUNTER_NAMES[code] if 0 <= code < len(ENCOUNTER_NAMES) else f"code {code}"
    return f"v{slot}" if code == Encounter.NONE else f"v{slot} {name}"


def draw_hud(img: np.ndarray, lines: list[str], rgb=(255, 255, 255)) -> None:
    """Text lines in a translucent panel at the top left."""
    height = 8 + 17 * len(lines)
    width = 12 + max(cv2.getTextSize(line, _FONT, 0.45, 1)[0][0] for line in lines)
    shade(img, 0, 0, width, height)
    for k, line in enumerate(lines):
        put_text(img, line, (6, 18 + 17 * k), rgb, panel=False)


def draw_action_panel(img: np.ndarray, action: np.ndarray, proposal: np.ndarray | None, size: int = 84) -> None:
    """The action plane at the bottom right: delta (x, starboard right) and tau (y, ahead up), both in [-1, 1].

    The applied action is a filled dot; with a ``proposal`` (shield active) a ring marks the proposal and an
    arrow runs from it to the applied action.
    """
    h, w = img.shape[:2]
    x0, y0 = w - size - 8, h - size - 22
    shade(img, x0 - 4, y0 - 18, w, h)
    cv2.rectangle(img, (x0, y0), (x0 + size, y0 + size), (200, 200, 200), 1)
    mid = (x0 + size // 2, y0 + size // 2)
    cv2.line(img, (x0, mid[1]), (x0 + size, mid[1]), (110, 110, 110), 1)
    cv2.line(img, (mid[0], y0), (mid[0], y0 + size), (110, 110, 110), 1)
    put_text(img, "delta / tau", (x0, y0 - 5), (220, 220, 220), 0.4, panel=False)

    def point(a: np.ndarray) -> tuple[int, int]:
        a = np.clip(np.nan_to_num(np.asarray(a, float)), -1.0, 1.0)
        return int(round(mid[0] + 0.5 * size * a[0])), int(round(mid[1] - 0.5 * size * a[1]))

    if proposal is not None:
        cv2.circle(img, point(proposal), 5, PROPOSAL_RGB, 2, cv2.LINE_AA)
        if point(proposal) != point(action):
            cv2.arrowedLine(img, point(proposal), point(action), PROPOSAL_RGB, 2, cv2.LINE_AA, tipLength=0.3)
    cv2.circle(img, point(action), 4, EGO_RGB, -1, cv2.LINE_AA)


def draw_banner(img: np.ndarray, text: str, rgb, row: int = 0) -> None:
    """A centred line of large text near the bottom (``row`` 0 the lowest)."""
    (tw, th), _ = cv2.getTextSize(text, _FONT, 0.7, 2)
    x, y = (img.shape[1] - tw) // 2, img.shape[0] - 14 - row * (th + 14)
    shade(img, x - 8, y - th - 8, x + tw + 8, y + 8)
    cv2.putText(img, text, (x, y), _FONT, 0.7, rgb, 2, cv2.LINE_AA)
